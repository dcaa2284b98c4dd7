"""``generate(spec, out)``: the one generate sequence -- build, verify, export, write -- that the
command line (``designer generate``), the API (:meth:`designer.Design.generate`) and the main job
(``designer run``) all call.

The sequence: the design is built (checks first, no files when one finds an error); when the
spec asks for FMUs (``[export] fmu``) or the caller asks for it, the files are verified in a
private directory before anything reaches ``out`` -- an FMU ships only a verified controller --
and the FMUs are built there from the checked bytes, their hashes added to the manifest; then
every file, the FMUs with them, is written into ``out`` in one staged step (:func:`designer.util.files.write_files`), so a failure
anywhere leaves ``out`` as it was.
"""

from __future__ import annotations

import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from ..build import MANIFEST, Build, artefact_family, build, fmu_family, manifest
from ..export import spec_fmus
from ..spec import Spec
from ..util.files import check_out_dir, write_files
from ..verification import VerifyReport, verify

__all__ = ["Generation", "generate"]


@dataclass
class Generation:
    """What :func:`generate` did.

    Attributes
    ----------
    build : designer.build.Build
        The built design: model, checks, files (none when a check found an error).
    out : pathlib.Path or None
        The directory written (None: nothing was written, see :attr:`refused`).
    fmus : list of str
        The FMU files written beside the controller's files.
    report : designer.verification.VerifyReport or None
        The verification of the files before they were written (None when not asked for and no
        FMU needed it).
    """

    build: Build
    out: Path | None = None
    fmus: list[str] = field(default_factory=list)
    report: VerifyReport | None = None

    @property
    def written(self) -> bool:
        """Whether the files reached the output directory."""
        return self.out is not None

    @property
    def refused(self) -> str | None:
        """Why nothing was written: a check found an error, or the verification failed."""
        if not self.build.ok:
            return "a check found an error"
        if self.report is not None and not self.report.ok:
            return "the verification failed"
        return None


def generate(spec: Spec, out, *, built: Build | None = None, verify_first: bool = False) -> Generation:
    """Build ``spec`` and write its files into ``out``.

    Parameters
    ----------
    spec : designer.spec.Spec
        The design (what its own source text says).
    out : str or pathlib.Path
        The output directory (created if missing; files of an earlier design of the same name
        that this one lacks are removed).
    built : designer.build.Build, optional
        The design already built (its checks already run): not built again.
    verify_first : bool, optional
        Verify the files before writing them even when no FMU needs it (``designer run``).

    Returns
    -------
    Generation
        ``.written`` is False when a check found an error or the verification failed: then
        nothing was written.

    Raises
    ------
    designer.errors.DesignerError
        ``out`` cannot be an output directory or cannot be written.
    """
    check_out_dir(out)  # before the work: a --out that cannot be a directory is refused first
    b = built if built is not None else build(spec)
    if not b.ok:
        return Generation(b)
    files = dict(b.files)
    report, fmus = None, {}
    if verify_first or spec.export.fmu:
        with tempfile.TemporaryDirectory(prefix="designer-generate-") as private:
            staged = write_files(b.files, Path(private) / spec.name)
            report = verify(staged)
            if not report.ok:
                return Generation(b, report=report)
            fmus = spec_fmus(staged, checked=True)  # verified just above
    if fmus:  # the manifest lists the FMUs' hashes too: verify holds them to it
        files[MANIFEST] = manifest(spec, b.model, b.checks, b.files, extra=fmus)
    files.update(fmus)
    path = write_files(files, out, remove=artefact_family(spec.name) | fmu_family(spec.name))
    return Generation(b, path, sorted(fmus), report)
