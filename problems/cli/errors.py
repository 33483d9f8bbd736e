"""The error of bad command-line input, printed by :func:`problems.cli.main` as one line with exit status 2."""

from __future__ import annotations


class CliError(Exception):
    """Bad command-line input; the message is one line naming what is wrong."""

    def __init__(self, message: str) -> None:
        super().__init__(" ".join(str(message).split()))

    @property
    def message(self) -> str:
        return str(self.args[0])
