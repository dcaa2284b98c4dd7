"""docs/robustness.md's figures: a garbage sample with the run-time input check switched off, and
the time resolution of the rig's fixed-rate entry on a 64-bit sample counter; what
tests/test_c_hardening.py counts on this host (the compilers' macro names, the C99 functions, the
header names, the values a contracted build changes: ``robustness_c_hardening``); and how many
cases the tests the page describes hold (``robustness_test_cases``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from designer.spec import load_spec
from designer.verification.manifest import load_generated
from designer.verification.sequences import verify_sequences

ROOT = Path(__file__).resolve().parents[2]
GENERATED = ROOT / "generated"
RIG = ROOT / "examples" / "pneumatic_rig.toml"

#: the replay of tests/test_c_hardening.py::test_garbage_sample_leaves_no_trace
SAMPLES, SPIKE_AT, SPIKE = 4000, 1500, 1e6
#: how far w_hat counts as "still off" when the replay ends
STILL_OFF = 1e-3


def garbage_sample() -> dict:
    """The committed paper_sim controller's Python reference (bit-identical to its C, which the
    test asserts) over the first 4 000 closed-loop verify samples, with and without one sample of
    xd_ddot = 1e6 at sample 1 500, the run-time input check switched off (input_max = inf in the
    step's copy of the parameters): how far the spike drives the estimator."""
    gen = load_generated(GENERATED / "paper_sim")
    rows = next(s for s in verify_sequences(gen.model, gen.reference) if s.name == "closed_loop").inputs[:SAMPLES]
    dirty = rows.copy()
    dirty[SPIKE_AT, 4] = SPIKE

    def run(seq):
        ctl = gen.reference.Controller()
        ctl.state.input_max = math.inf  # the check off
        out = []
        for r in seq:
            o = ctl.step(*r[:5], ude_enable=int(r[5]))
            out.append((o.w_hat, ctl.state.zf0, ctl.state.zf1, o.fault))
        return np.array(out)

    clean, spiked = run(rows), run(dirty)
    ts = gen.spec.sample_time
    return {
        "samples": SAMPLES,
        "spike_at": SPIKE_AT,
        "spike_xd_ddot": SPIKE,
        "sample_time": ts,
        "faults_with_the_check_off": int(np.count_nonzero(spiked[:, 3])),
        "max_abs_zf1_spiked": float(np.max(np.abs(spiked[:, 2]))),
        "max_abs_w_hat_spiked": float(np.max(np.abs(spiked[:, 0]))),
        "max_abs_w_hat_clean": float(np.max(np.abs(clean[:, 0]))),
        "w_hat_off_at_the_end": float(abs(spiked[-1, 0] - clean[-1, 0])),
        "still_off_threshold": STILL_OFF,
        "seconds_after_the_spike": (SAMPLES - SPIKE_AT) * ts,
    }


def isr_time() -> dict:
    """t = ticks*Ts in double for the rig (examples/pneumatic_rig.toml's Ts): half an ulp of t at
    2^32 and 2^40 samples, and when a 32-bit counter wraps."""
    ts = load_spec(RIG).sample_time
    return {
        "sample_time": ts,
        "rate_khz": 1e-3 / ts,
        "half_ulp_at_2_32_s": math.ulp(2**32 * ts) / 2,
        "half_ulp_at_2_40_s": math.ulp(2**40 * ts) / 2,
        "wrap_32_bit_hours": 2**32 * ts / 3600.0,
    }


MEASUREMENTS = {"robustness_garbage_sample": garbage_sample, "robustness_isr_time": isr_time}


def _hardening_tests():
    """tests/test_c_hardening.py as a module: its collectors of the compilers' names and its
    bit-level build comparison (the figures the page states are the ones the test computes)."""
    import importlib.util
    import sys

    tests = ROOT / "tests"
    if str(tests) not in sys.path:
        sys.path.insert(0, str(tests))
    spec = importlib.util.spec_from_file_location("_measure_test_c_hardening", tests / "test_c_hardening.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _c99_functions(t) -> int:
    """The functions the C99 headers declare under -std=c99 (gcc -aux-info), as the test collects them."""
    import re
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        src, aux = Path(d) / "h.c", Path(d) / "aux.txt"
        src.write_text("".join(f"#include <{h}>\n" for h in t.C99_HEADERS))
        subprocess.run(["gcc", "-std=c99", "-aux-info", str(aux), "-c", str(src), "-o", str(Path(d) / "h.o")],
                       check=True, capture_output=True)  # fmt: skip
        funcs = set()
        for line in aux.read_text().splitlines():
            if line.startswith("/* ") and "*/" in line:
                named = [w for w in re.findall(r"([A-Za-z_]\w*) \(", line.split("*/", 1)[1]) if w not in t.C_KEYWORDS]
                if named and not named[0].startswith("_"):
                    funcs.add(named[0])
    return len(funcs)


#: the line the "without the strict-exceptions pragma" build drops (templates/c/ieee_guard.jinja)
STRICT_EXCEPTIONS = "#pragma clang fp exceptions(strict)\n"


def c_hardening() -> dict:
    """tests/test_c_hardening.py's figures: the macro names the compilers give over the C99
    headers (every installed compiler and mode), the functions those headers declare, the header
    names a spec name may not take; and, on a host with FMA, the values of the verify sequences
    the contracted builds change against the normal build (with the pragmas: none; without
    them, gcc's control build; clang without only its strict-exceptions pragma)."""
    import tempfile

    import pytest

    t = _hardening_tests()
    out = {
        "compilers": t._installed(),
        "c99_headers": len(t.C99_HEADERS),
        "macro_names": len(t._compiler_macros()),
        "c99_functions": _c99_functions(t),
        "shadowable_headers": len(t._shadowable_headers()),
        "contraction": {},
    }
    fused = t.CONTRACT_VARIANTS["-march=native -ffp-contract=fast"]
    with tempfile.TemporaryDirectory() as d, pytest.MonkeyPatch.context() as mp:
        for cc in ("gcc", "clang"):
            if not t._fma(cc):
                continue
            for example in ("paper_sim", "pneumatic_rig"):
                base = t._trace(cc, example, (), mp, Path(d))
                gen, _ = t._generated(example)
                text = gen.text(f"{example}.c")
                entry = {"values": int(base.size),
                         "variants_differ": {k: t._bits_differ(base, t._trace(cc, example, v, mp, Path(d)))
                                             for k, v in t.CONTRACT_VARIANTS.items()},
                         "without_pragmas_differ": t._bits_differ(base, t._trace(cc, example, fused, mp, Path(d),
                                                                                 t.PRAGMAS.sub("", text)))}  # fmt: skip
                if cc == "clang":
                    assert STRICT_EXCEPTIONS in text
                    entry["without_strict_exceptions_differ"] = t._bits_differ(
                        base, t._trace(cc, example, fused, mp, Path(d), text.replace(STRICT_EXCEPTIONS, "")))
                entry["variants_differ_total"] = sum(entry["variants_differ"].values())
                out["contraction"].setdefault(cc, {})[example] = entry
    return out


MEASUREMENTS["robustness_c_hardening"] = c_hardening


def _test_module(name: str):
    """tests/NAME.py as a module (tests/ on the path for its conftest and corpus imports)."""
    import importlib.util
    import sys

    tests = ROOT / "tests"
    if str(tests) not in sys.path:
        sys.path.insert(0, str(tests))
    spec = importlib.util.spec_from_file_location(f"_measure_{name}", tests / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _parametrized(fn) -> int:
    """How many cases a test function's one ``parametrize`` mark lists."""
    (mark,) = [m for m in fn.pytestmark if m.name == "parametrize"]
    return len(mark.args[1])


def test_cases() -> dict:
    """How many cases the tests docs/robustness.md describes hold: the malformed specs of
    tests/test_spec.py, the malformed manifests of tests/test_integrity.py, the mutants of
    tests/test_mutation.py per design, the corpus and the bounded-cost, dead-controller and
    duplicate-key lists of tests/test_robustness.py, the clock script of tests/test_c_hardening.py."""
    spec, integrity, mutation = _test_module("test_spec"), _test_module("test_integrity"), _test_module("test_mutation")
    rob, hard = _test_module("test_robustness"), _hardening_tests()
    mutants = {key: len(mutation.mutants(key, make().name)) for key, make in mutation.SPECS.items()}
    kinds = [rid.split(" ")[0].split("=")[0] for rid in rob.CORPUS_IDS]
    return {
        "malformed_specs": len(spec.BAD),
        "malformed_manifests": len(integrity.MALFORMED),
        "mutants": mutants,
        "mutants_total": sum(mutants.values()),
        "corpus_specs": len(rob.CORPUS),
        "corpus_generated": len(rob.GENERATE),
        "corpus_scenarios": kinds.count("sim"),
        "corpus_float32": kinds.count("f32"),
        "hostile_expressions": len(rob.HOSTILE_EXPRESSIONS),
        "dead_at_nominal": len(rob.DEAD_AT_NOMINAL),
        "dead_in_range": len(rob.DEAD_IN_RANGE),
        "live_controllers": _parametrized(rob.test_live_controllers_pass_g0),
        "duplicate_keys": len(rob.DUPLICATES),
        "clock_readings": len(hard.CLOCK_SCRIPT),
    }


MEASUREMENTS["robustness_test_cases"] = test_cases
