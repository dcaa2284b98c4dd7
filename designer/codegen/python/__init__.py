"""The Python backend: the reference ``<name>_ref.py`` (CONTRACT section 4) and, for the tools,
the closed-loop twin ``<name>_sim.py`` that cross-checks the C engine.

The reference performs the same IEEE operations in the same order as the C (one shared
expression printer); it needs the standard library only, plus numpy in the rare branch where a
math function would raise instead of returning the IEEE value C returns.
"""

from __future__ import annotations

from ..backend import Backend, Target
from .artefacts import FILES, TOOLS, generate, generate_sim
from .printer import PyPrinter

__all__ = ["BACKEND", "PythonBackend", "PyPrinter"]


class PythonBackend(Backend):
    """The Python reference backend (module docstring)."""

    name = "python"
    templates = "python"
    files = FILES
    tools = TOOLS

    def printer(self, names, dtype="double"):
        """A Python printer for a symbol -> spelling map."""
        return PyPrinter(names, "_")

    def artefacts(self, target: Target) -> dict[str, str]:
        """``<name>_ref.py``."""
        return generate(target.ir, target.meta, target.rules)

    def tool(self, role: str, target: Target, **options) -> dict[str, str]:
        """``role`` ``"sim"``: ``<name>_sim.py``, the closed loop of ``<name>_sim.c`` around the
        Python reference (needs ``target.world`` and ``target.columns``)."""
        if role == "sim":
            if target.world is None or not target.columns:
                raise ValueError("the Python sim file needs the simulated world and the log's columns")
            return generate_sim(target.world, target.ir, target.columns, target.meta)
        return super().tool(role, target, **options)


BACKEND = PythonBackend()
