"""designer: from a symbolic NTSM+UDE design spec to checked, generated and verified C and Python."""

__version__ = "0.1.0"
