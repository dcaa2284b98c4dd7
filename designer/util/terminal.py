"""Printing for a reader: colour and wrapping on a terminal (rich), plain text when piped.

A pipe or a file gets the text byte for byte, so that scripts and tests read what a terminal shows
without its escape codes.
"""

from __future__ import annotations

import sys
import textwrap

__all__ = ["echo", "wrapped", "SEVERITY_STYLES", "WIDTH"]

#: the width every command's text output keeps to (a longer line is wrapped, never cut)
WIDTH = 100

#: the colour of a check line by its severity (its first word)
SEVERITY_STYLES = {"pass": "green", "warning": "yellow", "error": "bold red"}


def _style(line: str) -> str | None:
    words = line.split(None, 1)
    return SEVERITY_STYLES.get(words[0]) if words else None


def wrapped(text: str, width: int = WIDTH) -> str:
    """``text`` with every line longer than ``width`` wrapped at spaces, its continuation indented
    four more than the line itself: the whole text stays (a token longer than a line is kept
    whole), only the line breaks change."""
    out = []
    for line in text.split("\n"):
        if len(line) <= width:
            out.append(line)
            continue
        lead = line[: len(line) - len(line.lstrip(" "))]
        out += textwrap.wrap(line.strip(), width, initial_indent=lead, subsequent_indent=lead + "    ",
                             break_long_words=False, break_on_hyphens=False) or [line]  # fmt: skip
    return "\n".join(out)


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
