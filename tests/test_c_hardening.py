"""Issue 13, classes 6, 7, 9 and 10: the generated C under ordinary build flags, names that would
break it, the fixed-rate entry on 32-bit targets, and finite garbage on the inputs.

Every expectation is derived here independently of the generator: the compilers say which
macros exist and which flags delete what, the reference x_d(t) is evaluated in Python at
t = k*Ts, the clock-fault counts follow from the readings fed in, and the garbage sample is
compared with a run that never saw it.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import random
import re
import shutil
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from conftest import EXAMPLES, IN_CI, ROOT, make_spec, need_tool, to_toml

from designer.build import build
from designer.cli import main
from designer.codegen import Target
from designer.codegen.c import BACKEND as C
from designer.engine.loop import Loop
from designer.errors import SpecError
from designer.lowering import lower
from designer.model import build_model
from designer.spec import load_spec, parse_spec
from designer.spec.load import MAX_NAME_LEN, NAME_RE
from designer.symbolic.c_library import C99_LIBRARY, C_LIBRARY_NAMES, SYSTEM_HEADERS
from designer.symbolic.names import C_KEYWORDS, CONFIG_FAULT_FIELD, FAULT_CONFIG
from designer.util.cc import FLAGS, STRICT, compile_shared
from designer.util.files import write_files
from designer.verification.host import CController
from designer.verification.manifest import load_generated
from designer.verification.sequences import verify_sequences
from designer.verification.targets import TARGETS, patch_isa300_mffs

#: compiles, cross-builds or runs whole commands: the full suite's, not the fast subset's
pytestmark = pytest.mark.slow

GEN = ROOT / "generated"
C99_HEADERS = ("assert.h", "complex.h", "ctype.h", "errno.h", "fenv.h", "float.h", "inttypes.h", "iso646.h",
               "limits.h", "locale.h", "math.h", "setjmp.h", "signal.h", "stdarg.h", "stdbool.h", "stddef.h",
               "stdint.h", "stdio.h", "stdlib.h", "string.h", "tgmath.h", "time.h", "wchar.h", "wctype.h")
#: the modes the names are collected in: strict ISO, the compilers' default, GNU with every extension
MODES = (("-std=c99",), (), ("-std=gnu11", "-D_GNU_SOURCE"))
#: the host compilers and the cross compilers of designer verify --target (those installed are used)
COMPILERS = ("gcc", "clang", TARGETS["ppc"].cc, TARGETS["armhf"].cc)
PARAM_RE = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


def _run(cmd, **kw):
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False, **kw)


# ---------------------------------------------------------------------------------------------
# class 6: C that breaks or silently changes under ordinary build flags
# ---------------------------------------------------------------------------------------------

FAST_FLAGS = {  # flag -> the #error text it must trigger (the file's name is prepended)
    "-ffast-math": "-ffast-math / -Ofast remove",
    "-Ofast": "-ffast-math / -Ofast remove",
    "-ffinite-math-only": "-ffinite-math-only removes",
}
#: the builds that must give the normal build's outputs bit for bit.  -march=native gives the
#: compiler fused multiply-adds (the host must have them, see _fma); the last is gcc's GNU-mode
#: default spelled out (-ffp-contract=fast), which the -ffp-contract=off of STRICT would hide
CONTRACT_VARIANTS = {
    "-march=native -O3": ("-march=native", "-O3"),
    "-march=native -ffp-contract=fast": ("-march=native", "-ffp-contract=fast"),
    "-std=gnu11 -march=native -O3 -ffp-contract=fast": ("-std=gnu11", "-march=native", "-O3", "-ffp-contract=fast"),
}
#: the pragma block of the generated sources (templates/c/ieee_guard.jinja), for the control build
PRAGMAS = re.compile(r"#if defined\(__clang__\)\n#pragma STDC FP_CONTRACT OFF\n.*?\n#endif\n(?=\n)", re.DOTALL)


@cache
def _c_files() -> dict[str, dict[str, str]]:
    """file under test -> the sources it needs: the committed controller and ISR, and the
    simulation loop and the test harness the tools generate for the paper example."""
    ps = {n: (GEN / "paper_sim" / n).read_text() for n in ("paper_sim.c", "paper_sim.h")}
    rig = {n: (GEN / "pneumatic_rig" / n).read_text()
           for n in ("pneumatic_rig.h", "pneumatic_rig_isr.h", "pneumatic_rig_isr.c")}  # fmt: skip
    loop = Loop(load_spec(EXAMPLES / "paper_sim.toml"), compile=False)
    sim = loop.print_sources(structural=False)
    harness = C.tool("harness", loop.target())
    assert set(sim) >= {"paper_sim_sim.c", "paper_sim.h"}
    return {
        "paper_sim.c": ps,
        "pneumatic_rig_isr.c": rig,
        "paper_sim_sim.c": {"paper_sim.h": sim["paper_sim.h"], "paper_sim_sim.c": sim["paper_sim_sim.c"]},
        "paper_sim_harness.c": {"paper_sim.h": ps["paper_sim.h"], **harness},
    }


def _syntax(cc, sources, main_file, extra, tmp_path):
    for n, text in sources.items():
        (tmp_path / n).write_text(text)
    return _run([cc, *STRICT, *extra, "-fsyntax-only", str(tmp_path / main_file)], cwd=tmp_path)


@pytest.mark.parametrize("cc", ["gcc", "clang"])
@pytest.mark.parametrize("fname", ["paper_sim.c", "pneumatic_rig_isr.c", "paper_sim_sim.c", "paper_sim_harness.c"])
def test_fast_math_builds_are_refused(cc, fname, tmp_path):
    """-ffast-math, -Ofast and -ffinite-math-only delete the NaN guards: each generated C file with
    arithmetic refuses them with its #error; the same command without the flag builds."""
    need_tool(cc)
    sources = _c_files()[fname]
    ok = _syntax(cc, sources, fname, (), tmp_path)
    assert ok.returncode == 0, ok.stderr
    for flag, text in FAST_FLAGS.items():
        res = _syntax(cc, sources, fname, (flag,), tmp_path)
        assert res.returncode != 0, f"{cc} {flag} built {fname}"
        assert f"{fname}: {text}" in res.stderr, res.stderr


def test_clang_O3_fast_math_is_refused(tmp_path):
    """The NaN-sticking build of the issue (clang -O3 -ffast-math: one NaN left w_hat = NaN for
    good) does not produce an object."""
    need_tool("clang")
    for n, text in _c_files()["paper_sim.c"].items():
        (tmp_path / n).write_text(text)
    res = _run(["clang", *STRICT, "-O3", "-ffast-math", "-c", "paper_sim.c", "-o", "p.o"], cwd=tmp_path)
    assert res.returncode != 0 and not (tmp_path / "p.o").exists()
    assert "paper_sim.c: -ffast-math / -Ofast remove the NaN guard" in res.stderr


def test_header_states_the_required_flags():
    h = (GEN / "paper_sim" / "paper_sim.h").read_text()
    assert "cc -std=c99 -O2 -ffp-contract=off -c paper_sim.c" in h
    for flag in ("-ffast-math", "-Ofast", "-ffinite-math-only", "-fno-honor-nans", "-ffp-contract=fast"):
        assert flag in h, flag
    for f in ("paper_sim/paper_sim.c", "pneumatic_rig/pneumatic_rig_isr.c", "pneumatic_rig/pneumatic_rig.c"):
        text = (GEN / f).read_text()
        assert "#pragma STDC FP_CONTRACT OFF" in text and '#pragma GCC optimize("fp-contract=off")' in text
        assert "#pragma clang fp exceptions(strict)" in text
        assert PRAGMAS.search(text), f


def _fma(cc) -> bool:
    res = _run([cc, "-march=native", "-dM", "-E", "-x", "c", "/dev/null"])
    return res.returncode == 0 and ("#define __FMA__ " in res.stdout or "#define __FP_FAST_FMA " in res.stdout)


@cache
def _generated(example):
    gen = load_generated(GEN / example)
    return gen, verify_sequences(gen.model, gen.reference)


def _trace(cc, example, extra, monkeypatch, cache_dir, source=None) -> np.ndarray:
    """Outputs and next states, over the verify sequences, of ``example`` built by ``cc`` with
    util.cc's flags and ``extra`` (later flags win); every row, every sequence, stacked."""
    gen, seqs = _generated(example)
    name = gen.spec.name
    monkeypatch.setenv("CC", cc)
    monkeypatch.setenv("DESIGNER_CACHE_DIR", str(cache_dir))
    srcs = {f"{name}.h": gen.text(f"{name}.h"), f"{name}.c": source if source is not None else gen.text(f"{name}.c")}
    lib = compile_shared(srcs, f"{name}.c", libname=f"lib{name}", extra=extra)
    ctl = CController(lib, gen.ir)
    snames = [st.name for st in gen.ir.states]
    parts = [np.hstack(ctl.run_with_states(seq.inputs, snames, seq.states)) for seq in seqs]
    return np.ascontiguousarray(np.vstack(parts), dtype=np.float64)


def _bits_differ(a, b) -> int:
    assert a.shape == b.shape
    return int(np.count_nonzero(a.view(np.uint64) != b.view(np.uint64)))


@pytest.mark.parametrize("example", ["paper_sim", "pneumatic_rig"])
@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_contraction_cannot_change_the_step(cc, example, monkeypatch, tmp_path):
    """-march=native -O3 and -ffp-contract=fast (with the FMA the host has) give the normal build's
    outputs and states bit for bit over the verify sequences -- and the same source without its
    pragmas does not (so the builds do fuse, and the pragmas are what keeps them exact)."""
    need_tool(cc)
    if not _fma(cc):
        pytest.skip(f"{cc} -march=native has no fused multiply-add on this host: contraction cannot change a result")
    base = _trace(cc, example, (), monkeypatch, tmp_path)
    assert base.shape[0] > 20_000
    for label, extra in CONTRACT_VARIANTS.items():
        got = _trace(cc, example, extra, monkeypatch, tmp_path)
        assert _bits_differ(base, got) == 0, f"{cc} {label}: the step changed"
    gen, _ = _generated(example)
    stripped, n = PRAGMAS.subn("", gen.text(f"{example}.c"))
    assert n == 1
    fused = _trace(cc, example, CONTRACT_VARIANTS["-march=native -ffp-contract=fast"], monkeypatch, tmp_path, stripped)
    assert _bits_differ(base, fused) > 0, "the control build without the pragmas did not fuse: the test proves nothing"


# ---------------------------------------------------------------------------------------------
# class 7: names that break the C
# ---------------------------------------------------------------------------------------------


def _installed(compilers=COMPILERS):
    found = [cc for cc in compilers if shutil.which(cc)]
    for cc in ("gcc", "clang"):
        need_tool(cc)
    return found


@cache
def _compiler_macros() -> dict[str, str]:
    """name -> where it was seen: every macro without a leading underscore that the C99 headers
    define, or the compilers predefine, under each compiler and mode installed."""
    import tempfile

    found = {}
    with tempfile.TemporaryDirectory() as d:
        headers = Path(d) / "headers.c"
        headers.write_text("".join(f"#include <{h}>\n" for h in C99_HEADERS))
        empty = Path(d) / "empty.c"
        empty.write_text("")
        for cc in _installed():
            for mode in MODES:
                for src in (headers, empty):
                    res = _run([cc, *mode, "-dM", "-E", str(src)])
                    assert res.returncode == 0, f"{cc} {mode}: {res.stderr[:500]}"
                    for m in re.finditer(r"^#define ([A-Za-z][A-Za-z0-9_]*)", res.stdout, re.MULTILINE):
                        found.setdefault(m.group(1), f"{cc} {' '.join(mode) or '(default mode)'} {src.stem}")
    return found


def _refusal(name: str) -> SpecError:
    doc = make_spec(**{"plant.f": "a_ok*x", "plant.params": {"a_ok": 1.0, name: 1.0}})
    with pytest.raises(SpecError) as err:
        parse_spec(to_toml(doc).encode())
    return err.value


def test_c_library_holds_every_macro_the_compilers_define():
    """The claim of designer/symbolic/c_library.py: every macro name (no leading underscore) of
    the 24 C99 headers and every predefined one, from gcc, clang and the cross compilers in
    -std=c99, default and -std=gnu11 -D_GNU_SOURCE mode, is in its sets."""
    macros = _compiler_macros()
    assert len(macros) > 1000 and {"NULL", "NAN", "EOF", "errno", "linux", "unix", "INT_MAX", "M_PI"} <= set(macros)
    missing = sorted(n for n in macros if n not in C_LIBRARY_NAMES)
    assert not missing, "c_library.py misses: " + ", ".join(f"{n} ({macros[n]})" for n in missing[:40])


def test_every_compiler_macro_is_refused_as_a_parameter():
    """... and the loader refuses each of them as a plant parameter, naming the key (an invalid
    identifier or one over 31 characters is refused too, for that reason)."""
    macros = _compiler_macros()
    for name in sorted(macros):
        err = _refusal(name)
        assert err.key == f"plant.params.{name}", (name, macros[name], err.key, err.message)
        if PARAM_RE.match(name) and len(name) <= 31:  # refused as a name of C, not by accident
            assert any(w in err.message for w in ("C99 standard headers", "C library", "compilers predefine",
                                                  "keyword")), (name, err.message)  # fmt: skip


def test_c99_functions_declared_by_the_headers_are_refused(tmp_path):
    """The functions the C99 headers declare under -std=c99 (gcc -aux-info: Annex B's functions
    as this libc has them) are all refused as parameters."""
    need_tool("gcc")
    src = tmp_path / "h.c"
    src.write_text("".join(f"#include <{h}>\n" for h in C99_HEADERS))
    aux = tmp_path / "aux.txt"
    res = _run(["gcc", "-std=c99", "-aux-info", str(aux), "-c", str(src), "-o", str(tmp_path / "h.o")])
    assert res.returncode == 0, res.stderr
    funcs = set()
    for line in aux.read_text().splitlines():
        if line.startswith("/* ") and "*/" in line:  # /* file:line:NC */ extern int printf (...);
            called = re.findall(r"([A-Za-z_]\w*) \(", line.split("*/", 1)[1])
            named = [w for w in called if w not in C_KEYWORDS]
            if named and not named[0].startswith("_"):
                funcs.add(named[0])
    assert {"printf", "sqrt", "memcpy", "strtod", "wcstoull", "feclearexcept", "cbrtl"} <= funcs, sorted(funcs)[:20]
    for name in sorted(funcs):
        assert name in C_LIBRARY_NAMES, name
        assert _refusal(name).key == f"plant.params.{name}"


def test_c99_identifiers_sample_end_to_end(write_spec, capsys):
    """40 identifiers of C99 Annex B (c_library.C99_LIBRARY), through `designer check`: exit 2,
    one line naming the key."""
    names = sorted(n for n in C99_LIBRARY if PARAM_RE.match(n))
    sample = random.Random(13).sample(names, 40)
    for must in ("NULL", "NAN", "INFINITY", "HUGE_VAL", "FP_NAN", "EOF", "errno", "INT_MAX"):
        if must not in sample:
            sample.append(must)
    for name in sample:
        doc = make_spec(**{"plant.f": "a_ok*x", "plant.params": {"a_ok": 1.0, name: 2.0}})
        path = write_spec(doc, f"{name}.toml")
        assert main(["check", str(path)]) == 2, name
        cap = capsys.readouterr()
        lines = cap.err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"designer: invalid spec: plant.params.{name}: "), cap.err
        assert cap.out == ""


def test_names_near_the_library_are_accepted():
    """The refusal is by name, not blanket: an identifier next to a library one parses."""
    for name in ("NULL_gain", "nan_x", "linux2", "eofs", "Kp"):
        doc = make_spec(**{"plant.f": f"{name}*x", "plant.params": {name: 1.0}})
        assert name in parse_spec(to_toml(doc).encode()).plant.params


def _search_dirs(cc) -> list[Path]:
    res = _run([cc, "-E", "-v", "-x", "c", "/dev/null"])
    text = res.stderr
    block = text[text.index("#include <...> search starts here:"):text.index("End of search list.")]
    return [Path(ln.strip()).resolve() for ln in block.splitlines()[1:] if ln.strip()]


@cache
def _shadowable_headers() -> dict[str, str]:
    """name -> where: the top-level headers a build of the generated C opens (every header the 24
    C99 headers pull in, found directly in a search directory -- a NAME.h in -I DIR would be
    found first), and the compilers' own resource headers; for each compiler and mode."""
    import tempfile

    found = {}
    with tempfile.TemporaryDirectory() as d:
        src = Path(d) / "h.c"
        src.write_text("".join(f"#include <{h}>\n" for h in C99_HEADERS))
        for cc in _installed():
            dirs = set(_search_dirs(cc))
            for mode in MODES:
                res = _run([cc, *mode, "-M", str(src)])
                assert res.returncode == 0, res.stderr[:500]
                for dep in res.stdout.replace("\\\n", " ").split()[2:]:
                    p = Path(dep).resolve()
                    if p.suffix == ".h" and p.parent in dirs:
                        found.setdefault(p.stem, f"{cc} {' '.join(mode)}: {dep}")
            res = _run([cc, "-print-file-name=include"])
            inc = Path(res.stdout.strip())
            for h in inc.glob("*.h") if inc.is_dir() else ():
                found.setdefault(h.stem, f"{cc} resource dir {inc}")
    return {n: w for n, w in found.items() if NAME_RE.match(n) and len(n) <= MAX_NAME_LEN}


def test_spec_name_of_a_system_header_is_refused():
    """`name = "features"` (glibc's features.h, which <stdio.h> includes) and every other header
    a build opens or a compiler ships is refused, naming the key."""
    heads = _shadowable_headers()
    assert {"features", "stdio", "math", "stddef"} <= set(heads), sorted(heads)
    for name in sorted(heads):
        with pytest.raises(SpecError) as err:
            parse_spec(to_toml(make_spec(name=name)).encode())
        assert err.value.key == "name", (name, heads[name])
    for name in sorted(n for n in SYSTEM_HEADERS if NAME_RE.match(n) and len(n) <= MAX_NAME_LEN):
        with pytest.raises(SpecError):
            parse_spec(to_toml(make_spec(name=name)).encode())


def test_features_spec_name_end_to_end(write_spec, capsys):
    path = write_spec(make_spec(name="features"))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("designer: invalid spec: name: ") and "features.h" in err[0]


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_spec_name_is_only_a_prefix(cc, tmp_path):
    """A spec name needs to avoid header file names only: `linux` (a macro gcc predefines in GNU
    mode) and `sqrt` (a C function) are names of controllers that build in every mode."""
    need_tool(cc)
    for name in ("linux", "sqrt"):
        spec = parse_spec(to_toml(make_spec(name=name)).encode())
        files = C.artefacts(Target(lower(build_model(spec)), spec.meta))
        d = tmp_path / name
        d.mkdir()
        for fname, text in files.items():
            (d / fname).write_text(text)
        for mode in MODES:
            flags = [*FLAGS["opt"], *FLAGS["warnings"], *FLAGS["exact"], *mode]
            res = _run([cc, *flags, "-c", f"{name}.c", "-o", f"{name}.o"], cwd=d)
            assert res.returncode == 0, (name, mode, res.stderr)


# ---------------------------------------------------------------------------------------------
# class 9: the ISR on 32-bit targets
# ---------------------------------------------------------------------------------------------

ISR_DRIVER = r"""
#include "pneumatic_rig_isr.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The board, as the test plays it: a fixed sensor, a discarded valve, a clock set per sample. */
static double board_clock;

double pneumatic_rig_io_read_position_volts(void) { return 5.0; }
void pneumatic_rig_io_write_valve_volts(double volts) { (void)volts; }
double pneumatic_rig_io_time(void) { return board_clock; }
int pneumatic_rig_io_ude_enable(void) { return 1; }

/* stdin, one command a line: "I" init; "K ticks" set the sample counter; "S clock" one sample
 * with the board's clock at `clock` (strtod: decimal, hex, inf, nan).  Each S prints
 * ticks overruns clock_faults xd xd_dot xd_ddot fault. */
int main(void)
{
    static char line[256];
    pneumatic_rig_isr_ctx_t *c = pneumatic_rig_isr_context();
    printf("L %u %u\n", (unsigned)(sizeof(unsigned long) * 8U), (unsigned)(sizeof(c->ticks) * 8U));
    while (fgets(line, (int)sizeof line, stdin) != NULL) {
        if (line[0] == 'I') {
            pneumatic_rig_isr_init();
        } else if (line[0] == 'K') {
            c->ticks = strtoull(line + 1, NULL, 10); /* (the mutant's 32-bit counter takes it modulo 2^32) */
        } else if (line[0] == 'S') {
            board_clock = strtod(line + 1, NULL);
            pneumatic_rig_isr();
            printf("S %llu %llu %llu %a %a %a %d\n", (unsigned long long)c->ticks, (unsigned long long)c->overruns,
                   (unsigned long long)c->clock_faults, c->in.xd, c->in.xd_dot, c->in.xd_ddot, c->out.fault);
        } else {
            return 2;
        }
    }
    return 0;
}
"""

TS = 1e-4  # the rig's sample time (examples/pneumatic_rig.toml), params->Ts of the ISR


def _isr_dir(tmp_path, isr_c=None, isr_h=None) -> Path:
    d = tmp_path / "isr"
    d.mkdir(exist_ok=True)
    for n in ("pneumatic_rig.h", "pneumatic_rig.c", "pneumatic_rig_isr.h", "pneumatic_rig_isr.c"):
        shutil.copyfile(GEN / "pneumatic_rig" / n, d / n)
    if isr_c is not None:
        (d / "pneumatic_rig_isr.c").write_text(isr_c)
    if isr_h is not None:
        (d / "pneumatic_rig_isr.h").write_text(isr_h)
    (d / "driver.c").write_text(ISR_DRIVER)
    return d


def _isr_targets():
    """(label, compiler, run prefix, static, isa300 patch) of every 32-bit target installed, and the host."""
    out = []
    for key in ("armhf", "ppc"):
        t = TARGETS[key]
        if shutil.which(t.cc) and shutil.which(t.emulator):
            out.append(pytest.param(key, id=key))
        else:
            out.append(pytest.param(key, id=key, marks=pytest.mark.skip(reason=f"{t.cc} or {t.emulator} not installed")))
    out.append(pytest.param("host", id="host"))
    return out


def _build_isr(d: Path, target: str, extra=(), host_cc="gcc") -> list[str]:
    if target == "host":
        cc, run_prefix, static, patch = need_tool(host_cc), [], False, False
    else:
        t = TARGETS[target]
        cc, static, patch = t.cc, (Path(t.sysroot) / "lib" / "libc.a").is_file(), t.isa300_mffs_to_mffs
        run_prefix = [t.emulator, *([] if static else ["-L", t.sysroot])]
    exe = d / f"driver_{target}"
    cmd = [cc, *STRICT, *extra, *(["-static"] if static else []), "-o", str(exe),
           str(d / "driver.c"), str(d / "pneumatic_rig_isr.c"), str(d / "pneumatic_rig.c"), "-lm"]  # fmt: skip
    res = _run(cmd, cwd=d)
    assert res.returncode == 0, res.stderr
    if patch and static:
        patch_isa300_mffs(exe)
    return [*run_prefix, str(exe)]


def _drive(run, commands):
    res = _run(run, input="".join(c + "\n" for c in commands))
    assert res.returncode == 0, (res.returncode, res.stderr[-2000:])
    lines = res.stdout.splitlines()
    bits = tuple(int(v) for v in lines[0].split()[1:])
    rows = []
    for ln in lines[1:]:
        f = ln.split()
        rows.append((int(f[1]), int(f[2]), int(f[3]), *(float.fromhex(v) for v in f[4:7]), int(f[7])))
    return bits, rows


def _reference(k: int):
    """x_d = 0.08 sin(0.2 t) and its derivatives at t = k*Ts, in the ISR's operation order."""
    t = float(k) * TS
    s, c = math.sin(0.2 * t), math.cos(0.2 * t)
    return 0.08 * s, 0.016 * c, -0.0032 * s


#: (clock reading, expected overruns, expected clock_faults after the sample); the first sample
#: has nothing to compare with; a non-finite reading is one fault and leaves nothing to compare
#: the next reading with; a backwards or huge jump is one fault and the new time base
CLOCK_SCRIPT = (
    *[(f"{k * TS!r}", 0, 0) for k in range(5)],
    ("nan", 0, 1), (f"{6 * TS!r}", 0, 1), (f"{7 * TS!r}", 0, 1),
    ("inf", 0, 2), (f"{9 * TS!r}", 0, 2),
    ("-inf", 0, 3), (f"{11 * TS!r}", 0, 3), (f"{12 * TS!r}", 0, 3),
    (f"{2 * TS!r}", 0, 4), (f"{3 * TS!r}", 0, 4),                      # backwards by 10 periods
    (f"{3 * TS + 1e9!r}", 0, 5), (f"{4 * TS + 1e9!r}", 0, 5),          # 1e13 periods ahead
    ("1e300", 0, 6), ("1e300", 0, 6),                                  # beyond any count; then on time
    ("-1e300", 0, 7), ("100.0", 0, 8),
    ("100.0003", 2, 8),                                                # 3 periods: 2 samples lost
    ("100.0004", 2, 8),
    ("1.7976931348623157e308", 2, 9), ("-1.7976931348623157e308", 2, 10),
)  # fmt: skip


def _clock_commands():
    return ["I", *(f"S {clock}" for clock, _, _ in CLOCK_SCRIPT)]


def _check_clock_rows(rows):
    assert len(rows) == len(CLOCK_SCRIPT)
    for k, (row, (clock, overruns, faults)) in enumerate(zip(rows, CLOCK_SCRIPT)):
        ticks, got_over, got_faults, *ref, fault = row
        assert (got_over, got_faults) == (overruns, faults), (k, clock, row)
        assert ticks == k + 1 and fault == 0  # every sample is executed: the clock only feeds the accounting
        assert ref == pytest.approx(_reference(k), rel=1e-13, abs=1e-300)  # x_d from the count, whatever the clock


COUNTER_STARTS = (2**32 - 3, 2**40 - 2)


def _counter_run(run):
    """(bits of unsigned long and of the counter, sample numbers, rows) for six samples from each
    start: init (no clock reading yet), the counter set as after that many samples, on time."""
    cmds = []
    for s in COUNTER_STARTS:
        cmds += ["I", f"K {s}", *[f"S {(s + j) * TS!r}" for j in range(6)]]
    bits, rows = _drive(run, cmds)
    return bits, [s + j for s in COUNTER_STARTS for j in range(6)], rows


@pytest.mark.parametrize("target", _isr_targets())
def test_isr_reference_continues_across_2_pow_32_ticks(target, tmp_path):
    """With the sample counter near 2^32 (and 2^40), x_d and its derivatives are those at t = k*Ts
    -- on armhf and PowerPC, whose unsigned long is 32 bits, as on the host -- and move smoothly."""
    bits, k, rows = _counter_run(_build_isr(_isr_dir(tmp_path), target))
    if target != "host":
        assert bits == (32, 64), bits  # a long would wrap here; the counter does not
    for kk, row in zip(k, rows):
        ticks, overruns, faults, *ref, fault = row
        assert ticks == kk + 1 and overruns == 0 and faults == 0 and fault == 0, row
        for got, want in zip(ref, _reference(kk)):
            assert got == pytest.approx(want, rel=1e-12, abs=1e-18), (kk, got, want)
    for start, run in zip(COUNTER_STARTS, (rows[:6], rows[6:])):
        # across 2^32 (and 2^40): dx_d = xd_dot*Ts to second order, give or take the rounding of
        # t = k*Ts (half an ulp of t: 2.9e-11 s at 2^32 samples, 7.5e-9 s at 2^40) and of x_d
        for j, (a, b) in enumerate(itertools.pairwise(run)):
            t = (start + j) * TS
            slack = abs(a[4]) * 2 * math.ulp(t) + 4 * math.ulp(a[3])
            assert abs((b[3] - a[3]) - a[4] * TS) <= abs(a[5]) * TS**2 + slack, (start + j, a, b)


@pytest.mark.parametrize("target", _isr_targets())
def test_isr_bad_clock_is_a_clock_fault_not_an_overrun(target, tmp_path):
    """NaN, +-inf, a backwards jump, a jump of 1e13 periods and +-DBL_MAX: each reading counts one
    clock fault and no overrun; a late sample still counts the samples lost; x_d goes on."""
    run = _build_isr(_isr_dir(tmp_path), target)
    _, rows = _drive(run, _clock_commands())
    _check_clock_rows(rows)


@pytest.mark.parametrize("target", [p for p in _isr_targets() if p.values[0] != "host"])
def test_isr_32_bit_counter_mutant_is_caught(target, tmp_path):
    """The former counter, an unsigned long, on a 32-bit target: the same check sees x_d jump."""
    h = (GEN / "pneumatic_rig" / "pneumatic_rig_isr.h").read_text()
    old = "    unsigned long long ticks;"
    assert h.count(old) == 1
    bits, k, rows = _counter_run(_build_isr(_isr_dir(tmp_path, isr_h=h.replace(old, "    unsigned long ticks;")), target))
    assert bits == (32, 32)
    worst = max(abs(row[3] - _reference(kk)[0]) for kk, row in zip(k, rows))
    assert worst > 1e-3  # x_d back near t = 0 (or wherever the wrapped count points): a jump of centimetres


UBSAN = (*FLAGS["sanitize"], "-fsanitize=float-cast-overflow")  # gcc leaves the cast check out of "undefined"


@pytest.mark.parametrize("cc", ["gcc", "clang"])
def test_isr_clock_guard_has_no_undefined_behaviour(cc, tmp_path):
    """The same clock script under -fsanitize=address,undefined,float-cast-overflow (no recovery):
    clean; and a mutant without the guard's upper bound is caught (the cast of 1e304 periods)."""
    need_tool(cc)
    probe = tmp_path / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    res = _run([cc, *UBSAN, "-o", str(tmp_path / "probe"), str(probe)])
    if res.returncode != 0:
        why = f"{cc} cannot link a sanitizer build here ({res.stderr.strip().splitlines()[0][:120]})"
        if IN_CI:  # .ci/run installs the sanitizer runtimes (libclang-rt-14-dev)
            pytest.fail(why)
        pytest.skip(why)
    d = _isr_dir(tmp_path)
    _, rows = _drive(_build_isr(d, "host", UBSAN, cc), _clock_commands())
    _check_clock_rows(rows)
    text = (GEN / "pneumatic_rig" / "pneumatic_rig_isr.c").read_text()
    guard = "!((periods >= 0.0) && (periods <= PNEUMATIC_RIG_ISR_MAX_GAP))"
    assert text.count(guard) == 1
    m = tmp_path / "mutant"
    m.mkdir()
    run = _build_isr(_isr_dir(m, text.replace(guard, "(periods < 0.0)")), "host", UBSAN, cc)
    res = _run(run, input="".join(c + "\n" for c in _clock_commands()))
    assert res.returncode != 0 and "runtime error" in res.stderr, res.stderr[-1000:]


# ---------------------------------------------------------------------------------------------
# class 10: finite garbage
# ---------------------------------------------------------------------------------------------

INPUTS = ("x", "y", "xd", "xd_dot", "xd_ddot")


@cache
def _paper():
    gen, seqs = _generated("paper_sim")
    return gen, next(s for s in seqs if s.name == "closed_loop").inputs[:4000].copy()


def _c_controller(tmp_path, monkeypatch):
    gen, _ = _paper()
    monkeypatch.setenv("DESIGNER_CACHE_DIR", str(tmp_path / "cache"))
    lib = compile_shared({n: gen.text(n) for n in ("paper_sim.h", "paper_sim.c")}, "paper_sim.c", libname="libpaper_sim")
    return CController(lib, gen.ir)


def _c_run(ctl, rows):
    """outputs and the whole state struct (bytes) after each row, from the initial state."""
    ctl.reset()
    outs, states = [], []
    for r in rows:
        outs.append(ctl.step_row(r))
        states.append(bytes(ctl.state))
    return np.array(outs), states


def _py_run(rows, **params):
    ctl = _paper()[0].reference.Controller(**params)
    outs, states = [], []
    for r in rows:
        o = ctl.step(*r[:5], ude_enable=int(r[5]))
        outs.append(list(o))
        states.append(tuple(getattr(ctl.state, n) for n in ("zf0", "zf1", "u_last", "pre0", "pre1", "pre2", "pre3")))
    return np.array(outs), states


def test_input_max_default_documented():
    spec = parse_spec(to_toml(make_spec()).encode())
    assert spec.limits.input_max == 1e3
    h = (GEN / "paper_sim" / "paper_sim.h").read_text()
    assert "#define PAPER_SIM_INPUT_MAX 1000.0" in h and "beyond +-params->input_max" in h
    assert _paper()[0].reference.PARAMS_DEFAULT["input_max"] == 1000.0


def test_input_beyond_input_max_is_a_fault(tmp_path, monkeypatch):
    """|v| = input_max*(1 + 1e-9) on any real input: fault 1, u held, the state (every byte)
    unchanged; |v| = input_max exactly: fault 0 -- in the C and in the Python reference alike."""
    ctl = _c_controller(tmp_path, monkeypatch)
    _, rows = _paper()
    imax = ctl.params.input_max
    assert imax == 1e3
    warm = rows[:200]
    fault_col = ctl.outputs.index("fault")
    for i, name in enumerate(INPUTS):
        for sign in (1.0, -1.0):
            for value, fault in ((sign * imax * (1 + 1e-9), 1), (sign * imax, 0), (sign * 1e6, 1), (sign * 1e300, 1)):
                bad = warm[-1].copy()
                bad[i] = value
                seq = np.vstack([warm, bad])
                outs, states = _c_run(ctl, seq)
                assert outs[-1, fault_col] == fault, (name, value)
                py_outs, _ = _py_run(seq)
                assert np.array_equal(outs, py_outs), (name, value)  # the reference does the same
                if fault:
                    assert outs[-1, 0] == outs[-2, 0]  # u held at the last valid value
                    assert states[-1] == states[-2], (name, value)  # the state did not move
                else:
                    assert states[-1] != states[-2]


def test_garbage_sample_leaves_no_trace(tmp_path, monkeypatch):
    """A run with one sample of xd_ddot = 1e6 in the closed-loop sequence, and the same run without
    that sample: identical states and outputs everywhere else, bit for bit (C and Python)."""
    ctl = _c_controller(tmp_path, monkeypatch)
    _, rows = _paper()
    k = 1500
    garbage = rows[k].copy()
    garbage[INPUTS.index("xd_ddot")] = 1e6
    dirty = np.vstack([rows[:k], garbage, rows[k:]])
    clean_out, clean_st = _c_run(ctl, rows)
    dirty_out, dirty_st = _c_run(ctl, dirty)
    assert dirty_out[k, ctl.outputs.index("fault")] == 1 and dirty_out[k, 0] == dirty_out[k - 1, 0]
    keep = [j for j in range(len(dirty)) if j != k]
    assert np.array_equal(dirty_out[keep], clean_out)
    assert [dirty_st[j] for j in keep] == clean_st
    w = ctl.outputs.index("w_hat")
    assert np.max(np.abs(clean_out[:, w])) < 100.0  # the estimate the spike used to drive to 2206
    py_clean, py_clean_st = _py_run(rows)
    py_dirty, py_dirty_st = _py_run(dirty)
    assert np.array_equal(py_dirty[keep], py_clean) and [py_dirty_st[j] for j in keep] == py_clean_st
    assert np.array_equal(py_dirty, dirty_out)


def test_input_max_is_tunable_at_run_time(tmp_path, monkeypatch):
    """params->input_max changed on a running controller (and retuned) moves the fault bound."""
    ctl = _c_controller(tmp_path, monkeypatch)
    _, rows = _paper()
    fault_col = ctl.outputs.index("fault")
    row = rows[100].copy()
    row[INPUTS.index("xd_ddot")] = 20.0
    ctl.reset()
    assert ctl.step_row(row)[fault_col] == 0
    ctl.params.input_max = 10.0
    ctl.retune()
    before = bytes(ctl.state)
    assert ctl.step_row(row)[fault_col] == 1 and bytes(ctl.state) == before
    row10 = row.copy()
    row10[INPUTS.index("xd_ddot")] = 10.0
    assert ctl.step_row(row10)[fault_col] == 0
    ctl.params.input_max = 1e3
    ctl.retune()
    assert ctl.step_row(row)[fault_col] == 0
    ref = _paper()[0].reference.Controller()
    ref.params.input_max = 10.0
    ref.retune()
    assert ref.step(*row[:5], ude_enable=1).fault == 1 and ref.step(*row10[:5], ude_enable=1).fault == 0
    assert _paper()[0].reference.Controller(input_max=10.0).step(*row[:5], ude_enable=1).fault == 1


# ---------------------------------------------------------------------------------------------
# issue 23, item 5: builds that would change the numbers without a word
# ---------------------------------------------------------------------------------------------


@cache
def _fresh(example: str) -> dict[str, str]:
    """The files generate prints for ``example`` now (its checks not run: the subject is the C)."""
    return build(load_spec(EXAMPLES / f"{example}.toml"), run_check=False).files


def _fresh_c_files() -> dict[str, dict[str, str]]:
    """As :func:`_c_files`, with the controller and ISR printed now rather than committed."""
    ps, rig = _fresh("paper_sim"), _fresh("pneumatic_rig")
    return {**_c_files(),
            "paper_sim.c": {n: ps[n] for n in ("paper_sim.c", "paper_sim.h")},
            "pneumatic_rig_isr.c": {n: rig[n] for n in ("pneumatic_rig.h", "pneumatic_rig_isr.h", "pneumatic_rig_isr.c")}}  # fmt: skip


@pytest.mark.parametrize(("cc", "fname"), [("gcc", "paper_sim.c"), ("gcc", "pneumatic_rig_isr.c"), ("gcc", "paper_sim_sim.c"),
                                           ("gcc", "paper_sim_harness.c"), ("g++", "paper_sim.c")])  # fmt: skip
def test_single_precision_constants_are_refused(cc, fname, tmp_path):
    """-fsingle-precision-constant rounds every unsuffixed constant to float: each generated C file
    refuses to compile under it (C99 and C++), naming its check; the same command without the flag
    builds clean (-pedantic -Werror)."""
    need_tool(cc)
    sources = _fresh_c_files()[fname]
    for n, text in sources.items():
        (tmp_path / n).write_text(text)
    base = [*STRICT] if cc == "gcc" else ["-x", "c++", *FLAGS["opt"], *FLAGS["warnings"]]
    check = fname.replace(".", "_") + "_double_constants"
    ok = _run([cc, *base, "-fsyntax-only", fname], cwd=tmp_path)
    assert ok.returncode == 0, ok.stderr
    res = _run([cc, *base, "-fsingle-precision-constant", "-fsyntax-only", fname], cwd=tmp_path)
    assert res.returncode != 0 and check in res.stderr, res.stderr


@pytest.mark.parametrize("flags", [("-ffast-math", "-U__FAST_MATH__", "-U__FINITE_MATH_ONLY__"),
                                   ("-ffinite-math-only", "-U__FINITE_MATH_ONLY__")])  # fmt: skip
def test_a_build_whose_nan_equals_itself_faults_every_step(flags, tmp_path, monkeypatch):
    """A fast-math build with its macros undefined passes every #error, and its NaN guards are gone:
    init sees a NaN compare equal to itself and every step is then a fault (FAULT_CONFIG, u held at
    0), on the very rows the normal build runs without a fault."""
    need_tool("gcc")
    gen = load_generated(write_files(_fresh("paper_sim"), tmp_path / "paper_sim"))
    rows = verify_sequences(gen.model, gen.reference)[0].inputs
    monkeypatch.setenv("DESIGNER_CACHE_DIR", str(tmp_path / "cache"))
    sources = {n: gen.text(n) for n in ("paper_sim.h", "paper_sim.c")}
    normal = CController(compile_shared(sources, "paper_sim.c", libname="libpaper_sim"), gen.ir)
    fcol = normal.outputs.index("fault")
    assert getattr(normal.state, CONFIG_FAULT_FIELD) == 0 and not np.any(normal.run(rows[:500])[:, fcol])
    # the fast-math library runs in a child process: loading it sets flush-to-zero and
    # denormals-are-zero for the whole process (gcc links crtfastmath.o into it), which would
    # change the arithmetic of every later test in this one
    child = subprocess.run([sys.executable, "-c", _FAST_MATH_CHILD, str(tmp_path / "paper_sim"), *flags],
                           capture_output=True, text=True, timeout=300, env=dict(os.environ))  # fmt: skip
    assert child.returncode == 0, child.stderr
    got = json.loads(child.stdout)
    assert got["config_fault"] == FAULT_CONFIG
    assert all(f == FAULT_CONFIG for f in got["fault"]) and all(u == 0.0 for u in got["u"]) and len(got["u"]) == 500


#: the fast-math half of test_a_build_whose_nan_equals_itself_faults_every_step, for a child process
_FAST_MATH_CHILD = """
import json, sys
from pathlib import Path
from designer.symbolic.names import CONFIG_FAULT_FIELD
from designer.util.cc import compile_shared
from designer.verification.host import CController
from designer.verification.manifest import load_generated
from designer.verification.sequences import verify_sequences
gen = load_generated(Path(sys.argv[1]))
rows = verify_sequences(gen.model, gen.reference)[0].inputs
sources = {n: gen.text(n) for n in ("paper_sim.h", "paper_sim.c")}
fast = CController(compile_shared(sources, "paper_sim.c", libname="libpaper_sim_fast", extra=tuple(sys.argv[2:])),
                   gen.ir)
out = fast.run(rows[:500])
print(json.dumps({"config_fault": int(getattr(fast.state, CONFIG_FAULT_FIELD)),
                  "fault": out[:, fast.outputs.index("fault")].tolist(),
                  "u": out[:, fast.outputs.index("u")].tolist()}))
"""
