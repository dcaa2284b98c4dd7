"""``designer export fmu DIR``: the verified controller as an FMI 2.0 or 3.0 Co-Simulation FMU, and
with ``--closed-loop`` the spec's simulated plant as a second FMU, both in an SSP package.

1. DIR is held to what ``designer verify`` holds it to, by verify's own code: its integrity
   (:func:`designer.verification.load_generated` refuses a missing, edited or stale file) and its
   back-to-back run (the C against the Python reference and the model on verify's sequences,
   :func:`designer.verification.verify_host`); a design that fails either is not exported.  The
   FMU ships the verified ``<name>.c`` and ``<name>.h`` byte for byte under ``sources/``.
2. The FMI wrapper is printed from ``templates/fmu/`` (:mod:`.wrapper`): the API layer of the
   version around the model part, with the accessors and ``modelDescription.xml`` both printed from
   one variable table (:mod:`.variables`); every parameter of ``<name>_params_t`` is an FMI
   parameter (``Ts`` fixed, the rest tunable through ``<name>_retune``).
3. The binary is compiled with the project's flags (:mod:`designer.util.cc`) for the host
   (x86_64 Linux) and zipped deterministically (:mod:`.archive`); the file is written all or
   nothing.
"""

from __future__ import annotations

from pathlib import Path

from ..build import FMU_FILE
from ..errors import DesignerError
from ..util.files import write_file
from ..verification import Generated, load_generated, verify_host
from .archive import fmu_bytes, fmu_entries
from .controller import controller_model
from .identity import FMI_VERSIONS, token
from .plant import plant_model
from .ssp import ssd_text, ssp_bytes
from .variables import FmuModel, Variable

__all__ = ["export_fmu", "export_spec_fmus", "spec_fmus", "spec_fmu_name", "verified", "controller_model", "plant_model",
           "fmu_bytes", "fmu_entries", "ssp_bytes", "ssd_text", "token", "FmuModel", "Variable", "FMI_VERSIONS"]  # fmt: skip


def _check_version(fmi) -> int:
    if fmi not in FMI_VERSIONS:
        raise DesignerError(f"FMI {fmi!r} is not supported: choose 2 or 3")
    return int(fmi)


def verified(out_dir) -> Generated:
    """``out_dir`` checked as ``designer verify`` checks it -- its integrity, then the back-to-back
    run on the host -- or a one-line :class:`~designer.errors.DesignerError` naming what failed."""
    gen = load_generated(out_dir)
    report = verify_host(gen)
    if not report.ok:
        raise DesignerError(f"{gen.spec.name} fails designer verify ({'; '.join(report.failures())[:300]}): not exported")
    return gen


def export_fmu(out_dir, fmi: int, out, closed_loop: bool = False) -> Path:
    """Export the generated directory ``out_dir`` as an FMU (or an SSP package) at ``out``.

    Parameters
    ----------
    out_dir : path
        A directory written by ``designer generate``; refused as ``designer verify`` refuses it.
    fmi : int
        2 (FMI 2.0) or 3 (FMI 3.0), Co-Simulation.
    out : path
        The file to write (atomically): the controller's ``.fmu``, or with ``closed_loop`` the
        ``.ssp`` package holding the controller FMU, the plant FMU and ``SystemStructure.ssd``.
    closed_loop : bool
        Also export the spec's ``[simulation]`` world as the plant FMU, connected in the SSP.

    Returns
    -------
    pathlib.Path
        The file written.
    """
    fmi = _check_version(fmi)
    gen = verified(out_dir)
    ctrl = controller_model(gen)
    if not closed_loop:
        return write_file(out, fmu_bytes(ctrl, fmi))
    plant = plant_model(gen)
    return write_file(out, ssp_bytes(ctrl, plant, fmu_bytes(ctrl, fmi), fmu_bytes(plant, fmi)))


def spec_fmu_name(name: str, fmi: int) -> str:
    """The file name of the FMU that a spec's ``[export] fmu`` writes into its directory."""
    return FMU_FILE.format(name=name, fmi=fmi)


def spec_fmus(out_dir, checked: bool = False) -> dict[str, bytes]:
    """``{file name: bytes}`` of the FMUs the spec of ``out_dir`` asks for in ``[export] fmu``
    (:func:`spec_fmu_name`; empty when it asks for none), built from the directory held to verify
    (:func:`verified`) -- or, with ``checked``, from one the caller has just verified itself
    (:func:`designer.app.generate` has: its integrity is checked again, the run is not repeated)."""
    gen = load_generated(out_dir) if checked else verified(out_dir)
    versions = gen.spec.export.fmu
    if not versions:
        return {}
    ctrl = controller_model(gen)
    return {spec_fmu_name(gen.spec.name, v): fmu_bytes(ctrl, _check_version(v)) for v in versions}


def export_spec_fmus(out_dir) -> list[Path]:
    """The FMUs of :func:`spec_fmus`, written into ``out_dir`` (each all or nothing)."""
    return [write_file(Path(out_dir) / name, data) for name, data in spec_fmus(out_dir).items()]
