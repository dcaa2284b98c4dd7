"""Where the templates of the generated files are: one lookup for the code generators and for the
spec's reserved names (which are derived from the macros the templates define)."""

from __future__ import annotations

from pathlib import Path

__all__ = ["templates_dir"]


def templates_dir() -> Path:
    """templates/ ships inside the wheel as designer/templates; in a checkout it is top level."""
    here = Path(__file__).resolve().parent.parent
    for cand in (here / "templates", here.parent / "templates"):
        if cand.is_dir():
            return cand
    raise FileNotFoundError("designer: templates/ not found next to the package")
