"""IR -> text: the backend protocol and registry, the shared printer, one package per language.

Adding a backend is one package here, one templates folder and one line in :data:`REGISTRY`
(CONTRIBUTING.md).  What files a design has follows from the registry: each backend declares
its own (:class:`Backend`), and :func:`file_names` and :func:`family` ask every backend named.
"""

import importlib

from .backend import Backend, Target

__all__ = ["REGISTRY", "BACKENDS", "Backend", "Target", "artefacts", "file_names", "family"]

#: the registry, one entry per backend: its package under designer/codegen/ (it defines ``BACKEND``)
REGISTRY = (
    "c",
    "python",
)


def _backend(package: str) -> Backend:
    backend = importlib.import_module(f"{__name__}.{package}").BACKEND
    if not isinstance(backend, Backend) or backend.name != package:
        raise TypeError(f"designer.codegen.{package}.BACKEND must be a Backend whose name is {package!r}")
    return backend


#: every backend, by name, in the registry's order
BACKENDS: dict[str, Backend] = {b.name: b for b in map(_backend, REGISTRY)}


def _named(backends) -> tuple[str, ...]:
    """``backends``, or every registered backend (at the time of the call) for None."""
    return tuple(BACKENDS) if backends is None else tuple(backends)


def artefacts(target: Target, backends=None) -> dict[str, str]:
    """The files of ``backends`` for ``target``.

    Parameters
    ----------
    target : Target
        The lowered step, the preamble's meta and the [io] maps.
    backends : tuple of str, optional
        Names of :data:`BACKENDS` (default: every registered one).

    Returns
    -------
    dict
        File name -> text.

    Raises
    ------
    ValueError
        A backend wrote other files than it declares (:meth:`Backend.file_names`): the files a
        design has are listed, removed and verified from the declarations alone.
    """
    files = {}
    for name in _named(backends):
        backend = BACKENDS[name]
        written = backend.artefacts(target)
        declared = backend.file_names(target.ir.name, target.io is not None, target.example is not None)
        if set(written) != set(declared):
            raise ValueError(f"the {name} backend wrote {sorted(written)} but declares {sorted(declared)}")
        files.update(written)
    return files


def file_names(name: str, io: bool, backends=None) -> set[str]:
    """The files ``backends`` (default: every registered one) write for the design ``name``, with
    or without [io]."""
    return {f for b in _named(backends) for f in BACKENDS[b].file_names(name, io)}


def family(name: str, backends=None) -> set[str]:
    """Every file some design named ``name`` has from ``backends`` (default: every registered
    one), whatever its [io]."""
    return {f for b in _named(backends) for f in BACKENDS[b].family(name)}
