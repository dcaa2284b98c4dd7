"""Issue 13, class 4 and the manifest part of class 12: ``verify`` runs only what it checked.

The rule: verify regenerates the design from the spec its manifest stores and holds DIR to the
result -- it refuses a manifest that lacks a file the design has or lists another, a file whose
bytes differ (also when the manifest was re-hashed to match the edit), a stale file of an earlier
design, and a malformed manifest (exit 1, one line on stderr, never exit 3 or a traceback); it
never puts DIR on an include path and ignores any other file in it.  Every tamper below carries a
live payload (a marker file written by the edited reference or a constructor in the C), and the
payloads are shown to run when compiled or executed directly -- so "the marker is absent" means
verify did not run them, on the host and on every cross target.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import tomllib

import pytest
from conftest import EXAMPLES, need_tool, one_worker, to_toml

from designer.build import MANIFEST, artefact_names, build
from designer.cli import main
from designer.spec import load_spec
from designer.util.files import write_files

#: compiles, cross-builds or runs whole commands: the full suite's, not the fast subset's
pytestmark = pytest.mark.slow

#: the tools each verify target needs
TOOLS = {"host": ("gcc",), "sanitize": ("gcc",), "ppc": ("powerpc-linux-gnu-gcc", "qemu-ppc"),
         "armhf": ("arm-linux-gnueabihf-gcc", "qemu-arm")}  # fmt: skip
TARGETS = list(TOOLS)


def _need(target):
    for tool in TOOLS[target]:
        need_tool(tool)


@pytest.fixture(scope="module")
def pristine(tmp_path_factory):
    """name -> a directory ``designer generate`` wrote (paper_sim; pneumatic_rig, with [io])."""
    root = tmp_path_factory.mktemp("pristine")
    out = {}
    assert main(["generate", str(EXAMPLES / "paper_sim.toml"), "--out", str(root / "paper_sim")]) == 0
    # the rig as shipped fails (l.sim) on its own model (issue 22), so generate refuses it: its
    # directory is written from the same build without the checks -- the files are the subject here
    write_files(build(load_spec(EXAMPLES / "pneumatic_rig.toml"), run_check=False).files, root / "pneumatic_rig")
    for name in ("paper_sim", "pneumatic_rig"):
        out[name] = root / name
    return out


@pytest.fixture
def copy_of(pristine, tmp_path):
    def _copy(name="paper_sim"):
        d = tmp_path / f"dir_{name}"
        shutil.copytree(pristine[name], d)
        return d

    return _copy


def _manifest(d):
    return json.loads((d / MANIFEST).read_text(encoding="utf-8"))


def _save(d, man):
    (d / MANIFEST).write_text(json.dumps(man, indent=2), encoding="utf-8")


def _rehash(d, *names):
    """The manifest made consistent with the files' current bytes, as a tamperer would."""
    man = _manifest(d)
    for n in names:
        man["files"][n] = hashlib.sha256((d / n).read_bytes()).hexdigest()
    _save(d, man)


def _refused(capsys, d, *words, target="host"):
    """verify DIR exits 1 or 2 with one line on stderr naming ``words``; returns the line."""
    capsys.readouterr()
    rc = main(["verify", str(d), "--target", target])
    cap = capsys.readouterr()
    err = cap.err
    assert rc in (1, 2), (rc, err, cap.out[-2000:])
    assert err.count("\n") == 1 and err.endswith("\n") and err.startswith("designer: "), err
    assert "internal error" not in err and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)
    return err


def _ref_payload(marker):
    return f"\nopen({str(marker)!r}, 'w').write('the edited reference ran')\n"


def _c_payload(marker):
    return ("\n#include <stdio.h>\n__attribute__((constructor)) static void designer_tampered(void)\n"
            f"{{\n    FILE *f = fopen(\"{marker}\", \"w\");\n    if (f) {{ (void)fputs(\"ran\", f); (void)fclose(f); }}\n}}\n")


# --------------------------------------------------------------------------- the payloads are live
@one_worker("pristine")
def test_the_payloads_run_when_executed_directly(pristine, tmp_path):
    """Control: the tampered reference, executed, and the tampered C, compiled and loaded, do
    write their markers -- so their absence below is verify's doing."""
    need_tool("gcc")
    import ctypes

    from designer.util.cc import compile_shared
    from designer.verification.reference import load_reference

    d = pristine["paper_sim"]
    m1, m2 = tmp_path / "ref_ran", tmp_path / "ctor_ran"
    load_reference((d / "paper_sim_ref.py").read_text() + _ref_payload(m1), "paper_sim")
    assert m1.is_file()
    lib = compile_shared({"paper_sim.h": (d / "paper_sim.h").read_text(),
                          "paper_sim.c": (d / "paper_sim.c").read_text() + _c_payload(m2)},
                         "paper_sim.c", libname="libtampered", cache=False)  # fmt: skip
    ctypes.CDLL(str(lib))
    assert m2.is_file()


@one_worker("pristine")
def test_pristine_directories_pass_and_hold_the_designs_files(pristine, capsys):
    """Control: an untouched directory verifies (exit 0), and holds exactly the files the
    generator says the design has (plus the manifest, which lists the others)."""
    need_tool("gcc")
    for name, d in pristine.items():
        spec = load_spec(EXAMPLES / f"{name}.toml")
        names = artefact_names(spec)
        assert {p.name for p in d.iterdir()} == names
        assert set(_manifest(d)["files"]) == names - {MANIFEST}
        assert (f"{name}_isr.c" in names) == (name == "pneumatic_rig")
    assert main(["verify", str(pristine["paper_sim"])]) == 0, capsys.readouterr()


# --------------------------------------------------------------------------- files left out, files edited
@pytest.mark.parametrize("target", TARGETS)
def test_reference_left_out_of_the_manifest_is_not_run(copy_of, tmp_path, capsys, target):
    _need(target)
    d = copy_of()
    marker = tmp_path / "ref_ran"
    man = _manifest(d)
    del man["files"]["paper_sim_ref.py"]
    _save(d, man)
    ref = d / "paper_sim_ref.py"
    ref.write_text(ref.read_text() + _ref_payload(marker))
    _refused(capsys, d, "lacks paper_sim_ref.py", target=target)
    assert not marker.exists()
    # listed again, with the edited file's hash: the regenerated reference is what counts
    _rehash(d, "paper_sim_ref.py")
    _refused(capsys, d, "paper_sim_ref.py", "hash mismatch", target=target)
    assert not marker.exists()


@pytest.mark.parametrize("target", TARGETS)
def test_empty_file_list_and_a_constructor_in_the_c(copy_of, tmp_path, capsys, target):
    _need(target)
    d = copy_of()
    marker = tmp_path / "ctor_ran"
    c = d / "paper_sim.c"
    c.write_text(c.read_text() + _c_payload(marker))
    orig = _manifest(d)
    _save(d, {**orig, "files": {}})
    _refused(capsys, d, "lacks CMakeLists.txt, Makefile, paper_sim.c, paper_sim.h, paper_sim_example.c, paper_sim_ref.py",
             target=target)  # fmt: skip
    assert not marker.exists()
    # the full list back, the edited C re-hashed: refused all the same
    _save(d, orig)
    _rehash(d, "paper_sim.c")
    _refused(capsys, d, "paper_sim.c", "hash mismatch", target=target)
    assert not marker.exists()


@pytest.mark.parametrize("name", ["paper_sim", "pneumatic_rig"])
def test_every_file_edited_harmlessly_and_rehashed_is_refused(copy_of, capsys, name):
    """A comment appended to each file in turn, the manifest re-hashed consistently: the
    comparison would pass such an edit, the regeneration refuses it (the ISR included)."""
    for fname in sorted(artefact_names(load_spec(EXAMPLES / f"{name}.toml")) - {MANIFEST}):
        d = copy_of(name)
        p = d / fname
        p.write_text(p.read_text() + ("\n# edited\n" if fname.endswith(".py") else "\n/* edited */\n"))
        _rehash(d, fname)
        _refused(capsys, d, fname, "hash mismatch")
        shutil.rmtree(d)


def test_edited_spec_with_a_consistent_hash_is_refused(copy_of, capsys):
    """rho changed in spec_source and spec_sha256 recomputed: the files are not that spec's."""
    d = copy_of()
    man = _manifest(d)
    assert "rho = 150.0" in man["spec_source"]
    man["spec_source"] = man["spec_source"].replace("rho = 150.0", "rho = 151.0")
    man["spec_sha256"] = hashlib.sha256(man["spec_source"].encode()).hexdigest()
    _save(d, man)
    _refused(capsys, d, "hash mismatch")


# --------------------------------------------------------------------------- unlisted files, include paths
SHADOWS = ("math.h", "string.h", "stdio.h", "stdlib.h", "paper_sim_harness.c", "paper_sim_helpers_test.c")


@pytest.mark.parametrize("target", [t if t == "host" else pytest.param(t, marks=pytest.mark.slow) for t in TARGETS])
def test_unlisted_files_are_ignored_and_dir_is_never_on_an_include_path(copy_of, capsys, monkeypatch, target):
    """Headers that would shadow the system's (and a harness) in DIR, each an #error: verify
    passes -- none was seen -- and no compiler command names DIR or any -I/-iquote/-isystem
    path; listing one of them in the manifest is refused."""
    _need(target)
    d = copy_of()
    for s in SHADOWS:
        (d / s).write_text(f'#error "{s} was picked up from DIR"\n')
    seen = []
    real = subprocess.run

    def spy(cmd, *a, **kw):
        seen.append((list(map(str, cmd)) if isinstance(cmd, (list, tuple)) else [str(cmd)], kw.get("cwd")))
        return real(cmd, *a, **kw)

    monkeypatch.setattr(subprocess, "run", spy)
    capsys.readouterr()
    rc = main(["verify", str(d), "--target", target])
    out = capsys.readouterr()
    assert rc == 0, out.out[-3000:] + out.err
    compiles = [(c, cwd) for c, cwd in seen if any(a.endswith(".c") for a in c)]
    assert compiles, seen  # the spy saw the compiler
    for cmd, cwd in compiles:
        assert not any(a.startswith(("-I", "-iquote", "-isystem", "-idirafter", "-L")) for a in cmd), cmd
        assert not any(str(d) in a for a in cmd), cmd
        assert cwd is None or str(d) not in str(cwd), cwd
    monkeypatch.undo()
    _save(d, {**_manifest(d), "files": {**_manifest(d)["files"], "math.h": hashlib.sha256(b"x").hexdigest()}})
    _refused(capsys, d, "lists math.h, which this design does not have")


# --------------------------------------------------------------------------- stale files
def test_stale_isr_is_removed_by_generate_and_refused_by_verify(copy_of, tmp_path, capsys):
    d = copy_of("pneumatic_rig")
    isr = {n: (d / n).read_bytes() for n in ("pneumatic_rig_isr.c", "pneumatic_rig_isr.h")}
    doc = tomllib.loads((EXAMPLES / "pneumatic_rig.toml").read_text())
    for key in ("io", "simulation", "uncertainty"):  # the rig's plant model needs [io]: both go
        del doc[key]
    spec = tmp_path / "no_io.toml"
    spec.write_text(to_toml(doc))
    assert main(["generate", str(spec), "--out", str(d)]) == 0
    assert not any((d / n).exists() for n in isr)  # generate removed the earlier design's ISR
    assert {p.name for p in d.iterdir()} == artefact_names(load_spec(spec))
    for n, data in isr.items():  # either file put back: refused
        (d / n).write_bytes(data)
        _refused(capsys, d, n, "not part of this design")
        (d / n).unlink()
    # listed in the manifest with its hash: this design has no ISR
    (d / "pneumatic_rig_isr.c").write_bytes(isr["pneumatic_rig_isr.c"])
    _rehash(d, "pneumatic_rig_isr.c")
    _refused(capsys, d, "lists pneumatic_rig_isr.c, which this design does not have")


# --------------------------------------------------------------------------- malformed manifests
def _text(d):
    return (d / MANIFEST).read_text(encoding="utf-8")


def _set(**changes):
    def apply(d):
        man = _manifest(d)
        man.update(changes)
        _save(d, man)

    return apply


def _raw(text_of):
    def apply(d):
        data = text_of(d)
        (d / MANIFEST).write_bytes(data if isinstance(data, bytes) else data.encode("utf-8"))

    return apply


def _sha_of_other(d):
    man = _manifest(d)
    man["spec_sha256"] = hashlib.sha256(b"another spec").hexdigest()
    _save(d, man)


def _source_edited(d):
    man = _manifest(d)
    man["spec_source"] = man["spec_source"].replace("rho = 150.0", "rho = 151.0")
    _save(d, man)


def _duplicate_files(d):
    """The valid manifest, then a second "files" (a parser that keeps the last one reads {})."""
    text = _text(d).rstrip()
    assert text.endswith("}")
    (d / MANIFEST).write_text(text[:-1] + ', "files": {}}\n')


def _hash_not_hex(d):
    man = _manifest(d)
    man["files"]["paper_sim.c"] = "Z" * 64
    _save(d, man)


MALFORMED = {
    "files_is_a_list": (_set(files=["paper_sim.c", "paper_sim.h", "paper_sim_ref.py"]), "'files'"),
    "files_is_null": (_set(files=None), "'files'"),
    "spec_source_is_a_number": (_set(spec_source=5), "'spec_source'"),
    "spec_source_is_a_list": (_set(spec_source=["name = 'x'"]), "'spec_source'"),
    "spec_source_lone_surrogate": (_raw(lambda d: _text(d).replace('"spec_source": "', '"spec_source": "\\ud800', 1)),
                                   "surrogate"),
    "name_is_an_object": (_set(name={}), "'name'"),
    "version_missing": (_raw(lambda d: json.dumps({k: v for k, v in _manifest(d).items() if k != "version"})),
                        "'version'"),
    "version_other": (_set(version="0.0.1"), "0.0.1"),
    "spec_sha256_of_another_spec": (_sha_of_other, "spec_sha256"),
    "spec_source_edited": (_source_edited, "spec_sha256"),
    "deep_arrays_100000": (_raw(lambda d: "[" * 100_000 + "]" * 100_000), "deeper"),
    "deep_objects_100000": (_raw(lambda d: '{"files": ' + '{"a": ' * 100_000 + "1" + "}" * 100_000 + "}"), "deeper"),
    "deep_in_a_string_is_fine_but_not_a_manifest": (_raw(lambda d: json.dumps({"x": "[" * 100_000})), "'files'"),
    "huge_50MB": (_raw(lambda d: b" " * (50 * 1024 * 1024) + _text(d).encode()), "larger than"),
    "not_json": (_raw(lambda d: "{not json"), "not valid JSON"),
    "not_utf8": (_raw(lambda d: b"\xff\xfe" + _text(d).encode()), "UTF-8"),
    "top_level_array": (_raw(lambda d: "[" + _text(d) + "]"), "not a JSON object"),
    "duplicate_key": (_duplicate_files, "twice"),
    "number_of_5000_digits": (_raw(lambda d: '{"files": 1' + "0" * 5000 + "}"), "not valid JSON"),
    "name_other": (_set(name="other_name"), "other_name"),
    "hash_not_hex": (_hash_not_hex, "not a sha256"),
    "empty_file": (_raw(lambda d: b""), "not valid JSON"),
    "manifest_is_a_directory": (lambda d: ((d / MANIFEST).unlink(), (d / MANIFEST).mkdir()), "not a regular file"),
    "manifest_missing": (lambda d: (d / MANIFEST).unlink(), "missing"),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_manifest_is_a_clean_refusal(copy_of, capsys, case):
    tamper, word = MALFORMED[case]
    d = copy_of()
    tamper(d)
    _refused(capsys, d, word)


def test_manifest_that_is_a_fifo_is_refused_without_blocking(copy_of):
    d = copy_of()
    (d / MANIFEST).unlink()
    os.mkfifo(d / MANIFEST)
    res = subprocess.run([sys.executable, "-m", "designer.cli", "verify", str(d)], capture_output=True, text=True,
                         timeout=120, check=False)  # fmt: skip
    assert res.returncode == 1 and res.stderr.count("\n") == 1 and "not a regular file" in res.stderr, res.stderr
