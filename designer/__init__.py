"""designer: from a symbolic NTSM+UDE design spec to checked, generated and verified C and Python.

The Python API (:mod:`designer.api`)::

    import designer

    d = designer.load("examples/paper_sim.toml")   # -> designer.Design
    d.check(); d.with_params(rho=200.0); d.transfer_functions(); d.simulate(compare="all")
    out = d.generate("out/paper_sim")
    designer.verify(out).ok

The command line is ``designer`` (or ``python -m designer``).  ``import designer`` is cheap: the
API loads on first use of one of its names, so the command line starts as fast as before.
"""

from ._version import __version__
from .errors import DesignerError, SpecError

__all__ = ["__version__", "load", "verify", "Design", "LawExpressions", "CheckResults", "SimulationResult", "LawRun",
           "SpecError", "DesignerError"]  # fmt: skip

#: the names of :mod:`designer.api` the package exports, loaded on first use
_API = frozenset({"load", "Design", "LawExpressions", "CheckResults", "SimulationResult", "LawRun"})


def __getattr__(name: str):
    if name in _API:
        # the Python API loads sympy, numpy and python-control: only when a script asks for it,
        # not when the command line starts (the same exception as the CLI's command imports)
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(__all__))


def verify(out_dir, target: str = "host") -> "verification.VerifyReport":  # noqa: F821 -- loaded on call
    """Verify a generated directory (what ``designer verify DIR`` checks).

    Parameters
    ----------
    out_dir : str or pathlib.Path
        A directory ``generate`` wrote.
    target : {"host", "ppc", "armhf", "sanitize"}, optional

    Returns
    -------
    designer.verification.VerifyReport
        ``.ok`` is the verdict.
    """
    from . import api

    return api.verify(out_dir, target=target)
