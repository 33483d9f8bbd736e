"""The errors of the command line, printed by :func:`problems.cli.main` as one line: bad input (exit status 2) and
a run that cannot go on (exit status 1)."""

from __future__ import annotations


class CliError(Exception):
    """Bad command-line input; the message is one line naming what is wrong."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))

    @property
    def message(self) -> str:
        return str(self.args[0])


class CliFailure(CliError):
    """A run that cannot start or go on for a reason that is not the arguments' form (a folder another sweep holds,
    a scheduler that does not answer): one line, exit status 1."""
