"""Printing for a reader: colour and wrapping on a terminal (rich), plain text when piped.

A pipe or a file gets the text byte for byte, so that scripts and tests read what a terminal shows
without its escape codes.
"""

from __future__ import annotations

import sys

__all__ = ["echo", "SEVERITY_STYLES"]

#: the colour of a check line by its severity (its first word)
SEVERITY_STYLES = {"pass": "green", "warning": "yellow", "error": "bold red"}


def _style(line: str) -> str | None:
    words = line.split(None, 1)
    return SEVERITY_STYLES.get(words[0]) if words else None


def echo(text: str, file=None) -> None:
    """Print ``text``: on a terminal through rich (check lines coloured by severity, long lines
    wrapped at the terminal's width, never cut), else as it is."""
    file = sys.stdout if file is None else file
    isatty = getattr(file, "isatty", None)
    if not (isatty and isatty()):
        print(text, file=file)
        return
    from rich.console import Console  # only a terminal pays for rich's import

    console = Console(file=file, highlight=False, markup=False, emoji=False)
    for line in text.split("\n"):
        console.print(line, style=_style(line), overflow="fold")
