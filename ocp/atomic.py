"""Atomic file writing: nothing half-written on disk."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO


def write_atomic(path: str | os.PathLike[str], write: Callable[[IO[bytes]], None]) -> Path:
    """Write a file through ``write(handle)`` into a temporary file beside ``path``, then move it into place.

    The target either keeps its old content or gets the complete new one; the temporary file is removed on
    any error, and an ``OSError`` names ``path`` (never the temporary file). Parent folders are created. The
    file gets the permissions a plain ``open`` would give it (``0o666`` less the umask; ``mkstemp`` alone leaves
    ``0o600``).
    """
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    except OSError as exc:
        raise _naming(exc, target) from exc
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        if os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError):
            raise _naming(exc, target) from exc
        raise
    return target


def _naming(exc: OSError, target: Path) -> OSError:
    """The same kind of error (``IsADirectoryError``, ...) with the caller's path as its file name."""
    if exc.errno is None:
        return exc
    return type(exc)(exc.errno, exc.strerror, os.fspath(target))


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Atomically write a UTF-8 text file."""
    return write_atomic(path, lambda h: h.write(text.encode("utf-8")))
