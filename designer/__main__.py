"""``python -m designer`` and the ``designer`` console script: the command line."""

import os
import signal
import sys


def _leave(code: int, what: str | None = None) -> None:
    """End the process now with ``code``, after one line ``designer: <what>`` when given.

    ``os._exit``, not ``sys.exit``: an interrupt that landed inside an extension module's import
    (numpy, scipy) leaves CPython's "unhandled KeyboardInterrupt" flag set although the CLI caught
    it, and the interpreter then killed itself with SIGINT at exit (status -2 instead of 130), or
    aborted in finalization with a half-initialised module (status -6): measured, one run in a few
    with the signal in the first second or two.  Nothing is left to finalize: every output is
    staged and removed or moved into place before the CLI returns."""
    if what is not None:
        print(f"designer: {what}", file=sys.stderr)
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _terminated(signum, frame):
    """SIGTERM while the command line loads: nothing is written yet; the CLI installs its own."""
    _leave(143, "terminated")


def entry() -> None:
    """Load the command line and run it; an interrupt or a SIGTERM while it loads (a second of
    imports) is one line and its status all the same (130, 143), as it is while a command runs."""
    signal.signal(signal.SIGTERM, _terminated)
    try:
        from .cli import main
    except KeyboardInterrupt:
        _leave(130, "interrupted")
    code = main()
    if code in (130, 143):  # the CLI has said so: leave without the interpreter's exit (above)
        _leave(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
