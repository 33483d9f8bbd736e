"""How the command line's help reads: every option's default shown (issue 15: help that teaches)."""

from __future__ import annotations

import argparse


class DefaultsFormatter(argparse.HelpFormatter):
    """Help that shows every option's default (``(default: 100)``) unless its text already says it."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        hidden = default is None or default is False or default == [] or default == argparse.SUPPRESS
        shown = not hidden and action.option_strings  # 0 and 0.0 are shown: `not in (False, ...)` would hide them
        if shown and "default" not in text.lower():
            text += " (default: %(default)s)"
        return text


class RawDescriptionFormatter(DefaultsFormatter, argparse.RawDescriptionHelpFormatter):
    """:class:`DefaultsFormatter` that keeps a description's own line breaks (a table in the text)."""
