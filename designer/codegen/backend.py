"""The backend protocol: what a target language provides, and what it is handed.

A backend is a package under ``designer/codegen/<name>/`` with its printer (the shared
:class:`~designer.codegen.printer.StepPrinter` in that language's spelling), its templates under
``templates/<name>/`` and one object satisfying :class:`Backend`.  It knows nothing of the spec,
the model or the simulation: it prints the lowered step of a :class:`Target`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from ..ir import IoSystems, StepIR

__all__ = ["Backend", "Target"]


@dataclass(frozen=True)
class Target:
    """What a design's artefacts are printed from."""

    ir: StepIR  # the controller's lowered step
    meta: dict  # version, name, spec_sha256: the do-not-edit preamble
    io: IoSystems | None = None  # the [io] maps of the fixed-rate entry, when the spec has them


class Backend(Protocol):
    """One target language."""

    name: str  # the key in :data:`designer.codegen.BACKENDS`
    templates: str  # the folder under templates/

    def printer(self, names: dict, dtype: str = "double"):
        """The expression printer for a symbol -> spelling map."""

    def artefacts(self, target: Target) -> dict[str, str]:
        """Every file this backend writes for a design: file name -> text."""
