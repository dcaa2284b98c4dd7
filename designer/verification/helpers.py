"""The generated step's math helpers, tested alone against the Python reference's, bit for bit.

The verification sequences drive the step through its inputs, and the fault guard refuses any
input beyond ``input_max``: the cube root's scaling of arguments above 2^1000 is then out of
their reach, yet it is code a retuned ``input_max`` runs.  So ``designer verify`` includes the
verified ``<name>.c`` in a small test file (the C backend's ``helpers_test`` tool) and
calls each static helper -- ``cbrt``, ``sig``, ``sign``, ``clamp`` -- over arguments spanning the
doubles (0, -0, subnormals, both scaling thresholds and their neighbours, the largest double,
infinities, NaN, and a seeded spread over every decade), comparing with the reference's
``_cbrt``, ``_sig``, ``_sign``, ``_clamp``: any difference in any bit fails the verification.
"""

from __future__ import annotations

import ctypes
import math
import struct

import numpy as np

from ..codegen import Target
from ..codegen.c import BACKEND as C
from ..codegen.c import HELPERS
from .manifest import Generated

__all__ = ["helper_sources", "compare_helpers", "helper_arguments"]

#: the exponents of the cube root's scaling thresholds (2^-1000, 2^1000) and its factors
_THRESHOLDS = (-1000, 1000, -999, 999, -1022, 1023)


def helper_arguments(seed: int = 5) -> list[float]:
    """Non-negative and signed doubles over the whole range (module docstring)."""
    vals = [0.0, 5e-324, 1e-320, 2.2250738585072014e-308, 1e-310, 1e-300, 1e-100, 0.125, 0.5, 1.0, 2.0, 3.0, 27.0,
            1e100, 1e300, 1.7976931348623157e308, math.inf]  # fmt: skip
    rng = np.random.default_rng(seed)
    for e in _THRESHOLDS:
        p = math.ldexp(1.0, e)
        vals += [p, math.nextafter(p, 0.0), math.nextafter(p, math.inf)]
        # densely about the threshold: moving it changes the first guess, hence the last bits
        with np.errstate(over="ignore"):  # beyond the largest double: inf, left out below
            near = p * 2.0 ** rng.uniform(-8.0, 8.0, 256)
        vals += [float(v) for v in near if math.isfinite(v)]
    vals += list(10.0 ** rng.uniform(-323, 308, 400))
    return sorted(set(vals))


#: the values every helper is also called with, whatever the spread
_SPECIAL = (0.0, -0.0, math.nan, math.inf, -math.inf, 5e-324, -5e-324, 1.0, -1.0)


def helper_sources(gen: Generated) -> dict[str, str] | None:
    """The test file and the verified controller sources, or None when the step has no helper."""
    name = gen.spec.name
    header, source = C.file("header", name), C.file("source", name)
    c_text = gen.text(source)
    helpers = [h for h in HELPERS if f"{name}_{h}(" in c_text]
    if not helpers:
        return None
    # the controller's text under a name the compiler does not build on its own: only the test
    # file (which includes it) is compiled
    inc = f"{source}.inc"
    test = C.tool("helpers_test", Target(gen.ir, gen.spec.meta), helpers=helpers, source=inc)
    return {header: gen.text(header), inc: c_text, **test}


def _bits(v: float) -> bytes:
    return struct.pack("<d", v)


def _same(a: float, b: float) -> bool:
    return (math.isnan(a) and math.isnan(b)) or _bits(a) == _bits(b)


def compare_helpers(lib_path, ref, name: str, sources: dict) -> list[str]:
    """The helper calls where the C and the reference differ (at most a few per helper, as
    ``"cbrt(1e+301): C 1.2e+100, Python 1.3e+100"``); empty when every bit agrees.  ``sources``
    (from :func:`helper_sources`) names the helpers the test file exports."""
    lib = ctypes.CDLL(str(lib_path))
    test_text = sources[C.file("helpers_test", name)]
    args = helper_arguments()
    signed = sorted(set(args + [-a for a in args]))
    exponents = (1.0 / 3.0, 2.0 / 3.0, 5.0 / 3.0, 7.0 / 5.0, 0.5, 1.5, 2.0 / 17.0)
    calls = {
        "cbrt": ([(a,) for a in args + [-0.0, math.nan]], ref._cbrt),
        "sig": ([(v, a) for v in [*_SPECIAL, *signed[::7]] for a in exponents], ref._sig),
        "sign": ([(v,) for v in [*_SPECIAL, *signed]], ref._sign),
        "clamp": ([(v, lo, hi) for v in [*_SPECIAL, *signed[::5]] for lo, hi in ((-1.0, 1.0), (-1e300, 1e300),
                                                                                  (0.0, 0.0), (-math.inf, math.inf))],
                  ref._clamp),
    }  # fmt: skip
    bad = []
    for h, (cases, py) in calls.items():
        if f"{name}_test_{h}(" not in test_text:
            continue
        fn = getattr(lib, f"{name}_test_{h}")
        fn.restype = ctypes.c_double
        fn.argtypes = [ctypes.c_double] * len(cases[0])
        found = 0
        for case in cases:
            c, p = fn(*case), py(*case)
            if not _same(c, float(p)):
                found += 1
                if found <= 3:
                    bad.append(f"{h}({', '.join(f'{a:.17g}' for a in case)}): C {c!r}, Python {float(p)!r}")
        if found > 3:
            bad.append(f"{h}: {found - 3} more")
    return bad
