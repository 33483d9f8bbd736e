"""What ``kneeocp`` does when the reader of its output goes away (``kneeocp solve ... | head -3``): it goes on.

Python raises ``BrokenPipeError`` on the first write after the reader has closed the pipe. Unhandled, it stopped
a solve between its files (the ``--save`` file written, the ``--json`` and ``--plot`` files not) and ended with
``kneeocp: error: : Broken pipe`` and exit status 1. Inside :func:`reader_may_leave` the standard streams drop
what they can no longer deliver instead, so the command writes every file it was asked for and ends with its own
status.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from collections.abc import Iterator
from typing import Any, TextIO


class _Deliverable:
    """A text stream that stops writing, without an error, once its reader has gone."""

    def __init__(self, stream: TextIO) -> None:
        self._stream = stream
        self.reader_gone = False

    def write(self, text: str) -> int:
        if not self.reader_gone:
            try:
                return self._stream.write(text)
            except BrokenPipeError:
                self._gone()
        return len(text)

    def flush(self) -> None:
        if not self.reader_gone:
            try:
                self._stream.flush()
            except BrokenPipeError:
                self._gone()

    def _gone(self) -> None:
        """From now on nothing is written; the stream's descriptor points at the null device, so that the
        interpreter's own last flush of what the stream still buffers raises nothing either."""
        self.reader_gone = True
        with contextlib.suppress(OSError, ValueError, io.UnsupportedOperation):
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, self._stream.fileno())
            os.close(null)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


@contextlib.contextmanager
def reader_may_leave() -> Iterator[None]:
    """``sys.stdout`` and ``sys.stderr`` wrapped so that a closed pipe drops their output instead of raising."""
    out, err = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _Deliverable(out), _Deliverable(err)  # type: ignore[assignment]
    try:
        yield
    finally:
        sys.stdout.flush()  # what is still buffered, while a closed pipe is still dropped quietly
        sys.stderr.flush()
        sys.stdout, sys.stderr = out, err
