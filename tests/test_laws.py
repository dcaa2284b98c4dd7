"""Every law of the registry (:data:`designer.laws.LAWS`) -- the five Section V laws, the proposed
one with both estimators, and any law added to it: round trip of its spec table, checks,
generated code, behaviour."""

import math

import pytest
import sympy as sp

from conftest import make_spec, need_tool, to_toml
from designer.checks import run_checks
from designer.build import build
from designer.util.files import write_files
from designer.laws import LAWS
from designer.model import build_model
from designer.spec import parse_spec
from designer.verification import REL_BOUND, load_reference, verify

SIM = {"duration": 2.0, "x0": 0.5, "reference": "sin(t)", "disturbance": "0.5 + 0.5*sin(2*t) + 0.3*sin(5*t)"}
#: every law of the registry with compare defaults (a custom law's definition is the spec's own)
DEFAULTED = [k for k, law in LAWS.items() if law.defaults]


def law_spec(law, **gains):
    ctl = {"law": law, **(LAWS[law].defaults if not gains else gains)}
    doc = make_spec(**{"name": f"t_{law}", "controller": ctl, "simulation": dict(SIM)})
    return parse_spec(to_toml(doc).encode())


#: the law's own identities each law must prove (not assume) at its defaults: the paper's
#: derivations (b)-(k) of the proposed law, the sliding-mode derivations of the four Section V
#: surface laws, the closed-loop Hurwitz proof of PID (a law added to the registry proves at least (a))
OWN_PROOFS = {"ntsm_ude": ("b", "c", "d", "e", "f", "g", "h", "i", "j", "k"), "fosm": ("sm.a", "sm.b", "sm.c"),
              "ntsmc": ("sm.a", "sm.b", "sm.c"), "pid": ("l",), "ftsmc": ("sm.a", "sm.b"), "cftc": ("sm.a", "sm.b")}  # fmt: skip


# every law's full check (the proposed law's adds the linear estimator analysis and its (T, k) map):
# about 2 s a law, 17 s for NTSM+UDE -- the full suite's
@pytest.mark.slow
@pytest.mark.parametrize("law", DEFAULTED)
def test_default_gains_pass_proofs(law):
    res = {r.id: r for r in run_checks(build_model(law_spec(law)))}
    assert res["a"].severity == "pass"
    assert not [r for r in res.values() if r.severity == "error"], [(r.id, r.message) for r in res.values()]
    for cid in OWN_PROOFS.get(law, ()):
        assert res[cid].status == "proven" and res[cid].severity == "pass", (cid, res[cid].message)


@pytest.mark.slow
@pytest.mark.parametrize("law", DEFAULTED)
def test_generate_and_verify_each_law(law, tmp_path):
    need_tool("gcc")
    b = build(law_spec(law))
    assert b.ok
    rep = verify(write_files(b.files, tmp_path / law))
    assert rep.ok, rep.format()
    assert rep.max_cpy_rel <= REL_BOUND


@pytest.mark.slow
def test_fosm_rho_below_bound_is_error():
    # |w| <= 1.3, rho = 1 < D: the paper's own condition rho > D fails
    res = {r.id: r for r in run_checks(build_model(law_spec("fosm", rho=1.0, beta=1.0)))}
    assert res["sm.b"].severity == "error"


@pytest.mark.slow
def test_pid_routh_condition():
    res = {r.id: r for r in run_checks(build_model(law_spec("pid", kp=1.0, ki=20.0, kd=1.0)))}
    assert res["l"].severity == "error"  # kd*kp = 1 < ki = 20: s^3 + s^2 + s + 20 is not Hurwitz
    kp, ki, kd = sp.symbols("kp ki kd", positive=True)
    conds = [sp.sympify(c, locals={"kp": kp, "ki": ki, "kd": kd}) for c in res["l"].data["hurwitz_conditions"]]
    assert any(sp.simplify(c - (kd * kp - ki)) == 0 for c in conds)


def _ref(spec, tmp_path):
    return load_reference(write_files(build(spec, run_check=False).files, tmp_path / spec.name))


def test_sign_of_zero_is_zero(tmp_path):
    ref = _ref(law_spec("fosm"), tmp_path)
    o = ref.Controller().step(0.25, -0.25, 0.0, 0.0, 0.0)  # sigma = e1 + e2 = 0 exactly
    assert o.sigma == 0.0 and o.tau == 0.25  # -beta e2 - rho sign(0) = 0.25


def test_ntsmc_signed_power_is_odd(tmp_path):
    ref = _ref(law_spec("ntsmc"), tmp_path)
    a = ref.Controller().step(0.0, 0.3, 0.0, 0.0, 0.0)
    b = ref.Controller().step(0.0, -0.3, 0.0, 0.0, 0.0)
    assert a.sigma == -b.sigma == pytest.approx(0.3**1.1, rel=1e-15)


def test_ftsmc_compensator_tracks_constant_disturbance(tmp_path):
    """Closed loop on the double integrator with w = 0.7: w_hat -> 0.7 (w_hat = w/(hs+1))."""
    ref = _ref(law_spec("ftsmc"), tmp_path)
    ctl = ref.Controller()
    x = y = 0.0
    ts = 1e-4
    for _ in range(30000):
        o = ctl.step(x, y, 0.0, 0.0, 0.0)
        x, y = x + ts * y, y + ts * (o.u + 0.7)
    assert o.w_hat == pytest.approx(0.7, abs=1e-6)
    assert abs(x) < 1e-3


def _constant_w_run(estimator, tmp_path, seconds, **gains):
    changes = {"name": f"e_{estimator}", "controller.estimator": estimator, **gains}
    spec = parse_spec(to_toml(make_spec(**changes)).encode())
    ctl = _ref(spec, tmp_path).Controller()
    x = y = 0.0
    ts = 1e-4
    w_hat, xs = [], []
    for _ in range(int(seconds / ts)):
        o = ctl.step(x, y, 0.0, 0.0, 0.0)
        x, y = x + ts * y, y + ts * (o.u + 0.7)
        w_hat.append(o.w_hat)
        xs.append(x)
    return w_hat, xs


def test_classical_estimator_converges_to_constant_w(tmp_path):
    w_hat, xs = _constant_w_run("classical", tmp_path, 4.0)
    assert w_hat[-1] == pytest.approx(0.7, abs=1e-4)


def test_paper_estimator_circles_constant_w(tmp_path):
    """Measured, not assumed: with (11) the estimate of a constant w = 0.7 keeps oscillating
    around it (an integral of sigma through a gain that vanishes near e2 = 0), slowly."""
    # the paper's own gains (rho = 50, T = 0.01), not the tests' base spec
    w_hat, xs = _constant_w_run("paper", tmp_path, 20.0, **{"controller.rho": 50.0, "controller.filter.T": 0.01})
    tail = w_hat[len(w_hat) // 2 :]
    assert sum(tail) / len(tail) == pytest.approx(0.7, abs=0.02)
    assert max(tail) - min(tail) > 0.05  # still circling after 20 s
    assert max(abs(v) for v in xs[len(xs) // 2 :]) < 2e-3


def test_classical_estimator_is_gf_of_w(tmp_path):
    """Open loop: drive the classical UDE with e2' = tau + w exactly (Euler-consistent) and a
    sinusoidal w; its estimate must follow Gf(jw) w -- 1/(1 - (wT)^2 + 2jkwT) for (24)."""
    spec = parse_spec(to_toml(make_spec(**{"name": "cl", "controller.estimator": "classical"})).encode())
    ref = _ref(spec, tmp_path)
    ctl = ref.Controller()
    ts, om = 1e-4, 20.0
    T, k = spec.gains["T"], spec.gains["k"]
    e2, t = 0.0, 0.0
    samples = []
    for i in range(60000):
        w = math.sin(om * t)
        o = ctl.step(0.0, e2, 0.0, 0.0, 0.0, ude_enable=False)  # u_n off: tau = u_eq only
        e2 += ts * (o.u + w)  # the plant: e2' = u + w (f = 0, g = 1, xd = 0)
        t += ts
        if i > 40000:
            samples.append((t, o.w_hat))
    gain = 1 / abs(complex(1 - (om * T) ** 2, 2 * k * om * T))
    amp = max(abs(v) for _, v in samples)
    assert amp == pytest.approx(gain, rel=5e-3)


@pytest.mark.slow
def test_cftc_alpha_equals_gamma_cancels_e2():
    res = {r.id: r for r in run_checks(build_model(law_spec("cftc")))}
    assert res["sm.a"].severity == "pass"  # sigma' = gamma beta |e2|^(gamma-1)(...): the e2 term cancels
