"""Progress on stderr (issue 26, item 4): no command waits silently on a terminal.

:class:`designer.util.progress.Activity` puts a live line (what the command does, the seconds so
far) on a terminal's stderr from its delay on, takes it off before any output of the command's
own, and writes nothing at all when stderr is not a terminal; the command line runs every
command inside one.
"""

from __future__ import annotations

import io
import sys
import time

from designer import cli
from designer.util.progress import Activity


class Terminal(io.StringIO):
    """A stream that says it is a terminal."""

    def isatty(self):
        return True


def _shown(text: str) -> str:
    """What a terminal shows of ``text`` at the end: the last line, after its last carriage return."""
    return text.split("\n")[-1].split("\r")[-1]


def test_the_live_line_comes_after_its_delay_and_goes_before_the_commands_output(capsys):
    term = Terminal()
    with Activity("working on it", stream=term, delay=0.2, every=0.05):
        time.sleep(0.05)
        assert term.getvalue() == ""  # nothing before the delay
        time.sleep(0.5)
        assert "working on it ... 0 s" in term.getvalue() or "working on it ... 1 s" in term.getvalue()
        assert _shown(term.getvalue()).startswith("working on it")
        print("the command's own line")  # through the wrapped stdout: the live line is taken off first
        assert _shown(term.getvalue()).strip() == ""
        time.sleep(0.1)
        assert _shown(term.getvalue()).strip() == ""  # and stays off for its delay
    assert _shown(term.getvalue()).strip() == ""  # nothing left on the terminal at the end
    assert capsys.readouterr().out == "the command's own line\n"


def test_nothing_is_written_off_a_terminal():
    stream = io.StringIO()
    before = (sys.stdout, sys.stderr)
    with Activity("working", stream=stream, delay=0.0, every=0.01):
        time.sleep(0.1)
        assert (sys.stdout, sys.stderr) == before  # the streams are not even wrapped
    assert stream.getvalue() == ""


def test_every_command_says_what_it_does():
    """Each subcommand of the parser has its live line (a new command cannot wait silently)."""
    sub = next(a for a in cli.parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    assert set(sub.choices) <= set(cli.ACTIVITY)
    assert all(text.startswith(f"designer {name}") for name, text in cli.ACTIVITY.items())
