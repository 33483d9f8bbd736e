"""Every output path of a command checked before any work: distinct, not an input, writable, a known figure format.

A command calls :func:`check_outputs` with its output options (``--json``, ``--csv``, ``--save``, ``--plot``,
``--out``) and its input files right after parsing, so a path that cannot be written, or that would overwrite an
input or another output, is a one-line usage error (exit 2) naming the option and the user's path — never a
finished solve that fails at the end, and never a silently replaced file (issue 17, items 1 and 21).

Missing parent folders are created when the file is written, as before, except a new folder at the filesystem
root (``/out/fig.png`` typed for ``out/fig.png``), which is refused.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path

from ..plots.save import FIGURE_FORMATS, figure_format
from .errors import CliError

PathArg = str | os.PathLike[str] | None
"""An option's value: a path, or ``None`` when the option was not given."""


def _shown(option: str, path: str | os.PathLike[str]) -> str:
    """``--json out.json`` (an option) or ``replay FILE same.npz`` (a positional input)."""
    return f"{option} {os.fspath(path)}"


def _same_file(a: str, b: str) -> bool:
    """Whether two paths name one file: equal once symlinks are resolved, or one inode (a hard link)."""
    if os.path.realpath(a) == os.path.realpath(b):
        return True
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def _nearest_existing(path: Path) -> Path:
    """The path itself or its closest ancestor that exists (``/`` at worst)."""
    p = Path(os.path.abspath(path))
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe_writable(folder: Path, shown: str) -> None:
    """Create and remove a temporary file in ``folder``: the one test of writability that also holds for root."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".kneeocp-probe.", dir=folder)
    except OSError as exc:
        raise CliError(f"{shown}: cannot write in {folder}: {exc.strerror or exc}") from None
    os.close(fd)
    os.unlink(tmp)


def _check_folder(folder: Path, shown: str) -> None:
    """``folder`` (where a file will go, or an ``--out`` folder) exists as a writable folder or can be created."""
    existing = _nearest_existing(folder)
    if not existing.is_dir():
        raise CliError(f"{shown}: {existing} is not a folder")
    missing = Path(os.path.abspath(folder))
    if missing != existing and existing == Path(existing.anchor):
        first = missing.relative_to(existing).parts[0]
        raise CliError(
            f"{shown}: folder {existing / first} does not exist "
            "(missing folders are created, but not at the filesystem root)"
        )
    _probe_writable(existing, shown)


def check_file_output(option: str, path: str | os.PathLike[str]) -> None:
    """One output file: not an existing folder, its folder writable (or creatable); the user's path in the error."""
    shown = _shown(option, path)
    target = Path(path)
    if os.fspath(path) == "" or target.name in ("", ".", ".."):
        raise CliError(f"{shown}: not a file name")
    if target.is_dir():
        raise CliError(f"{shown}: is a folder, not a file")
    if target.exists() and not target.is_file():
        raise CliError(f"{shown}: not a regular file")
    _check_folder(target.parent, shown)


def check_figure_output(option: str, path: str | os.PathLike[str]) -> None:
    """A figure file: :func:`check_file_output` and a format matplotlib writes, named by the file's extension."""
    try:
        figure_format(path)
    except ValueError as exc:
        raise CliError(f"{_shown(option, path)}: {exc}") from None
    check_file_output(option, path)


def check_outputs(
    files: Mapping[str, PathArg] | None = None,
    *,
    figures: Mapping[str, PathArg] | None = None,
    folders: Mapping[str, PathArg] | None = None,
    inputs: Mapping[str, PathArg] | None = None,
) -> None:
    """Refuse, before any work, outputs that cannot be written or that collide (one-line :class:`CliError`).

    ``files`` and ``figures`` map an option (``"--json"``) to its path, ``folders`` an option to an output folder
    (``"--out"``), ``inputs`` a name (``"replay FILE"``) to a file the command reads; ``None`` values are skipped.
    Figures must end in one of :data:`~problems.plots.save.FIGURE_FORMATS`. Every output must differ from every
    other output and from every input (resolved paths, hard links included).
    """
    outs: list[tuple[str, str]] = []
    for option, path in (files or {}).items():
        if path is not None:
            check_file_output(option, path)
            outs.append((option, os.fspath(path)))
    for option, path in (figures or {}).items():
        if path is not None:
            check_figure_output(option, path)
            outs.append((option, os.fspath(path)))
    for option, path in (folders or {}).items():
        if path is not None:
            folder = Path(path)
            if folder.exists() and not folder.is_dir():
                raise CliError(f"{_shown(option, path)}: is a file, not a folder")
            _check_folder(folder, _shown(option, path))
    ins = [(name, os.fspath(path)) for name, path in (inputs or {}).items() if path is not None]
    for i, (option, path) in enumerate(outs):
        for name, source in ins:
            if _same_file(path, source):
                raise CliError(f"{_shown(option, path)}: is the input {name}; an output must not overwrite an input")
        for other, other_path in outs[i + 1 :]:
            if _same_file(path, other_path):
                raise CliError(f"{option} and {other} are the same file {path}; each output needs its own path")


__all__ = ["FIGURE_FORMATS", "check_figure_output", "check_file_output", "check_outputs"]
