"""The analysis of one design: every number of ``designer analyze``, in one place.

:func:`linear_figures` computes what ``designer check`` needs (transfer functions, bandwidth, estimation
error, u_n transient, overshoot, margins, Euler bounds, discretisation); :func:`analyze` adds
the (T, k) map, the trade-off claims, the describing-function prediction with its simulation
and the requirements.  Both return an :class:`AnalysisResult`: a plain ``dict`` of JSON-ready
values, carrying the python-control objects the plots need in ``.context``.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from ..laws import LAWS
from ..measured import Battery, measure_map, nominal_margins, region_of_attraction, scenario_margins
from ..model import Model, law_model
from ..spec import Spec
from . import describing, discrete, response, tk_map
from .margins import freqresp, margins
from .requirements import requirements
from .transfer import (
    SymbolicLoop,
    error_tf,
    estimator_expr,
    estimator_ss,
    filter_ss,
    filter_tf,
    operating_point,
    rational_tf,
    sigma0_default,
)

#: the grid of the (T, k) map in ``designer check`` (analyze uses ``[analysis] grid_points``)
CHECK_GRID_POINTS = 5

DEFINITIONS = {
    "bandwidth_rad_s": "half-power (-3.01 dB) bandwidth of Gf: the first w with |Gf(jw)| = |Gf(0)|/sqrt(2)",
    "estimation_error_gain": "per disturbance frequency w: gain = |E(jw)|, E = 1 - Gf, the ratio |w~|/|w| of "
    "(22)/(25) when the loop slides (10); closed_loop_gain = |w~/w(jw)| of the linearised closed loop (no (10)); "
    "*_amplitude = gain times the disturbance amplitude: the steady estimation-error amplitude predicted",
    "un_transient_peak": "peak |u_n(t)| of the linearised closed loop started from sigma(0) = sigma0, e2(0) = 0, "
    "estimator at rest, w = 0 (null: the loop is unstable and u_n has no bounded transient)",
    "sigma0": "initial sigma of the u_n transient: [analysis] sigma0, default the largest |sigma(e(0))| over "
    "[check] initial_errors",
    "step_overshoot": "overshoot of w_hat above w for a unit step in w, as a fraction, with w_hat = Gf w "
    "(the paper's (10)-(11)); step_overshoot_closed_loop: the same in the linearised closed loop",
    "gain_margin": "the gain factor nearest to 1 (in dB) at which the linearised loop becomes unstable; < 1 means "
    "it goes unstable when its gain drops (conditionally stable loop); gain_margin_lower/upper bound the stable "
    "interval, null = unbounded",
    "phase_margin_deg": "180 + arg L(jw_c) at the gain crossover of the loop broken at the plant input",
    "delay_margin_s": "smallest extra loop delay that destabilises: min over crossovers of PM/w_c",
    "margins_basis": "top-level margins are of the sampled loop: plant (4) with zero-order hold at Ts, the "
    "controller stepped by forward Euler as generated, plus a one-sample computation delay z^-1; "
    "margins.continuous / margins.sampled (no extra delay) are given too",
    "euler_max_Ts_estimator": "largest Ts for which forward Euler keeps the estimator stable: the smaller of the "
    "filter Gf alone (ude_enable = 0: euler_max_Ts_filter) and the estimator with u_n = -w_hat fed back "
    "(euler_max_Ts_estimator_loop; its integrator pole at 0 is marginal at any Ts)",
    "euler_max_Ts_loop": "largest Ts for which the whole linearised loop stepped by forward Euler (the nominal "
    "simulation's scheme) is stable; sampled_max_Ts_loop(_delay): the first Ts at which the sampled-data loop "
    "(ZOH plant, Euler controller, with/without the one-sample delay) loses stability",
    "closed_loop_stable": "the linearised loop is stable in continuous time, stepped by Euler at Ts, and as a "
    "sampled-data loop at Ts with and without the one-sample delay (for p != q: the frozen linearisation only)",
    "discretisation": "estimator (sigma -> u_n, realised states) and filter Gf discretised at Ts by forward Euler "
    "(as the generated code steps them), ZOH and Tustin: poles/zeros, and the relative departure "
    "|Hd(exp(jw Ts)) - H(jw)|/|H(jw)| at the disturbance frequencies, the bandwidth and 0.1 pi/Ts; *_departure_max: "
    "the largest over [min(w_d, bandwidth)/10, bandwidth]",
    "linearisation": "p = q: the loop is linear, exact at the origin. p != q: frozen Jacobian at a point of the "
    "sliding motion (sigma = 0, e2 = e2*, estimator at rest) where the law is differentiable; not an equilibrium, "
    "so not a stability proof",
    "null": "JSON null stands for an unbounded (infinite) or undefined value",
}


class AnalysisResult(dict):
    """The analysis as a JSON-ready dict; ``.context`` holds the systems for plotting."""

    context: dict


def jsonable(x, keep_nonfinite: bool = False):
    """``x`` without its private (``_``) keys, with numpy scalars made Python, tuples made lists and
    inf/nan made ``None`` -- or, ``keep_nonfinite``, left for the file writer
    (:func:`designer.util.strict_json.dumps`), which makes them null with their reasons."""
    if isinstance(x, dict):
        return {str(k): jsonable(v, keep_nonfinite) for k, v in x.items() if not str(k).startswith("_")}
    if isinstance(x, (list, tuple)):
        return [jsonable(v, keep_nonfinite) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if keep_nonfinite or math.isfinite(x) else None
    return x


def applies_to(spec: Spec) -> bool:
    """The linear estimator analysis is defined for the paper's law with the paper's estimator
    (its (T, k) trade-off is that of an integral action on sigma) -- the one test of it."""
    return spec.law == "ntsm_ude" and LAWS[spec.law].gain_record(spec.gains).estimator == "paper"


def not_applicable(spec: Spec) -> str:
    """What ``analyze`` says of a spec :func:`applies_to` refuses: the law it has instead."""
    return ("analyze: the estimator analysis is defined for the ntsm_ude law with the paper's estimator, not "
            f"{LAWS[spec.law].describe(spec.gains)}")


def analysis_settings(model):
    """``(frequencies, amplitudes, sigma0)`` of the spec, with the documented defaults."""
    freqs, amps = model.spec.analysis.test_signals()
    a = model.spec.analysis
    sigma0 = a.sigma0 if a.sigma0 is not None else sigma0_default(model)
    return freqs, amps, sigma0


def _radius(M) -> float:
    return float(max(abs(np.linalg.eigvals(M))))


def linear_figures(model: Model, full: bool = True) -> AnalysisResult:
    """The frequency-response, margin and discretisation figures of the spec's design.

    ``full = False`` (``designer check``) leaves out the margins along the frozen sweep."""
    if not applies_to(model.spec):
        raise ValueError("the estimator analysis is defined for the ntsm_ude law with the paper's estimator")
    spec = model.spec
    g = model.law.gain_record(spec.gains)
    ts = spec.sample_time
    freqs, amps, sigma0 = analysis_settings(model)
    H_expr = estimator_expr(model)
    Gf, E, H = filter_tf(model), error_tf(model), rational_tf(H_expr, model.param_values)
    Hss, Fss = estimator_ss(model), filter_ss(model)
    bw = response.bandwidth(Gf)
    e2p = operating_point(model)
    sloop = SymbolicLoop(model, e2p)
    L = sloop.at()

    # estimation error at the disturbance frequencies
    e_paper = np.abs(freqresp(ct.ss(E), freqs))
    e_loop = np.abs(freqresp(L.estimation_error(), freqs))
    est = [
        {"omega": w, "gain": float(a), "closed_loop_gain": float(b), "disturbance_amplitude": A,
         "error_amplitude": float(a * A), "closed_loop_error_amplitude": float(b * A)}
        for w, a, b, A in zip(freqs, e_paper, e_loop, amps)
    ]  # fmt: skip

    # stability of the linearised loop
    poles = L.poles()
    stable_ct = bool(np.all(poles.real < 0))
    rad_euler = _radius(L.euler_matrix())
    rad_s = _radius(L.sampled_matrix())
    rad_d = _radius(L.sampled_matrix(delay=True))
    stable = bool(stable_ct and rad_euler < 1 and rad_s < 1 and rad_d < 1)

    peak, t_peak = response.peak(L.A, L.out["u_n"], L.x0_sigma(sigma0))
    ov, _ = response.step_overshoot(ct.ss(Gf))
    ov_cl, _ = response.step_overshoot(L.closed("w_hat"))

    m_c = margins(L.loop())
    m_s = margins(L.loop_sampled())
    m_d = margins(L.loop_sampled(delay=True))

    # forward-Euler bounds
    b_filter = discrete.euler_max_ts(Fss.A)
    b_est_loop = discrete.euler_max_ts(Hss.A)
    b_loop = discrete.euler_max_ts(L.A)
    b_samp = discrete.first_unstable_ts(lambda h: _radius(L.sampled_matrix(h)))
    b_samp_d = discrete.first_unstable_ts(lambda h: _radius(L.sampled_matrix(h, delay=True)))

    # the estimator and the filter discretised side by side
    nyq = math.pi / ts
    probe = sorted(set(freqs + [bw, 0.1 * nyq]))
    band = (min(freqs + [bw]) / 10.0, bw)  # the estimator's working band: up to Gf's bandwidth
    disc = {}
    for name, sysc in (("estimator", Hss), ("filter", Fss)):
        ds = discrete.discretise(sysc, ts)
        disc[name] = {
            "methods": {k: discrete.pole_zero(v) for k, v in ds.items()},
            "euler_departure": discrete.departure(sysc, ds["euler"], probe),
            **{f"{k}_departure_max": discrete.max_departure(sysc, v, *band) for k, v in ds.items()},
        }

    if sloop.exact:
        basis = "p = q: the loop is linear; linearised exactly at the origin"
        sweep = None
    else:
        basis = (f"p != q: frozen linearisation at e2* = {e2p:.4g} on sigma = 0 (e1* = {L.e1:.4g}); "
                 "not a stability proof -- see describing_function and check (l.sim)")  # fmt: skip
        sweep = frozen_sweep(sloop, e2p, with_margins=full)

    top = m_d
    res = AnalysisResult(
        name=spec.name,
        law=spec.law,
        design={"p": g.p, "q": g.q, "rho": g.rho, "order": g.order, "T": g.T, "k": g.k, "Ts": ts},
        transfer_functions={
            "Gf": _tf_str(Gf), "E": _tf_str(E), "un_over_sigma": _tf_str(H), "un_over_sigma_symbolic": str(H_expr),
            "loop": _tf_str(ct.ss2tf(L.loop())),
        },  # fmt: skip
        disturbance_frequencies=freqs,
        bandwidth_rad_s=bw,
        estimation_error_gain=est,
        sigma0=sigma0,
        un_transient_peak=peak,
        un_transient_peak_time_s=t_peak,
        step_overshoot=ov,
        step_overshoot_closed_loop=ov_cl,
        gain_margin=top["gain_margin"],
        gain_margin_db=top["gain_margin_db"],
        gain_margin_lower=top["gain_margin_lower"],
        gain_margin_upper=top["gain_margin_upper"],
        phase_margin_deg=top["phase_margin_deg"],
        crossover_rad_s=top["crossover_rad_s"],
        delay_margin_s=top["delay_margin_s"],
        margins={"continuous": m_c, "sampled": m_s, "sampled_delay": m_d},
        euler_max_Ts_estimator=min(b_filter, b_est_loop),
        euler_max_Ts_filter=b_filter,
        euler_max_Ts_estimator_loop=b_est_loop,
        euler_max_Ts_loop=b_loop,
        sampled_max_Ts_loop=b_samp,
        sampled_max_Ts_loop_delay=b_samp_d,
        closed_loop_stable=stable,
        closed_loop_stable_continuous=stable_ct,
        spectral_radius={"euler": rad_euler, "sampled": rad_s, "sampled_delay": rad_d},
        closed_loop_poles=[[float(p.real), float(p.imag)] for p in poles],
        linearisation={"exact": sloop.exact, "e1": L.e1, "e2": L.e2, "basis": basis, "frozen_sweep": sweep},
        discretisation={"Ts": ts, **disc},
        definitions=DEFINITIONS,
    )
    res.context = {"model": model, "Gf": Gf, "E": E, "H": H, "Hss": Hss, "Fss": Fss, "loop": L, "sloop": sloop,
                   "freqs": freqs, "amps": amps}  # fmt: skip
    return res


def _tf_str(tf) -> str:
    """``(num) / (den)`` in powers of s, 6 significant digits."""

    def poly(c):
        c = np.asarray(c, dtype=float)
        n = len(c) - 1
        terms = []
        for i, a in enumerate(c):
            if a == 0:
                continue
            p = n - i
            terms.append(f"{a:.6g}" + (f"*s^{p}" if p > 1 else "*s" if p == 1 else ""))
        return " + ".join(terms) or "0"

    return f"({poly(tf.num[0][0])}) / ({poly(tf.den[0][0])})"


def frozen_sweep(sloop, e2p, n=9, with_margins=True) -> list:
    """The frozen linearisation along the sliding motion: e2* from e2p down four decades."""
    out = []
    for e2 in e2p * np.logspace(0, -4, n):
        L = sloop.at(e2=float(e2))
        poles = L.poles()
        row = {"e2": float(e2), "stable": bool(np.all(poles.real < 0)), "rightmost_pole": float(max(poles.real))}
        if with_margins:
            m = margins(L.loop())
            row.update(phase_margin_deg=m["phase_margin_deg"], gain_margin=m["gain_margin"])
        out.append(row)
    return out


def analyze(model, *, simulate: bool = True, grid_points: int | None = None) -> AnalysisResult:
    """The whole analysis: :func:`linear_figures` plus the (T, k) map, the claims, describing functions
    (with their simulation when ``simulate``), the measured layer and the requirements.

    Parameters
    ----------
    model : designer.model.Model
        An ntsm_ude model (``build_model(spec)``); with a ``[differentiator]`` the linear
        analysis is of the law with an exact velocity, the measured layer of the generated step
        with its differentiator and sensing path.
    simulate : bool
        Measure: the describing-function comparison, the battery, the measured margins and the
        measured (T, k) map.  Without, only the linear figures.
    grid_points : int, optional
        Points per axis of the (T, k) map; default ``[analysis] grid_points``.
    """
    full = model
    if model.spec.differentiator is not None:
        model = law_model(model.spec)
    res = linear_figures(model)
    ctx = res.context
    freqs, amps, sigma0 = analysis_settings(model)
    ev = tk_map.Evaluator(model, freqs, sigma0, loop=ctx["sloop"])
    Ts, ks = tk_map.default_grid(model, grid_points)
    grid = tk_map.sweep(ev, Ts, ks)
    claims = [tk_map.claim_T(ev, grid), tk_map.claim_k(ev, grid), tk_map.claim_filter(model, ev)]
    res["tk_map"] = grid
    res["claims"] = claims
    res["describing_function"] = describing_function(model, simulate=simulate)
    measured = None
    if simulate:
        measured = measured_layer(full, res, freqs, amps, sigma0)
    res["requirements"] = requirements(full, res, measured)
    ctx["grid"] = grid
    return res


def measured_layer(model, res, freqs, amps, sigma0):
    """The measured figures beside the linear ones (keys added to ``res``); returns the
    battery's runs.  Margins are measured on the nominal world, or on the spec's own plant model
    when it has one (the rig)."""
    spec = model.spec
    battery = Battery(spec, model)
    measured = battery.run(freqs, amps)
    for e, sm in zip(res["estimation_error_gain"], measured["sinusoids"]):
        e["linear_gain"] = e["gain"]
        e["measured_gain"] = sm.get("measured_gain")
        e["measured_e1_gain"] = sm.get("e1_gain")
    sc = measured["scenario"]
    res["estimation_error_scenario"] = sc.get("estimation_error_scenario") if sc else None
    res["max_abs_e1_scenario"] = sc.get("max_abs_e1") if sc else None
    res["step_overshoot_measured"] = measured["step"].get("w_hat_overshoot")
    un = battery.un_peak(sigma0)
    res["un_transient_peak_measured"] = un["peak"] if un else None
    res["un_transient_peak_nominal"] = un  # the key of earlier versions: the same measurement
    own_plant = spec.simulation is not None and spec.simulation.plant_model != "nominal"
    search = scenario_margins(spec) if own_plant else nominal_margins(battery)
    margins_m = search.all()
    res.update({k: margins_m[k] for k in ("gain_margin_measured_lower", "gain_margin_measured_upper",
                                          "delay_margin_measured_s")})  # fmt: skip
    res["margins_measured"] = margins_m
    res.update(search.curves())  # cycle_amplitude_vs_gain, cycle_amplitude_vs_delay, cycle_amplitude_bound
    res["region_of_attraction"] = region_of_attraction(battery)
    measure_map(battery, res["tk_map"], freqs, amps, sigma0)
    res["measured_basis"] = {
        "battery": "the generated C step in closed loop with the nominal plant (forward Euler at Ts): "
                   "see designer.measured.battery",
        "margins": margins_m["basis"],
    }
    res["definitions"] = dict(res["definitions"], **MEASURED_DEFINITIONS)
    return measured


MEASURED_DEFINITIONS = {
    "measured_gain": "estimation_error_gain[i].measured_gain: the fundamental at w_i of w - w_hat over 3 periods after "
    "the transient, divided by A_i, in regulation at x_d = 0 from rest under w = A_i sin(w_i t) (the nonlinear "
    "sampled loop, battery (b)); linear_gain = gain = |E(j w_i)|",
    "estimation_error_scenario": "max |w - w_hat| / max |w| over the second half of the [simulation] scenario run on "
    "the nominal plant (battery (d)); null without a scenario or with w = 0",
    "gain_margin_measured": "gain_margin_measured_lower/_upper: the factors c < 1 and c > 1 on the plant's input gain "
    "(y' = f + c g u + w) at which the measured loop stops holding, by search over [1e-2, 1e2] to 2 %; null: it holds "
    "over the whole range on that side; 1 (and margins_measured.nominal_holds false) when the nominal point itself "
    "does not hold",
    "delay_margin_measured_s": "the largest number of extra whole samples of delay on u at which the measured loop "
    "still holds, times Ts",
    "un_transient_peak_measured": "peak |u_n| of the measured loop from e(0) = (sigma0, 0), w = 0",
    "cycle_amplitude_vs_gain": "[[c, amplitude], ...]: the steady |e1| (units of x; the end envelope of every [check] "
    "initial error's run on the nominal world, or |e1| over the last tenth of the scenario on the spec's own plant) "
    "at the input-gain factor c, doubled up and halved down from 1 until two points in a row fail or exceed "
    "cycle_amplitude_bound; null where the loop diverges, grows or faults",
    "cycle_amplitude_vs_delay": "[[delay_s, amplitude], ...]: the same along extra whole samples of delay on u (0, 1, "
    "2, 4, ...)",
    "cycle_amplitude_bound": "the amplitude the margins are judged against: [requirements] max_limit_cycle_amplitude, "
    "else a tenth of [simulation] settling_band, else 1e-4 (on the spec's own plant: the settling band)",
    "region_of_attraction": "the largest box |e1| <= e1_max, |e2| <= e2_max (the [check] initial errors' extent "
    "scaled by powers of 2) from whose 3 x 3 grid every run on the nominal world holds; null when the smallest fails",
    "step_overshoot_measured": "overshoot of w_hat for a step in w of height A_1, measured from rest",
    "tk_map.points[].verdict": "the measured loop at that (T, k): converges, cycles or diverges (battery (a)); "
    "error_measured / un_peak_measured as above; pareto_measured: the front of the converging points",
}


def describing_function(model, simulate=True, lsim_runs=None) -> dict:
    """Harmonic balance, and the nominal loop simulated from each predicted stable cycle."""
    hb = describing.harmonic_balance(model)
    out = dict(hb)
    if hb["applicable"] and simulate:
        out["comparison"] = describing.compare(model, hb, model.spec.check.duration)
        out["initial_error_runs"] = describing.simulate_initial_errors(model, model.spec.check.duration)
    return out
