"""designer: from a symbolic NTSM+UDE design spec to checked, generated and verified C and Python."""

from ._version import __version__

__all__ = ["__version__"]
