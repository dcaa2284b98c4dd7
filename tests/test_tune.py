"""``designer tune``: the optimum it finds, infeasibility, determinism, and a tuned NTSM+UDE design.

The optimum test tunes a PD law written in the spec on a double integrator for the objective
``J = l2(e1) / E + w * integral(u^2 dt) / (U^2 T_f)``.  Both l2 and the energy are quadratic costs
of the linear loop, so the optimum among all controllers lies on the LQR family (the achievable
(integral e1^2, integral u^2) set is convex and J increases in both): the LQR gains
``kp = r^(-1/2)``, ``kd = sqrt(2) r^(-1/4)`` at the weight r that minimises J, found in the test from
the Lyapunov equation's closed-form costs -- an independent derivation of the optimum.
"""

from __future__ import annotations

import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov
from scipy.optimize import minimize_scalar

from designer.cli import main
from designer.errors import SpecError
from designer.spec import load_spec, parse_spec
from designer.spec.edit import edited_in_place
from designer.tune import format_tune, tune

PD = """\
# a PD law on the double integrator x'' = u (comments must survive tuning)
name = "pd_lqr"
sample_time = 5.0e-4

[plant]
f = "0"
g = "1"

[controller]
law = "custom"
[controller.gains]
kp = 1.0                # proportional
kd = 1.0                # derivative
[controller.signals]
tau = "-kp*e1 - kd*e2"

[actuator]
u_min = -1000.0
u_max = 1000.0

[simulation]
duration = 10.0
x0 = 1.0
reference = "0"
disturbance = "0"
settling_band = 0.05

[tune]
transient_end = 9.9
[tune.weights]
l2_transient = 1.0
l2_steady = 0.0
tv_u = 0.0
max_u = 0.0
settling_time = 0.0
energy = 1.0e5
"""


def _write(tmp_path, text, name="spec.toml"):
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def _lqr_optimum(weight_energy, T_f=10.0, E=1.0, U=1000.0):
    """``(kp, kd, J)`` of the LQR gain that minimises J (module docstring)."""

    def costs(kp, kd):
        A = np.array([[0.0, 1.0], [-kp, -kd]])
        x0 = np.array([1.0, 0.0])
        e1 = solve_continuous_lyapunov(A.T, -np.diag([1.0, 0.0]))
        u = solve_continuous_lyapunov(A.T, -np.outer([kp, kd], [kp, kd]))
        return x0 @ e1 @ x0, x0 @ u @ x0

    def J(log_r):
        kp, kd = math.exp(-log_r / 2), math.sqrt(2.0) * math.exp(-log_r / 4)
        ise, energy = costs(kp, kd)
        return math.sqrt(ise / T_f) / E + weight_energy * energy / (U * U * T_f)

    r = minimize_scalar(J, bounds=(-12.0, 8.0), method="bounded", options={"xatol": 1e-10})
    return math.exp(-r.x / 2), math.sqrt(2.0) * math.exp(-r.x / 4), r.fun


# ------------------------------------------------------------------ the [tune] table and the text editor
@pytest.mark.parametrize("table, key", [
    ("[tune]\nspan = 1.0\n", "tune.span"),
    ("[tune]\nbogus = 1\n", "tune.bogus"),
    ("[tune.weights]\ntv_u = -1.0\n", "tune.weights.tv_u"),
    ("[tune.weights]\nl2_transient = 0\nl2_steady = 0\ntv_u = 0\nmax_u = 0\nsettling_time = 0\n", "tune.weights"),
    ("[tune]\ntransient_end = 10.0\n", "tune.transient_end"),
    ("[tune]\nsearch_draws = 65\n", "tune.search_draws"),
])  # fmt: skip
def test_tune_table_is_strict(table, key):
    base = PD.split("[tune]")[0]
    with pytest.raises(SpecError) as exc:
        parse_spec((base + table).encode())
    assert exc.value.key == key


def test_tune_table_defaults_and_cli_exit_two(tmp_path, capsys):
    spec = parse_spec(PD.split("[tune]")[0].encode())
    assert spec.tune.weights["l2_transient"] == 1.0 and spec.tune.span == 10.0
    bad = _write(tmp_path, PD + "[tune.extra]\nx = 1\n")
    assert main(["tune", str(bad), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "tune.extra" in err[0]


@pytest.mark.parametrize("argv, flag", [
    (["--budget", "0"], "--budget"),
    (["--law", "nope"], "--law"),
    (["--workers", "0"], "--workers"),
])  # fmt: skip
def test_bad_arguments_exit_two_naming_the_flag(tmp_path, capsys, argv, flag):
    spec = _write(tmp_path, PD)
    assert main(["tune", str(spec), "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and flag in err[0]
    assert not (tmp_path / "o").exists()


def test_edited_in_place_keeps_comments_and_annotates():
    out = edited_in_place(PD, {("controller", "gains", "kp"): 4.5, ("controller", "gains", "zz"): 2.0},
                          {("controller", "gains", "kp"): "tuned: was 1"}, header="derived")  # fmt: skip
    doc, old = tomllib.loads(out), tomllib.loads(PD)
    old["controller"]["gains"].update(kp=4.5, zz=2.0)
    assert doc == old
    assert out.startswith("# derived\n# a PD law on the double integrator")
    kp_line = next(line for line in out.splitlines() if line.startswith("kp ="))
    assert kp_line.split("#", 1)[1].strip() == "proportional; tuned: was 1"
    assert "kd = 1.0                # derivative" in out


def test_edited_in_place_replaces_a_table():
    out = edited_in_place(PD, {}, replace={("controller",): {"law": "pid", "kp": 1.0, "ki": 0.5, "kd": 2.0}})
    doc = tomllib.loads(out)
    assert doc["controller"] == {"law": "pid", "kp": 1.0, "ki": 0.5, "kd": 2.0}
    assert "# a PD law on the double integrator" in out and "[simulation]" in out


# ------------------------------------------------------------------ the optimum
@pytest.mark.slow
def test_finds_the_lqr_optimum_of_a_pd_law(tmp_path):
    """The tuned PD gains are the LQR optimum derived in the test: J within 1 %, gains within 20 %
    (J moves by 0.4 % for 10 % in kp: the gains are the looser figure)."""
    kp, kd, J = _lqr_optimum(1.0e5)
    spec = load_spec(_write(tmp_path, PD))
    result = tune(spec, budget=64, seed=3, workers=1, progress=False)
    law = result.doc["laws"]["custom"]
    assert law["feasible"], law["binding"]
    assert law["initial_objective"] > law["objective"]
    # the sampled loop's J sits slightly off the continuous one (Euler at Ts, u held): 0.2 % here
    assert abs(law["objective"] - J) / J < 0.01, (law["objective"], J)
    assert abs(law["gains"]["kp"] / kp - 1.0) < 0.2 and abs(law["gains"]["kd"] / kd - 1.0) < 0.2, (law["gains"], kp, kd)
    # the tuned spec: the gains written back in place, the rest of the text as it was
    text = result.texts["custom"]
    assert "# a PD law on the double integrator x'' = u (comments must survive tuning)" in text
    assert tomllib.loads(text)["controller"]["gains"] == law["gains"]
    assert "kd = " in text and "# derivative; designer tune" in text


# ------------------------------------------------------------------ infeasible by construction
INFEASIBLE = PD.replace('disturbance = "0"', 'disturbance = "5"').replace("-1000.0", "-1.0").replace("1000.0", "1.0")


@pytest.mark.slow
def test_infeasible_problem_is_reported_and_writes_no_spec(tmp_path, capsys):
    """|w| = 5 against |u| <= 1: no gain holds any band (the disturbance outweighs the actuator)."""
    spec = _write(tmp_path, INFEASIBLE)
    out = tmp_path / "out"
    code = main(["tune", str(spec), "--budget", "8", "--workers", "1", "--out", str(out)])
    assert code == 1
    doc = json.loads((out / "tune.json").read_text())
    law = doc["laws"]["custom"]
    assert law["feasible"] is False and law["gains"] is None and law["spec"] is None
    assert law["binding"]["constraint"] in ("band", "finite", "actuator")
    assert law["binding"]["counts"][law["binding"]["constraint"]] == 8
    assert law["feasible_fraction"] == 0.0 and law["evaluations"] == 8
    assert math.isfinite(law["initial_objective"])
    assert not list(out.glob("*.toml"))
    assert "infeasible" in capsys.readouterr().out


# ------------------------------------------------------------------ determinism
@pytest.mark.slow
def test_same_gains_at_one_and_two_workers(tmp_path):
    """One seed, one answer: in-process (--workers 1) and a real two-process Dask LocalCluster on
    127.0.0.1 (--workers 2) give bit-identical histories and gains."""
    spec = _write(tmp_path, PD)
    docs = []
    for w in (1, 2):
        out = tmp_path / f"w{w}"
        assert main(["tune", str(spec), "--budget", "16", "--seed", "7", "--workers", str(w), "--out", str(out)]) == 0
        docs.append(json.loads((out / "tune.json").read_text()))
    a, b = (d["laws"]["custom"] for d in docs)
    assert docs[1]["engine"]["backend"] == "dask LocalCluster" and docs[1]["engine"]["workers"] == 2
    assert a["gains"] == b["gains"]
    assert [h["gains"] for h in a["history"]] == [h["gains"] for h in b["history"]]
    assert [h["objective"] for h in a["history"]] == [h["objective"] for h in b["history"]]
    assert (tmp_path / "w1" / "custom.toml").read_bytes() == (tmp_path / "w2" / "custom.toml").read_bytes()


# ------------------------------------------------------------------ NTSM+UDE on a new plant: its hand design fails (m)
SPRING = """\
# a 2 kg mass driven through 1/m, its true mass 2.5 kg and a viscous friction the design does not model
name = "heavy_mass"
sample_time = 2.0e-4

[plant]
f = "0"
g = "1/m"
[plant.params]
m = 2.0

[controller]
law = "ntsm_ude"
p = 5
q = 3
rho = 20.0
[controller.filter]
order = 2
T = 0.05
k = 1.0

[actuator]
u_min = -50.0
u_max = 50.0

[check]
duration = 10.0

[simulation]
duration = 6.0
x0 = 0.2
reference = "0.1*sin(2*t)"
disturbance = "0.4*sin(3*t)"
settling_band = 0.01
settle_time = 3.0
[simulation.plant]
f = "-c*y/m"
[simulation.plant.params]
m = 2.5
c = 0.8
"""


@pytest.mark.slow
def test_tuned_ntsm_ude_beats_the_hand_design_and_passes_check(tmp_path, capsys):
    spec = _write(tmp_path, SPRING)
    out = tmp_path / "out"
    assert main(["check", str(spec)]) == 1  # the hand design fails check (m): gain x0.5 does not hold
    assert main(["tune", str(spec), "--budget", "40", "--seed", "1", "--workers", "1", "--out", str(out)]) == 0
    doc = json.loads((out / "tune.json").read_text())
    law = doc["laws"]["ntsm_ude"]
    assert law["feasible"] and law["objective"] < law["initial_objective"]
    assert law["history"][0]["gains"] == {"rho": 20.0, "T": 0.05, "k": 1.0, "beta": 1.0, "p": 5, "q": 3}
    tuned = out / "ntsm_ude.toml"
    assert main(["check", str(tuned)]) == 0
    assert main(["generate", str(tuned), "--out", str(tmp_path / "gen")]) == 0
    assert (out / "fig_tune_pareto.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "Tuning (designer tune)" in (out / "report.html").read_text()
    assert "J tuned" in format_tune(doc)
    # held out: the result is re-measured on the disturbances the search never saw
    held = law["held_out"]
    assert held["worlds"] and math.isfinite(held["tuned"]["objective"]) and math.isfinite(held["initial"]["objective"])


# ------------------------------------------------------------------ the surface gain beta and the l2 it imposes
def _integrated_l2(e10, p, q, beta, tf):
    """l2 over tf of e1' = -(e1/beta)^(q/p) from e10, integrated numerically (no closed form)."""
    from scipy.integrate import solve_ivp

    r = q / p

    def rate(t, y):
        return [-np.sign(y[0]) * (abs(y[0]) / beta) ** r, y[0] ** 2]

    hit = lambda t, y: y[0] - 1e-9 * e10
    hit.terminal = True
    sol = solve_ivp(rate, (0.0, tf), [e10, 0.0], method="LSODA", rtol=1e-11, atol=1e-14, events=hit)
    return math.sqrt(sol.y[1, -1] / tf)


@pytest.mark.parametrize("p, q, beta, e10", [(5, 3, 1.0, 0.5), (7, 5, 0.1, 0.5), (9, 7, 3.0, 2.0)])
def test_sliding_l2_is_the_integrated_motion_on_the_surface(p, q, beta, e10):
    from designer.sim.metrics import sliding_l2

    assert sliding_l2(e10, p, q, beta, 20.0) == pytest.approx(_integrated_l2(e10, p, q, beta, 20.0), rel=1e-6)


PAPER_BETA = (Path(__file__).resolve().parent.parent / "examples" / "paper_sim.toml").read_text()


@pytest.mark.slow
def test_surface_gain_beta_proofs_and_measured_l2(tmp_path):
    """beta = 0.2: checks (b)-(f) proven for general beta; the measured l2 sits on the surface's
    l2 at that beta, about 0.2^(3/10) = 0.62 of the paper's surface."""
    from designer.api import load

    text = PAPER_BETA.replace("rho = 150.0 ", "beta = 0.2\nrho = 150.0 ")
    d = load(text)
    assert d.spec.gains["beta"] == 0.2 and d.parameters["beta"] == 0.2
    by_id = {r.id: r for r in d.check()}
    assert all(by_id[c].status == "proven" for c in ("b", "c", "d", "e", "f")), {c: by_id[c].status for c in "bcdef"}
    m = d.simulate().metrics["ntsm_ude"]
    assert m["l2_surface"] == pytest.approx(math.sqrt(0.2 ** 0.6 * 0.5 ** 2.4 / (2.4 * 20.0)), rel=1e-12)
    assert abs(m["l2"] / m["l2_surface"] - 1.0) < 0.03, (m["l2"], m["l2_surface"])
    base = load(PAPER_BETA).simulate().metrics["ntsm_ude"]
    assert m["l2"] < 0.7 * base["l2"]


def test_beta_is_refused_out_of_range_and_default_is_the_paper():
    with pytest.raises(SpecError) as exc:
        parse_spec(PAPER_BETA.replace("rho = 150.0 ", "beta = -1.0\nrho = 150.0 ").encode())
    assert exc.value.key == "controller.beta"
    assert parse_spec(PAPER_BETA.encode()).gains["beta"] == 1.0


# ------------------------------------------------------------------ the docs' numbers come from the measured file
def test_tuning_page_block_is_rendered_from_the_measured_file():
    import importlib.util

    root = Path(__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("tune_speed", root / "benchmarks" / "tune_speed.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    page = bench.PAGE.read_text()
    block = page.split(bench.BEGIN, 1)[1].split(bench.END, 1)[0].strip()
    if bench.MEASURED.is_file():
        assert block == bench.render(json.loads(bench.MEASURED.read_text())).strip()
    else:
        assert block == "(not measured yet: run `python benchmarks/tune_speed.py`)"


# ------------------------------------------------------------------ the tuned gains, used: API, simulate --tuned, claims
@pytest.mark.slow
def test_api_tune_and_simulate_with_the_tuned_gains(tmp_path, capsys):
    """Design.tune writes DIR; ``simulate --tuned DIR`` then runs the law at the tuned gains, shows
    them and states the protocol; a DIR tuned from another spec is refused naming --tuned."""
    from designer.api import load

    spec_path = _write(tmp_path, PD)
    result = load(spec_path).tune(budget=8, seed=2, out=tmp_path / "tuned")
    assert result.feasible == ["custom"]
    gains = result.gains("custom")
    assert set(gains) == {"kp", "kd"} and tomllib.loads((tmp_path / "tuned" / "custom.toml").read_text())[
        "controller"]["gains"] == gains  # fmt: skip
    assert main(["simulate", str(spec_path), "--tuned", str(tmp_path / "tuned"), "--out", str(tmp_path / "sim"),
                 "--json"]) == 0  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert doc["laws"]["custom"]["gains"]["gains"] == gains
    assert doc["tuned"]["laws"] == ["custom"] and "budget 8" in doc["tuned"]["protocol"]
    m = doc["laws"]["custom"]
    assert m["l2"] ** 2 == pytest.approx(m["l2_transient"] ** 2 + m["l2_steady"] ** 2, rel=1e-9)
    other = _write(tmp_path, PD.replace("x0 = 1.0", "x0 = 0.5"), "other.toml")
    assert main(["simulate", str(other), "--tuned", str(tmp_path / "tuned"), "--out", str(tmp_path / "sim2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--tuned" in err[0] and "another spec" in err[0]


def test_comparison_claims_state_their_protocol():
    from designer.laws import VARIANTS
    from designer.studies.claims import comparison_claims

    # the proposed law first, so it is best on every metric
    keys = sorted((v.key for v in VARIANTS), key=lambda k: k != "ntsm_ude")
    laws = {k: {"l2": 1.0 + i, "max_abs_u": 1.0 + i, "tv_u_per_s": 1.0 + i} for i, k in enumerate(keys)}
    spec = parse_spec(PAPER_BETA.encode())
    plain = comparison_claims(spec, {"laws": laws})
    tuned = comparison_claims(spec, {"laws": laws, "tuned": {"protocol": "tuned comparison (DIR): the same budget"}})
    assert all(c["verdict"] == "verified" for c in plain + tuned)
    assert all("not tuned for this plant" in c["evidence"] for c in plain)
    assert all("protocol: tuned comparison (DIR): the same budget" in c["evidence"] for c in tuned)


def test_a_spec_without_a_scenario_is_refused_naming_the_key(tmp_path, capsys):
    bare = PD.split("[simulation]")[0]
    with pytest.raises(SpecError) as exc:
        parse_spec((bare + "[tune]\nspan = 3.0\n").encode())
    assert exc.value.key == "tune"
    assert main(["tune", str(_write(tmp_path, bare)), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "simulation" in err[0]


# ------------------------------------------------------------------ the differentiator's speed in the search
def test_the_sensing_path_speed_is_searched_and_written_into_its_table():
    """With a [differentiator], every law's space has its speed key: Levant's L a decade either
    side, the high-gain observer's eps above its Euler bound -- for alpha1 = 2, alpha2 = 1 the
    double pole mu = -1 gives |1 + (Ts/eps) mu| < 1 for eps > Ts/2 (closed form) -- set at run
    time as dif_L / dif_eps, and written back into [differentiator], annotated."""
    from designer.tune import tuned_text
    from designer.tune.space import EDGE, space_of

    lev = parse_spec((PD + "\n[differentiator]\nL = 4.0\n").encode())
    sp_ = space_of("custom", lev, 10.0)
    axis = next(a for a in sp_.axes if a.name == "differentiator.L")
    assert (axis.lo, axis.hi, axis.log, axis.start) == (pytest.approx(0.4), pytest.approx(40.0), True, 4.0)
    gains = sp_.gains({"kp": 2.0, "kd": 3.0, "differentiator.L": 12.5})
    assert sp_.runtime(gains) == {"kp": 2.0, "kd": 3.0, "dif_L": 12.5}
    assert "differentiator.L" not in sp_.law_gains(gains) and sp_.sensing(gains) == {"L": 12.5}
    text = tuned_text(lev, lev, sp_, gains, "tuned", "header")
    doc = tomllib.loads(text)
    assert doc["differentiator"] == {"L": 12.5} and doc["controller"]["gains"] == {"kp": 2.0, "kd": 3.0}
    assert "L = 12.5  # tuned; was 4" in text

    ts = 5.0e-4
    hg = parse_spec((PD + '\n[differentiator]\nkind = "high_gain"\neps = 1.0e-3\n').encode())
    axis = next(a for a in space_of("custom", hg, 10.0).axes if a.name == "differentiator.eps")
    assert axis.lo == pytest.approx(ts / 2 * (1 + EDGE), rel=1e-12) and axis.hi == pytest.approx(1.0e-2)
    assert axis.runtime_name == "dif_eps"
    assert all(a.name != "differentiator.L" for a in space_of("custom", parse_spec(PD.encode()), 10.0).axes)


@pytest.mark.slow
def test_tune_searches_the_differentiator_and_the_comparison_runs_it(tmp_path, capsys):
    """End to end on the PD law behind Levant's differentiator: the history tries other L, the
    tuned spec's [differentiator] L is the gain tune.json reports, and ``simulate --tuned`` runs the
    law with it (the variant spec of the simulation carries it)."""
    spec_path = _write(tmp_path, PD + "\n[differentiator]\nL = 4.0\n")
    out = tmp_path / "tuned"
    assert main(["tune", str(spec_path), "--budget", "8", "--seed", "3", "--workers", "1", "--out", str(out)]) == 0
    capsys.readouterr()
    law = json.loads((out / "tune.json").read_text())["laws"]["custom"]
    tried = {h["gains"]["differentiator.L"] for h in law["history"]}
    assert len(tried) > 1 and all(0.4 <= v <= 40.0 for v in tried)
    written = tomllib.loads((out / "custom.toml").read_text())
    assert written["differentiator"]["L"] == law["gains"]["differentiator.L"]
    assert main(["simulate", str(spec_path), "--tuned", str(out), "--out", str(tmp_path / "sim"), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["tuned"]["laws"] == ["custom"]
    assert load_spec(out / "custom.toml").differentiator.L == law["gains"]["differentiator.L"]
