"""designer: from a symbolic NTSM+UDE design spec to checked, generated and verified C and Python.

The Python API (:mod:`designer.design`)::

    import designer

    d = designer.load("examples/paper_sim.toml")   # -> designer.Design
    d.check(); d.with_params(rho=200.0); d.transfer_functions(); d.simulate(compare="all")
    out = d.generate("out/paper_sim")
    designer.verify(out).ok

The command line is ``designer`` (or ``python -m designer``).  ``import designer`` is cheap: the
API loads on first use of one of its names, so the command line starts as fast as before.
"""

import importlib as _importlib
import sys as _sys
import types as _types

from ._version import __version__
from .errors import DesignerError, SpecError

__all__ = ["__version__", "load", "verify", "Design", "LawExpressions", "CheckResults", "SimulationResult", "LawRun",
           "SpecError", "DesignerError"]  # fmt: skip

#: the names of :mod:`designer.design` the package exports, loaded on first use
_API = frozenset({"load", "Design", "LawExpressions", "CheckResults", "SimulationResult", "LawRun"})


def __getattr__(name: str):
    if name in _API:
        # the Python API loads sympy, numpy and python-control: only when a script asks for it,
        # not when the command line starts (the same exception as the CLI's command imports)
        from . import design

        return getattr(design, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))


class _CallableVerify(_types.ModuleType):
    """The subpackage :mod:`designer.verify`, which is also the function ``designer.verify(out)``."""

    def __call__(self, out_dir, target: str = "host"):
        """Verify a generated directory (:func:`designer.design.verify`).

        Parameters
        ----------
        out_dir : str or pathlib.Path
            A directory ``generate`` wrote.
        target : {"host", "ppc", "armhf", "sanitize"}, optional

        Returns
        -------
        designer.verify.VerifyReport
            ``.ok`` is the verdict.
        """
        from . import design

        return design.verify(out_dir, target=target)


class _Package(_types.ModuleType):
    """The ``designer`` package, whose attribute ``verify`` is both the subpackage and a function."""

    @property
    def verify(self):
        """``designer.verify(out_dir, target="host")`` -> a report with ``.ok``; also the
        subpackage :mod:`designer.verify`."""
        module = _sys.modules.get(f"{__name__}.verify") or _importlib.import_module(f"{__name__}.verify")
        if type(module) is _types.ModuleType:
            module.__class__ = _CallableVerify
        return module

    @verify.setter
    def verify(self, module):
        # the import system binds the subpackage here when it is first imported; the getter
        # finds it in sys.modules
        pass


_sys.modules[__name__].__class__ = _Package
