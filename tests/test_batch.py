"""The batched engine (issue 26): many closed loops per call, each run bit for bit the run alone.

:meth:`designer.engine.CompiledLoop.run_batch` runs the batch entry of
``templates/c/batch.c.jinja`` (blocks of lanes in structure-of-arrays form, what depends on the
time alone computed once per block); the reference every run is compared with is the single-run
entry :meth:`~designer.engine.CompiledLoop.run_stats` on the same library, and the comparison is of
the exact numbers (``repr`` of every metric), not a tolerance.
"""

from __future__ import annotations

import math

import pytest
import sympy as sp
from conftest import EXAMPLES, one_worker

from designer.codegen.printer import TimeTerms
from designer.codegen.python.printer import PyPrinter
from designer.engine import LANES, CompiledLoop, Loop
from designer.spec import load_spec
from designer.sweep.plan import noise_seed
from designer.util import cc

#: Monte Carlo draws of the paper example compared run by run (issue 26: "a sweep of 1000 draws";
#: one more, so that the last block is short)
DRAWS = 1001
#: samples of each of those runs: short runs, the whole scenario's structure (reference,
#: disturbance, delay line, RK4 plant) in every sample
SAMPLES = 300


@pytest.fixture(scope="module")
def paper():
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    return spec, Loop(spec)


def _same(a: dict, b: dict) -> bool:
    """Every metric the same number, to the last bit (NaN and None alike)."""
    return a.keys() == b.keys() and all(repr(a[k]) == repr(b[k]) for k in a)


def _worlds_and_seeds(spec, draws: int):
    worlds = [spec.uncertainty.world(spec.uncertainty.draw(5, d)) for d in range(draws)]
    return worlds, [noise_seed(5, d) for d in range(draws)]


@one_worker("paper")
@pytest.mark.slow
def test_a_sweep_of_1000_draws_is_each_run_alone(paper):
    """1000 draws of [uncertainty] (input gain, disturbance scale, up to two samples of delay),
    each with its own noise seed and its own gain rho of a grid: the batch entry's metrics of
    every run are exactly run_stats' of the same run alone (the last short block included)."""
    spec, lp = paper
    worlds, seeds = _worlds_and_seeds(spec, DRAWS)
    params = [{"rho": 100.0 + 10.0 * (d % 11)} for d in range(DRAWS)]
    batch = lp.run_batch(SAMPLES, 0.01, params=params, worlds=worlds, seeds=seeds)
    assert len(batch) == DRAWS and DRAWS % LANES != 0  # a short last block too
    alone = [lp.run_stats(SAMPLES, 0.01, params=p, world=w, seed=s) for p, w, s in zip(params, worlds, seeds)]
    differ = [i for i, (a, b) in enumerate(zip(alone, batch)) if not _same(a, b)]
    assert not differ, f"runs {differ[:5]} differ: {alone[differ[0]]} vs {batch[differ[0]]}"
    assert len({r["l2"] for r in batch}) > DRAWS // 2  # the runs are different runs


@pytest.mark.slow
@pytest.mark.parametrize("example", ["paper_sim", "pneumatic_rig", "super_twisting"])
def test_every_kind_of_run_in_one_batch_is_the_run_alone(example):
    """Noise (the lanes that draw it), a test sinusoid and step, extra delay, regulation (no
    reference), a run that stops at its abort bound, a 4-substep Euler plant beside RK4 ones (run
    in separate calls): each the same numbers in a batch as alone -- the rig's world too."""
    spec = load_spec(EXAMPLES / f"{example}.toml")
    lp = Loop(spec)
    worlds = [{}, {"noise": 1e-3}, {"delay_samples": 5.0, "input_gain": 0.8},
              {"test_amp": 0.3, "test_omega": 9.0, "test_step": 0.2, "test_step_time": 0.01},
              {"ref_scale": 0.0}, {"abort_e1": 1e-3}, {"plant_substeps": 4.0, "plant_rk4": 0.0},
              {"noise": 1e-4, "delay_samples": 2.0}, {"dist_scale": 0.0}]  # fmt: skip
    seeds = [11 + i for i in range(len(worlds))]
    n = min(lp.samples(0.1), 1000)
    batch = lp.run_batch(n, 0.01, worlds=worlds, seeds=seeds)
    for w, s, b in zip(worlds, seeds, batch):
        assert _same(lp.run_stats(n, 0.01, world=w, seed=s), b), w
    stopped = batch[worlds.index({"abort_e1": 1e-3})]
    assert stopped["samples"] < n or example == "pneumatic_rig"  # the paper's e1(0) = 0.5 stops at once


@one_worker("paper")
@pytest.mark.slow
def test_the_portable_build_gives_the_same_numbers(paper, monkeypatch):
    """The library built without the vector flags (what another CPU gets) runs the same batch to
    the same numbers as the vector build."""
    spec, lp = paper
    worlds, seeds = _worlds_and_seeds(spec, 2 * LANES + 3)
    vector = lp.run_batch(SAMPLES, 0.01, worlds=worlds, seeds=seeds)
    monkeypatch.setattr(cc, "host_vector_flags", lambda: ())
    monkeypatch.setattr("designer.engine.compiled.host_vector_flags", lambda: ())
    plain = CompiledLoop(lp.name, lp.sources, lp.real, lp.param_defaults, lp.world_defaults, lp.columns,
                         lp.sample_time, lp.seed, lp.valve, units=lp.units).compile()  # fmt: skip
    assert plain.lib_path != lp.lib_path and plain.flags == ()
    assert all(_same(a, b) for a, b in zip(vector, plain.run_batch(SAMPLES, 0.01, worlds=worlds, seeds=seeds)))


def test_time_terms_print_the_same_arithmetic():
    """TimeTerms takes the subexpressions of t alone out of a printed expression; evaluated, the
    expression with its terms is the same number as printed inline, to the last bit."""
    t, a, b = sp.symbols("t a b", real=True)
    expr = a * (sp.Rational(1, 2) + sp.sin(2 * t) / 2 + sp.Rational(3, 10) * sp.sin(5 * t)) + b * sp.cos(t) ** 2 - t
    names = {t: "t", a: "a", b: "b"}
    inline = PyPrinter(names, "_").code(expr)
    printer = PyPrinter(names, "_")
    printer.time_terms = terms = TimeTerms(t, lambda i: f"tv[{i}]")
    hoisted = printer.code(expr)
    assert len(terms.lines) == 2 and "sin" not in hoisted and "cos" not in hoisted
    for tv, av, bv in ((0.3, 1.7, -2.1), (12.345, -0.5, 3.25), (1e-3, 1e5, 1e-7)):
        env = {"t": tv, "a": av, "b": bv, "_sin": math.sin, "_cos": math.cos}  # the reference's spelling
        env["tv"] = [eval(code, env) for _, code, _ in terms.lines]  # the text printed just above
        assert repr(eval(hoisted, env)) == repr(eval(inline, env))


@one_worker("paper")
def test_the_paper_rates_take_the_disturbance_from_the_time_terms(paper):
    """The printed world of the paper example: the spec's w(t) is a term of the time alone, out of
    the plant's rates (computed once per stage time for a block), and the test sinusoid waits for
    quiet = 0 (a quiet block never evaluates it)."""
    _, lp = paper
    sim = lp.sources[f"{lp.name}_sim.c"]
    rates = sim[sim.index(f"static void {lp.name}_plant_rates("):]
    rates = rates[: rates.index("\n}\n")]
    assert "tt->tv0" in rates and "sin(2.0*t)" not in rates
    assert "(quiet == 0) && (pp->test_amp != 0.0)" in rates
    assert "sin(2.0*t)" in sim[sim.index(f"static void {lp.name}_time_terms("):]


@one_worker("paper")
def test_a_batch_needs_one_length_and_knows_its_runs(paper):
    """Sequences of different lengths are refused; no sequence is one run with the defaults."""
    _, lp = paper
    with pytest.raises(ValueError, match="one length"):
        lp.run_batch(10, 0.01, worlds=[{}, {}], seeds=[1])
    (one,) = lp.run_batch(10, 0.01)
    assert _same(one, lp.run_stats(10, 0.01))
