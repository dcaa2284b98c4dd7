"""The Python reference as a module, from its text: executed from memory, never imported from a
path (``designer verify`` runs the hash-checked text, check (dom) the text generate will write)."""

from __future__ import annotations

import types

from .artefacts import FILES

__all__ = ["load_reference"]


def load_reference(text: str, name: str) -> types.ModuleType:
    """The module ``<name>_ref.py`` from its ``text``."""
    mod = types.ModuleType(f"_designer_ref_{name}")
    code = compile(text, FILES["reference"].format(name=name), "exec")
    exec(code, mod.__dict__)  # noqa: S102 - the generated reference itself
    return mod
