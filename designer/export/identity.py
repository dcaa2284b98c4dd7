"""Who an FMU is and where its binary goes: the instantiation token and the platform folders."""

from __future__ import annotations

import platform
import uuid

from .._version import __version__
from ..errors import DesignerError
from ..spec.load import FMI_VERSIONS

__all__ = ["token", "binary_dir", "FMI_VERSIONS"]

#: (system, machine) -> the platform folder of binaries/ in FMI 2 and FMI 3
_PLATFORMS = {
    ("Linux", "x86_64"): {2: "linux64", 3: "x86_64-linux"},
    ("Linux", "amd64"): {2: "linux64", 3: "x86_64-linux"},
}
_NAMESPACE = uuid.UUID("5b0f3c1e-6a57-4d0e-9a3b-2c8f7e1d4a60")  # designer's own: tokens are ours alone


def token(spec_sha256: str, kind: str, fmi: int) -> str:
    """The GUID (FMI 2) or instantiation token (FMI 3): a name-based UUID of the spec's hash, the
    FMU's kind, the FMI version and the generator version -- the same design exported again gets
    the same token, any other design, wrapper or version another one."""
    return "{" + str(uuid.uuid5(_NAMESPACE, f"{spec_sha256}:{kind}:fmi{fmi}:designer-{__version__}")) + "}"


def binary_dir(fmi: int) -> str:
    """``binaries/<platform>`` for the host, which is the only platform a binary is built for (the
    sources in the FMU rebuild it elsewhere)."""
    key = (platform.system(), platform.machine().lower())
    dirs = _PLATFORMS.get(key)
    if dirs is None:
        raise DesignerError(f"an FMU binary is built for x86_64 Linux only, not {key[0]} {key[1]}")
    return f"binaries/{dirs[fmi]}"
