"""An FMU archive: the wrapper printed, compiled with the project's flags together with the model's
sources, and zipped with its modelDescription.xml, sources and license notice.

The binary is built by :func:`designer.util.cc.compile_shared` -- the strict flags every build of
generated C uses (``-ffp-contract=off``: the operations of the Python reference, no fused
multiply-add), plus ``FLAGS["fmu"]`` (only the FMI functions are exported) -- from the very bytes
shipped under ``sources/``.  The archive is deterministic: the same directory gives the same bytes
(fixed entry times and order).
"""

from __future__ import annotations

import io
import zipfile

from ..codegen.render import templates_dir
from ..util.cc import compile_shared, flags
from .api import HEADERS
from .description import build_description, model_description
from .identity import binary_dir
from .variables import FmuModel
from .wrapper import wrapper_name, wrapper_source

__all__ = ["fmu_entries", "fmu_bytes", "zip_bytes", "LICENSE_ENTRY"]

#: where the FMI headers' license goes in an FMU (their BSD licence asks for it with a binary)
LICENSE_ENTRY = "documentation/licenses/fmi-standard-headers.txt"
_EPOCH = (1980, 1, 1, 0, 0, 0)


def _headers_dir():
    return templates_dir() / "fmu" / "headers"


def fmu_entries(model: FmuModel, fmi: int) -> dict[str, bytes]:
    """Archive path -> bytes of the FMU of ``model`` for FMI ``fmi`` (2 or 3), binary built."""
    wname = wrapper_name(model, fmi)
    wrapper = wrapper_source(model, fmi)
    headers = {h: (_headers_dir() / h).read_text(encoding="utf-8") for h in HEADERS[fmi]}
    # the FMI headers are the compiler's only: an importer rebuilds with its own (FMI says so)
    compile_in = {wname: wrapper, **{n: b.decode("utf-8") for n, b in model.sources.items()}, **headers}
    lib = compile_shared(compile_in, f"the FMI {fmi}.0 wrapper of {model.identifier}", libname=model.identifier,
                         extra=flags("fmu"))  # fmt: skip
    entries = {
        "modelDescription.xml": model_description(model, fmi, wname).encode("utf-8"),
        f"{binary_dir(fmi)}/{model.identifier}.so": lib.read_bytes(),
        f"sources/{wname}": wrapper.encode("utf-8"),
    }
    entries.update({f"sources/{n}": b for n, b in sorted(model.sources.items())})
    if fmi == 3:
        entries["sources/buildDescription.xml"] = build_description(model, wname).encode("utf-8")
    entries[LICENSE_ENTRY] = (_headers_dir() / "LICENSE.txt").read_bytes()
    return entries


def zip_bytes(entries: dict[str, bytes]) -> bytes:
    """A deflated ZIP of ``entries`` (``/`` separators, fixed times), in the given order."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name, date_time=_EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, data)
    return buf.getvalue()


def fmu_bytes(model: FmuModel, fmi: int) -> bytes:
    """The FMU file of ``model`` for FMI ``fmi``."""
    return zip_bytes(fmu_entries(model, fmi))
