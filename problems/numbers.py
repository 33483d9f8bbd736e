"""Reading a number a user typed: the one parse behind every option that takes one (``--set``, ``--bound``,
``--vary``, the accuracy options), so that each refuses the same texts; each names the field in its own message."""

from __future__ import annotations

import math


class NotANumber(ValueError):
    """The text is not a number at all."""


class NotFinite(ValueError):
    """The text is a number but not a finite one (``inf``, ``nan``, or ``1e400``, which overflows)."""


def finite_number(text: str) -> float:
    """``float(text)`` if it is a finite number; :class:`NotANumber` or :class:`NotFinite` otherwise."""
    try:
        value = float(text)
    except ValueError:
        raise NotANumber(text) from None
    if not math.isfinite(value):
        raise NotFinite(text)
    return value
