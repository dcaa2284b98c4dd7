"""IR -> text: the backend protocol and registry, the shared printer, one package per language.

Adding a backend is one package here, one templates folder and one line in :data:`BACKENDS`
(CONTRIBUTING.md).
"""

from . import c, python
from .backend import Backend, Target

__all__ = ["BACKENDS", "Backend", "Target", "artefacts"]

#: every backend, by name
BACKENDS = {b.name: b for b in (c.BACKEND, python.BACKEND)}


def artefacts(target: Target, backends=tuple(BACKENDS)) -> dict[str, str]:
    """The files of ``backends`` for ``target``."""
    files = {}
    for name in backends:
        files.update(BACKENDS[name].artefacts(target))
    return files
