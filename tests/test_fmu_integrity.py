"""verify covers the FMUs of a directory, and export refuses a design verify refuses (issue 23,
item 5).

``generate`` with ``[export] fmu`` lists each FMU's hash in the manifest (the hash is computed here
from the file itself); ``verify`` refuses an edited FMU, an FMU that ships other sources under a
re-hashed manifest, and an FMU file the manifest does not list, and ignores a ``build/`` folder of
the user's.  ``export fmu`` runs verify's integrity and back-to-back checks itself: a directory
that is intact but whose design verify fails (generated without its checks) is not exported.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile

import pytest
from conftest import EXAMPLES, need_tool, one_worker

from designer.app import generate
from designer.build import MANIFEST, build
from designer.cli import main
from designer.errors import DesignerError
from designer.spec import parse_spec
from designer.util.files import write_files
from designer.verification import load_generated, verify

pytestmark = pytest.mark.slow  # FMUs are compiled, directories verified

NAME = "custom_fosm"
BASE = (EXAMPLES / f"{NAME}.toml").read_text()


def _with_export(versions) -> str:
    return BASE.replace("[simulation]", f"[export]\nfmu = {list(versions)}\n\n[simulation]")


@pytest.fixture(scope="module")
def with_fmus(tmp_path_factory):
    """A directory generate wrote with both FMUs (the design built without its checks: the subject
    is the directory, not the design)."""
    need_tool("gcc")
    spec = parse_spec(_with_export([2, 3]).encode())
    out = tmp_path_factory.mktemp("gen") / NAME
    done = generate(spec, out, built=build(spec, run_check=False))
    assert done.written and done.report.ok
    return out


def _copy(src, dst):
    dst.mkdir()
    for p in src.iterdir():
        (dst / p.name).write_bytes(p.read_bytes())
    return dst


def _rehash(d, name):
    man = json.loads((d / MANIFEST).read_text())
    man["files"][name] = hashlib.sha256((d / name).read_bytes()).hexdigest()
    (d / MANIFEST).write_text(json.dumps(man, indent=2) + "\n")


@one_worker("with_fmus")
def test_the_manifest_lists_every_fmu_with_its_hash(with_fmus):
    man = json.loads((with_fmus / MANIFEST).read_text())
    for fmi in (2, 3):
        name = f"{NAME}_fmi{fmi}.fmu"
        assert man["files"][name] == hashlib.sha256((with_fmus / name).read_bytes()).hexdigest()
    assert verify(with_fmus).ok


@one_worker("with_fmus")
def test_an_edited_fmu_is_refused(with_fmus, tmp_path):
    d = _copy(with_fmus, tmp_path / "d")
    path = d / f"{NAME}_fmi3.fmu"
    path.write_bytes(path.read_bytes() + b"\0")
    with pytest.raises(DesignerError, match=f"{NAME}_fmi3.fmu is not the FMU generate wrote"):
        load_generated(d)
    assert main(["verify", str(d)]) == 1


@one_worker("with_fmus")
def test_an_fmu_shipping_other_sources_is_refused_under_a_rehashed_manifest(with_fmus, tmp_path):
    d = _copy(with_fmus, tmp_path / "d")
    name = f"{NAME}_fmi2.fmu"
    src = zipfile.ZipFile(io.BytesIO((d / name).read_bytes()))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == f"sources/{NAME}.c":
                data = data.replace(b"fault == 0.0", b"fault != 0.0", 1)
            zf.writestr(info, data)
    (d / name).write_bytes(buf.getvalue())
    _rehash(d, name)
    with pytest.raises(DesignerError, match=f"ships a {NAME}.c that is not the verified one"):
        load_generated(d)


@one_worker("with_fmus")
def test_an_unlisted_fmu_is_refused_and_a_build_folder_is_ignored(with_fmus, tmp_path):
    spec = parse_spec(_with_export([2]).encode())
    d = tmp_path / NAME
    assert generate(spec, d, built=build(spec, run_check=False)).written
    (d / "build").mkdir()
    (d / "build" / f"{NAME}_fmi3.fmu").write_bytes(b"not an FMU")  # the user's: ignored
    assert verify(d).ok
    (d / f"{NAME}_fmi3.fmu").write_bytes((with_fmus / f"{NAME}_fmi3.fmu").read_bytes())
    with pytest.raises(DesignerError, match=f"{NAME}_fmi3.fmu in .* is not part of this design"):
        load_generated(d)


@one_worker("with_fmus")
def test_regenerating_without_export_removes_the_fmus(with_fmus, tmp_path):
    d = _copy(with_fmus, tmp_path / NAME)
    spec = parse_spec(BASE.encode())
    assert generate(spec, d, built=build(spec, run_check=False)).written
    assert not list(d.glob("*.fmu")) and verify(d).ok


@pytest.mark.parametrize("expr", ["sqrt(e1)", "1/e1"])
def test_export_refuses_a_design_verify_refuses(expr, tmp_path, capsys):
    """Intact files (generated without the checks that would have refused the design), a step that
    faults on verify's nominal inputs: export says so in one line, exit 1, and writes nothing."""
    text = BASE.replace('tau = "-beta*e2 - rho*sign(sigma)"', f'tau = "-beta*e2 - rho*sign(sigma) + 0.001*{expr}"')
    d = write_files(build(parse_spec(text.encode()), run_check=False).files, tmp_path / NAME)
    load_generated(d)  # the directory itself is intact
    assert not verify(d).ok
    capsys.readouterr()
    out = tmp_path / "x.fmu"
    assert main(["export", "fmu", str(d), "--fmi", "2", "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "fails designer verify" in err and "faults on finite inputs" in err, err
    assert not out.exists()
