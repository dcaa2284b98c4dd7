"""The Python backend: the reference ``<name>_ref.py`` (CONTRACT section 4) and the closed-loop
twin ``<name>_sim.py`` that cross-checks the C engine.

The reference performs the same IEEE operations in the same order as the C (one shared
expression printer); it needs the standard library only, plus numpy in the rare branch where a
math function would raise instead of returning the IEEE value C returns.
"""

from __future__ import annotations

from ..backend import Target
from .artefacts import generate, generate_sim
from .printer import PyPrinter

__all__ = ["BACKEND", "PythonBackend", "PyPrinter", "generate", "generate_sim"]


class PythonBackend:
    """The Python reference backend (module docstring)."""
    name = "python"
    templates = "python"

    def printer(self, names, dtype="double"):
        """A Python printer for a symbol -> spelling map."""
        return PyPrinter(names, "_")

    def artefacts(self, target: Target) -> dict[str, str]:
        """``<name>_ref.py``."""
        return generate(target.ir, target.meta)


BACKEND = PythonBackend()
