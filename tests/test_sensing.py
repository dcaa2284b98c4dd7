"""Issue 16 item 4: the sensing path designed -- the high-gain observer as an alternative to Levant's
differentiator, the open-loop measurement in four conditions, the recommended parameters and the
closed-loop trade-off in the report."""

import math

import numpy as np
import pytest

from conftest import EXAMPLES, need_tool, without_table
from designer.app.report import write_report
from designer.build import build
from designer.engine import Loop, SensingRun
from designer.errors import SpecError
from designer.laws.differentiator import high_gain_euler, levant_error_bound, names
from designer.model import build_model
from designer.studies.sensing import (FIGURE, MARGIN, noise_levels, recommended_eps, recommended_L, sensing_analysis,
                                  sensing_section)  # fmt: skip
from designer.spec import load_spec, parse_spec
from designer.util.files import write_files
from designer.verification import load_reference, verify

RIG = (EXAMPLES / "pneumatic_rig.toml").read_text()


def rig_text(dif="L = 20.0", duration=None, off=None, settle=None) -> str:
    """The rig's spec with another [differentiator] body (and a shorter scenario), without its
    [uncertainty]: these tests are about the sensing path, on the nominal plant and the rig model."""
    text = RIG.replace("[differentiator]\nL = 20.0", "[differentiator]\n" + dif)
    assert dif == "L = 20.0" or text != RIG
    text = without_table(text, "uncertainty")
    if duration is not None:
        text = text.replace("duration = 60.0", f"duration = {duration}")
        text = text.replace("estimator_off_at = 30.0", f"estimator_off_at = {off}")
        text = text.replace("settle_time = 10.0", f"settle_time = {settle}")
    return text


def rig(dif="L = 20.0", **short):
    return parse_spec(rig_text(dif, **short).encode())


HG = 'kind = "high_gain"\neps = 0.002'


# ---- the spec: kind, keys, bounds, the Euler stability of the observer


def test_default_kind_is_levant_and_the_rig_unchanged():
    d = load_spec(EXAMPLES / "pneumatic_rig.toml").differentiator
    assert (d.kind, d.L, d.lambda1, d.lambda0) == ("levant", 20.0, 1.5, 1.1)
    h = rig(HG).differentiator
    assert (h.kind, h.eps, h.alpha1, h.alpha2, h.L) == ("high_gain", 0.002, 2.0, 1.0, None)
    assert h.values == {"eps": 0.002, "alpha1": 2.0, "alpha2": 1.0}


@pytest.mark.parametrize("dif, key, words", [
    ('kind = "high_gain"', "differentiator.eps", "required"),
    ('kind = "kalman"\nL = 1.0', "differentiator.kind", "levant, high_gain"),
    ('kind = "high_gain"\neps = 0.002\nL = 3.0', "differentiator.L", "kind = 'levant'"),
    ("L = 20.0\neps = 0.01", "differentiator.eps", "kind = 'high_gain'"),
    ('kind = "high_gain"\neps = 0.002\nalpha2 = 0.0', "differentiator.alpha2", "> 0"),
    ("L = 1e13", "differentiator.L", "1e+12"),
    ('kind = "high_gain"\neps = 1.5', "differentiator.eps", "at most 10000 Ts"),
    ('kind = "high_gain"\neps = 4.9e-5', "differentiator.eps", "must exceed 5e-05 s"),
])  # fmt: skip
def test_refusals_name_the_key(dif, key, words):
    with pytest.raises(SpecError) as exc:
        rig(dif)
    assert exc.value.key == key and words in str(exc.value), str(exc.value)


def test_euler_bound_of_the_observer():
    """eps_min from the closed form 2(-Re mu)/|mu|^2 against the spectral radius of I + Ts A by numpy."""
    ts = 1e-4
    for a1, a2 in ((2.0, 1.0), (3.0, 2.0), (0.5, 4.0), (1.4, 1.0)):
        _, eps_min = high_gain_euler(ts, 1.0, a1, a2)
        for eps, stable in ((eps_min * 1.001, True), (eps_min * 0.999, False)):
            A = np.array([[-a1 / eps, 1.0], [-a2 / eps**2, 0.0]])
            radius = max(abs(np.linalg.eigvals(np.eye(2) + ts * A)))
            assert high_gain_euler(ts, eps, a1, a2)[0] == pytest.approx(radius, rel=1e-6)  # numpy: a double root to ~1e-8
            assert (radius < 1.0) == stable, (a1, a2, eps)
    assert high_gain_euler(ts, 1.0, 2.0, 1.0)[1] == pytest.approx(ts / 2)  # the double pole: eps > Ts/2
    rig('kind = "high_gain"\neps = 5.01e-5')  # just above: accepted


def test_names_reserved_for_both_kinds():
    n = names()
    assert {"dif_L", "dif_lambda1", "dif_lambda0", "dif_eps", "dif_alpha1", "dif_alpha2", "zd0", "zd1", "zd_first",
            "zd_err", "y_hat"} <= n  # fmt: skip
    text = rig_text(HG).replace('g = "1"', 'g = "dif_eps"\n[plant.params]\ndif_eps = 1.0')
    with pytest.raises(SpecError) as exc:
        parse_spec(text.encode())
    assert exc.value.key == "plant.params.dif_eps"


def test_structure_names_the_kind():
    a, b = build_model(rig()), build_model(rig(HG))
    assert a.structure() != b.structure() and "'high_gain'" in b.structure()
    assert [p.name for p in b.params if p.name.startswith("dif_")] == ["dif_eps", "dif_alpha1", "dif_alpha2"]


# ---- the observer against closed forms


def test_high_gain_parabola_closed_form_and_loop(tmp_path):
    """x = a t^2/2: the sampled observer settles at y_hat - x' = a (Ts/2 - alpha1 eps/alpha2) (derived by
    hand from the Euler recurrence's fixed point), and every sample equals the recurrence written here."""
    spec = rig(HG)
    ref = load_reference(write_files(build(spec, run_check=False).files, tmp_path / "g"))
    ctl = ref.Controller()
    ts, eps, a1, a2, acc = 1e-4, 0.002, 2.0, 1.0, 0.5
    z0 = z1 = 0.0
    first = True
    got, mine = [], []
    for k in range(3000):
        t = k * ts
        x = acc * t * t / 2
        got.append(ctl.step(x, 0.0, 0.0, 0.0, 0.0).y_hat)
        mine.append(0.0 if first else z1)
        if first:
            z0, z1, first = x, 0.0, False
        else:
            err = z0 - x
            z0, z1 = z0 + ts * (z1 - a1 / eps * err), z1 + ts * (-a2 / eps**2 * err)
    got, mine = np.array(got), np.array(mine)
    assert np.max(np.abs(got - mine)) <= 1e-9 * np.max(np.abs(mine))
    t = np.arange(3000) * ts
    err = got - acc * t
    assert err[-1] == pytest.approx(acc * (ts / 2 - a1 * eps / a2), rel=1e-6)
    assert np.ptp(err[-500:]) < 1e-9 * abs(err[-1])  # settled


# ---- the recommended parameters


def test_recommended_formulas():
    ts, sigma, A = 1e-4, 2.5e-5, 1.6
    assert recommended_L(A) == MARGIN * A == 2.0 * A
    # Levant's predicted error grows with L: its minimum over L >= MARGIN A is at the bound
    Ls = np.geomspace(MARGIN * A, 100 * A, 50)
    assert np.all(np.diff([levant_error_bound(L, sigma, ts) for L in Ls]) > 0)
    assert levant_error_bound(4.0, 1e-6, 1e-4) == pytest.approx(1.5 * math.sqrt(4e-6) + 1.1 * 4e-4)
    # eps: the closed form against a grid minimisation of lag + noise written here
    for a1, a2 in ((2.0, 1.0), (3.0, 2.0)):
        grid = np.geomspace(1e-5, 1.0, 200001)
        cost = a1 * grid * A / a2 + sigma * a2 * np.sqrt(ts / (2 * a1 * grid**3))
        assert recommended_eps(A, sigma, ts, a1, a2) == pytest.approx(grid[np.argmin(cost)], rel=1e-3)
    # kept within the Euler-stable range with a factor 2: no noise, the lower bound
    assert recommended_eps(A, 0.0, ts) == pytest.approx(2 * ts / 2)


def test_noise_levels_of_the_rig():
    nz = noise_levels(load_spec(EXAMPLES / "pneumatic_rig.toml"))
    per_volt = 0.5 / 10.0
    assert nz["sensor"] == pytest.approx(0.0005 * per_volt)
    assert nz["adc_step"] == pytest.approx(20.0 / 2**16 * per_volt)
    assert nz["effective"] == pytest.approx(math.sqrt(nz["sensor"] ** 2 + nz["adc_step"] ** 2 / 12))


def test_no_differentiator_no_analysis(tmp_path):
    """paper_sim has no [differentiator]: nothing runs and nothing is written."""
    spec = load_spec(EXAMPLES / "paper_sim.toml")
    assert sensing_analysis(spec) is None
    assert sensing_section(spec, tmp_path / "sensing") is None
    assert not (tmp_path / "sensing").exists()


# ---- generated, verified, measured


@pytest.mark.slow
def test_verify_passes_on_the_high_gain_rig(tmp_path):
    need_tool("gcc")
    b = build(rig(HG))
    assert b.ok
    dif = next(r for r in b.checks if r.id == "dif")
    assert dif.severity == "pass" and dif.title == "high-gain observer", dif.message
    assert dif.data["max_velocity_error"] == pytest.approx(dif.data["predicted_velocity_error"], rel=1e-2)
    rep = verify(write_files(b.files, tmp_path / "g"))
    assert rep.ok, rep.format()
    assert rep.max_cpy_rel == 0.0
    assert {"y_hat", "zd0'", "zd1'"} <= {r.output for r in rep.rows}
    c_text = (tmp_path / "g" / "pneumatic_rig.c").read_text()
    assert "params->dif_eps" in c_text and "dif_L" not in c_text


def _open(run, n, params, world):
    log = run.run(n, params=params, world=world)
    m = log[:, 0] >= 10.0
    v, yh = log[m, 2], log[m, 5]
    return float(np.sqrt(np.mean((yh - v) ** 2)) / np.sqrt(np.mean(v * v))), float(np.dot(yh, v) / np.dot(v, v)), log


@pytest.mark.slow
def test_four_conditions_and_the_quantised_bias():
    """The generated differentiators open loop on x_d(t) through the simulation's sensing path."""
    need_tool("gcc")
    n = 600_000
    # Levant at the rig's L = 20: its bias on the ADC's staircase
    # is the finding; its run here is the same as the loop's generated differentiator
    lev = SensingRun(Loop(rig("L = 20.0")))
    hg = SensingRun(Loop(rig(HG)))
    res = {}
    for key, world in (("clean", {"noise": 0.0, "sensing": 0.0}), ("noise", {"sensing": 0.0}),
                       ("quantised", {"noise": 0.0}), ("both", {})):  # fmt: skip
        res["levant", key] = _open(lev, n, {}, world)
        res["high_gain", key] = _open(hg, n, {}, world)
    for kind in ("levant", "high_gain"):
        assert res[kind, "clean"][0] < res[kind, "noise"][0]
        assert res[kind, "clean"][0] < res[kind, "quantised"][0]
    # the reference's acceleration bound: 0.08 * 0.2^2
    assert np.max(np.abs(res["levant", "clean"][2][:, 3])) == pytest.approx(0.08 * 0.2**2, rel=1e-6)
    # without noise the ADC biases Levant's averaged estimate (slope well below 1); the noise dithers
    # it back; the linear observer passes the staircase unbiased
    assert res["levant", "quantised"][1] < 0.85 and res["levant", "both"][1] > 0.95
    assert abs(res["high_gain", "quantised"][1] - 1) < 0.01
    # quantised: the measured position moves in whole ADC steps
    q = 20.0 / 2**16 * 0.5 / 10.0
    xm = res["levant", "quantised"][2][:, 4] + 0.25
    assert np.allclose(xm / q, np.round(xm / q), atol=1e-6)
    # the driver runs the generated differentiator on its own logged measurement: Levant's
    # recurrence written here (in the generated step's order of operations: the sign() makes a
    # one-ulp difference a different trajectory), on the first 20000 samples of "both"
    log = res["levant", "both"][2][:20000]
    L, l1, l0, ts = 20.0, 1.5, 1.1, 1e-4
    g1, g0 = -l1 * math.sqrt(L), -ts * L * l0
    z0 = z1 = 0.0
    mine = np.empty(len(log))
    for k, x in enumerate(log[:, 4]):
        if k == 0:
            mine[k], z0, z1 = 0.0, x, 0.0
            continue
        mine[k] = z1
        e = z0 - x
        root = -((-e) ** 0.5) if e < 0 else e**0.5
        sign = 1.0 if e > 0 else (-1.0 if e < 0 else e)
        z0, z1 = z0 + ts * (z1 + g1 * root), z1 + g0 * sign
    assert np.max(np.abs(mine - log[:, 5])) <= 1e-12 * np.max(np.abs(mine))


@pytest.mark.slow
def test_sensing_section_in_the_report(tmp_path):
    """The whole analysis on a short rig scenario: the document, the figure, the report's section."""
    need_tool("gcc")
    spec = rig(duration=4.0, off=2.0, settle=0.5)
    b = build(spec, run_check=False)
    doc, sec = sensing_section(spec, tmp_path / "sensing")
    assert (tmp_path / "sensing" / FIGURE).is_file() and (tmp_path / "sensing" / "sensing.json").is_file()
    acc = doc["acceleration"]
    peak = 0.08 * 0.2**2 * math.sin(0.2 * (4.0 - 1e-4))  # max |x_d''| over the 4 s scenario
    assert acc["reference_max"] == pytest.approx(peak, rel=1e-6)
    assert acc["bound"] == max(acc["reference_max"], acc["loop_max"])
    assert doc["recommended"]["levant"]["L"] == pytest.approx(MARGIN * acc["bound"])
    assert doc["recommended"]["levant"]["L_reference_only"] == pytest.approx(MARGIN * peak, rel=1e-6)
    nz = doc["noise_m"]["effective"]
    assert doc["recommended"]["high_gain"]["eps"] == pytest.approx(recommended_eps(acc["bound"], nz, 1e-4))
    assert len(doc["tradeoff"]["levant"]) == 9 and any(r["L"] == 20.0 for r in doc["tradeoff"]["levant"])
    assert len(doc["tradeoff"]["high_gain"]) == 5
    assert doc["tradeoff"]["window"] == [0.5, 2.0]
    for r in doc["tradeoff"]["levant"] + doc["tradeoff"]["high_gain"]:
        assert r["finite"] and r["tv_u_per_s"] > 0
    tv = [r["tv_u_per_s"] for r in doc["tradeoff"]["levant"]]
    assert tv[-1] > tv[0]  # a larger L chatters more
    assert [r["what"] for r in doc["open_loop"]["rows"]] == ["the spec's", "recommended", "recommended"]
    path = write_report(tmp_path, spec, b.model.parts.title, b.checks, extra_sections=[sec])
    html = path.read_text()
    assert "Sensing path: the differentiator measured" in html
    assert "Open loop on the reference" in html and "noise and quantisation" in html
    assert f"<b>{FIGURE}</b>" in html and "recommended" in html


@pytest.mark.parametrize("kind", ['"HIGH_GAIN"', "3", '["high_gain"]', "{ a = 1 }"])
def test_a_bad_kind_is_one_error_not_the_defaults_complaints(kind):
    # adversarial pass: with the bad kind set aside the loader read the table as Levant's and also
    # reported "eps: is a key of kind = 'high_gain'" and "L: required key is missing" (3 lines)
    with pytest.raises(SpecError) as e:
        rig(f"kind = {kind}\neps = 0.002")
    assert e.value.key == "differentiator.kind"
    assert [x.key for x in getattr(e.value, "errors", [e.value])] == ["differentiator.kind"]


@pytest.mark.slow
def test_check_transients_acceleration_is_the_control_and_a_small_L_diverges():
    """On the rig's design plant x'' = u (f = 0, g = 1, w = 0 in battery (a)) the plant's velocity
    changes by exactly Ts u over a sample with u held, so max |x''| of each [check] run is max |u|
    of that run; at L = 3.3 (2x the scenario's own acceleration) the 0.08 m start diverges."""
    from designer.model import nominal_world
    from designer.studies.sensing import check_transients

    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    tr = check_transients(spec)
    assert tr["all_finite"] and len(tr["runs"]) == len(spec.check.initial_errors)
    loop = Loop(nominal_world(spec))
    n = loop.samples(spec.check.duration)
    for r, e0 in zip(tr["runs"], spec.check.initial_errors):
        e0n = max(abs(e0[0]), abs(e0[1]))
        log = loop.run(n, cols=("u",), world={"x0": e0[0], "y0": e0[1], "ref_scale": 0.0, "dist_scale": 0.0,
                                              "noise": 0.0, "abort_e1": 1.01e6 * e0n})  # fmt: skip
        # the first sample's u acts over [0, Ts): the differences of y see u[0 .. n-2]
        assert r["max_abs_acceleration"] == pytest.approx(float(np.max(np.abs(log[:-1, 0]))), rel=1e-9)
    assert tr["max"] > 10.0  # the 0.08 m start: some 12 m/s^2, far above the scenario's 1.7
    small = check_transients(rig("L = 3.3"))
    assert not small["all_finite"] and not small["runs"][0]["finite"]
