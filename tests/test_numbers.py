"""The one parse of a typed number (problems.numbers): finite numbers pass, everything else is refused by kind."""

from __future__ import annotations

import pytest

from problems.numbers import NotANumber, NotFinite, finite_number


@pytest.mark.parametrize("text, value", [("2.5", 2.5), (" -1e-3 ", -1e-3), ("0", 0.0), ("1e308", 1e308)])
def test_finite_numbers_pass(text, value):
    assert finite_number(text) == value


@pytest.mark.parametrize("text", ["inf", "-inf", "nan", "1e400"])  # 1e400 overflows to inf
def test_infinite_numbers_are_not_finite(text):
    with pytest.raises(NotFinite):
        finite_number(text)


@pytest.mark.parametrize("text", ["", "x", "1,5", "0.1.2"])
def test_other_texts_are_not_numbers(text):
    with pytest.raises(NotANumber):
        finite_number(text)
