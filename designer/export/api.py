"""The FMI functions an FMU must export, read from the vendored standard headers.

An importer resolves every function of the interface when it loads the binary (FMPy fails on the
first missing symbol), so each one the wrapper does not implement is printed as a stub that logs
and returns an error.  The stubs' signatures come from ``fmi<N>FunctionTypes.h`` itself: the
compiler then checks them against the declarations of ``fmi<N>Functions.h``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache

from ..codegen.render import templates_dir

__all__ = ["Signature", "signatures", "HEADERS", "stubs", "FMI2_COSIMULATION"]

#: the vendored headers of each version (templates/fmu/headers, from modelica/fmi-standard)
HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
#: FMI 2 declares Model Exchange and Co-Simulation in one header; a CS-only FMU exports these
FMI2_COSIMULATION = (
    "GetTypesPlatform", "GetVersion", "SetDebugLogging", "Instantiate", "FreeInstance", "SetupExperiment",
    "EnterInitializationMode", "ExitInitializationMode", "Terminate", "Reset", "GetReal", "GetInteger",
    "GetBoolean", "GetString", "SetReal", "SetInteger", "SetBoolean", "SetString", "GetFMUstate", "SetFMUstate",
    "FreeFMUstate", "SerializedFMUstateSize", "SerializeFMUstate", "DeSerializeFMUstate",
    "GetDirectionalDerivative", "SetRealInputDerivatives", "GetRealOutputDerivatives", "DoStep", "CancelStep",
    "GetStatus", "GetRealStatus", "GetIntegerStatus", "GetBooleanStatus", "GetStringStatus",
)  # fmt: skip

_TYPEDEF = re.compile(r"typedef\s+([\w\s\*]+?)\s*\*?\s*\b(fmi[23](\w+))TYPE\s*\(([^)]*)\)\s*;", re.DOTALL)
_POINTER_RET = re.compile(r"typedef\s+[\w\s]+\*\s*fmi[23]\w+TYPE")


@dataclass(frozen=True)
class Signature:
    """One function of the interface: ``ret name(params)``, with the parameter names."""

    name: str  # "fmi3GetFloat32"
    ret: str  # "fmi3Status", "fmi3Instance", "const char*", "void"
    params: tuple[str, ...]  # declarations, "const fmi3ValueReference valueReferences[]"
    names: tuple[str, ...]  # "valueReferences"


def _param_name(decl: str) -> str:
    return re.findall(r"\w+", decl.replace("[]", ""))[-1]


@lru_cache(maxsize=2)
def signatures(fmi: int) -> dict[str, Signature]:
    """Every function typedef of the vendored ``fmi<fmi>FunctionTypes.h``, by function name."""
    text = (templates_dir() / "fmu" / "headers" / HEADERS[fmi][1]).read_text(encoding="utf-8")
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.DOTALL)
    out = {}
    for m in _TYPEDEF.finditer(text):
        ret = " ".join(m.group(1).split())
        if _POINTER_RET.match(m.group(0)):
            ret += "*"
        params = tuple(" ".join(p.split()) for p in m.group(4).split(",") if p.strip() and p.strip() != "void")
        out[m.group(2)] = Signature(m.group(2), ret, params, tuple(_param_name(p) for p in params))
    return out


def stubs(fmi: int, implemented) -> list[Signature]:
    """The functions of the interface the wrapper leaves to a stub: every Co-Simulation function of
    FMI 2, every function of FMI 3 (all must be present), minus ``implemented``."""
    sigs = signatures(fmi)
    names = [f"fmi2{n}" for n in FMI2_COSIMULATION] if fmi == 2 else list(sigs)
    return [sigs[n] for n in names if n not in set(implemented)]
