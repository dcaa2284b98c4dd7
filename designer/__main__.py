"""``python -m designer``: the command line."""

import os
import signal
import sys


def _terminated(signum, frame):
    """SIGTERM while the command line loads: nothing is written yet; the CLI installs its own."""
    print("designer: terminated", file=sys.stderr)
    os._exit(143)


signal.signal(signal.SIGTERM, _terminated)
try:  # an interrupt while the command line loads (a second of imports) is an interrupt all the same
    from .cli import main
except KeyboardInterrupt:
    print("designer: interrupted", file=sys.stderr)
    sys.exit(130)

sys.exit(main())
