"""The measured battery: the generated controller in closed loop with each world the spec declares.

Every claim about the design that no exact argument covers is measured here, on the nonlinear
sampled loop -- the generated C step (the very code ``designer generate`` writes, faults, clamps
and saturation included) around the plant of one declared world (:mod:`designer.measured.worlds`):
the nominal plant of :func:`designer.model.nominal_world`, forward Euler at Ts; the
``[simulation]`` plant with its solver and sensing path where it differs; an ``[uncertainty]``
corner or draw of either -- on a stated set of runs:

(a) ``initial_errors``: regulation at x_d = 0 from each ``[check] initial_errors`` pair, w = 0,
    for ``[check] duration``; with ``[actuator]`` once without and once with the limits.  With a
    ``[differentiator]`` these runs measure the ADC (``[io]``) but no noise: stability is a
    deterministic property; the same runs with the spec's noise give the noise floor.
(b) ``sinusoids``: regulation from e(0) = 0 under w = A_i sin(w_i t) for each ``[analysis]``
    frequency; after the transient (5 filter time constants and 3 periods, whichever is
    longer) the fundamental at w_i of w - w_hat and of e1 over 3 periods, each divided by A_i.
(c) ``step``: a step of height A_1 in w from rest: the overshoot of w_hat and the peak |u_n|.
(d) ``scenario``: with ``[simulation]``, its reference and disturbance on the battery's world:
    over the second half of the run max|w - w_hat| / max|w| and max|e1|.

Every figure of e1 is the plant's own x - x_d (:data:`designer.engine.PLANT_ERROR`), never the
controller's output e1 (a faulting step reports 0 there); every run counts the samples on which
the controller faulted, and a run with any is never converged (``fault_samples`` in (b)-(d)).

A run's verdict is :func:`designer.measured.classify.classify`'s.  What "measured" promises:
these runs, on this world, at these numbers -- nothing about initial conditions, disturbances
or plants that were not run.
"""

from __future__ import annotations

import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from ..engine import PLANT_ERROR, Loop
from ..errors import DesignerError
from ..ir import StepIR
from ..model import Model, nominal_world
from ..spec import Spec
from .classify import CHATTER, FAILED, SETTLED, Run, classify
from .worlds import NOMINAL, World

__all__ = ["Battery", "fundamental", "filter_time_constant", "worker_pool", "UNLIMITED", "MAX_RUN_SAMPLES",
           "RunTooLong", "cycle_bound", "DEFAULT_CYCLE_AMPLITUDE"]  # fmt: skip

#: an actuator limit that never acts; finite in float32 too, since the run-time check of a float32
#: step refuses a limit it rounds to infinity (and would fault every sample)
UNLIMITED = 1e30
#: the steady cycle amplitude the loop may keep when the spec states no bound and no settling band
DEFAULT_CYCLE_AMPLITUDE = 1e-4
#: a run that ends above tolerance is re-run this many times as long before it is judged
CONFIRM_FACTOR = 3
#: ... and grows only if its error at the end of the longer run is this many times larger (an
#: unstable loop grows without bound; a quantised or chaotic cycle wanders by a few levels)
GROWTH_FACTOR = 5.0
#: samples of any one run of the battery (a re-run included): the memory of its log (at most
#: 4 columns of doubles, 128 MB) and its time (about 0.2 s of C) are bounded for every design
MAX_RUN_SAMPLES = 4_000_000


class RunTooLong(DesignerError):
    """A run the battery would need is longer than :data:`MAX_RUN_SAMPLES` samples."""


def fundamental(t, v, omega) -> float:
    """Amplitude of the component of ``v`` at ``omega`` (least squares on sin, cos and a bias).

    Solved through its 3 x 3 normal equations: over the whole periods the battery uses the
    three columns are nearly orthogonal, so the Gram matrix is well conditioned, and six dot
    products replace a QR of an n x 3 matrix."""
    sn, cs = np.sin(omega * t), np.cos(omega * t)
    cols = (sn, cs)
    n = float(len(t))
    gram = np.array([[sn @ sn, sn @ cs, sn.sum()], [sn @ cs, cs @ cs, cs.sum()], [sn.sum(), cs.sum(), n]])
    rhs = np.array([c @ v for c in cols] + [v.sum()])
    coef = np.linalg.solve(gram, rhs)
    return float(math.hypot(coef[0], coef[1]))


def _faults(column) -> int:
    """The samples of a log's ``fault`` column on which the controller faulted."""
    return int(np.count_nonzero(column))


def worker_pool(workers: int | None = None):
    """The thread pool the measured runs share the cores with (ctypes releases the GIL): ``workers``
    threads, by default one per core (at most 4)."""
    return ThreadPoolExecutor(max_workers=workers or max(1, min(4, os.cpu_count() or 1)))


def filter_time_constant(model) -> float:
    """The slowest time constant of the law's estimator filter (0 for a law without one): the
    law's own :meth:`~designer.laws.Law.estimator_filter`."""
    filt = model.law.estimator_filter(model.spec.gains)
    return 0.0 if filt is None else float(filt.time_constant)


def cycle_bound(spec: Spec) -> tuple[float, str]:
    """``(amplitude, basis)``: the largest steady oscillation of the plant's e1, in the units of x,
    that the measured loop may keep -- ``[requirements] max_limit_cycle_amplitude``, else a tenth
    of ``[simulation] settling_band``, else :data:`DEFAULT_CYCLE_AMPLITUDE` -- and where it comes
    from, in words.  Never a fraction of |e(0)|: a cycle is a property of the loop, not of a start."""
    stated = spec.requirements.max_limit_cycle_amplitude
    if stated is not None:
        return float(stated), f"[requirements] max_limit_cycle_amplitude = {stated:g}"
    band = spec.simulation.settling_band if spec.simulation is not None else None
    if band is not None:
        return 0.1 * band, f"the default {0.1 * band:g}, a tenth of [simulation] settling_band = {band:g}"
    return DEFAULT_CYCLE_AMPLITUDE, (f"the default {DEFAULT_CYCLE_AMPLITUDE:g} in the units of x (no [simulation] "
                                     "settling_band to take a tenth of)")  # fmt: skip


@dataclass
class Battery:
    """The battery of one design (module docstring) on one of its declared worlds (``world``,
    :mod:`designer.measured.worlds`; ``loop``: that world's compiled loop when the caller has it,
    shared by the worlds that differ only in parameters); build once, run as often as needed."""

    spec: Spec
    model: Model | None = None
    ir: StepIR | None = None
    loop: Loop | None = None
    world: World = NOMINAL

    def __post_init__(self):
        if self.loop is None:
            plant = self.spec if self.world.base == "simulation" else nominal_world(self.spec)
            self.loop = Loop(plant, self.model, self.ir)
        self.model = self.loop.model
        self.world_values = dict(self.world.values)
        self.ts = self.spec.sample_time
        names = set(self.loop.columns)
        self.has_estimate = "w_hat" in {s.name for s in self.model.parts.signals}
        self.has_un = "u_n" in names
        self.noise = self.world_values.get("noise", self.loop.world_defaults.get("noise", 0.0))
        self.tau_f = filter_time_constant(self.model)
        self.cycle_accept, self.cycle_basis = cycle_bound(self.spec)
        self._memo, self._memo_lock = {}, threading.Lock()
        #: (a)-(d) of this world when a measurement ran them (:func:`designer.measured.robustness.measure_design`)
        self.measured = None

    def _run(self, n, cols, params=None, world=None):
        """A run of the loop on this battery's world: its parameters, then the run's own ``world``
        (a run's knobs -- regulation, test signals, the noise -- win over the world's)."""
        return self.loop.run(n, cols=cols, params=params, world={**self.world_values, **(world or {})})

    def samples(self, duration: float, what: str) -> int:
        """The samples of a run of ``duration`` s at Ts (``what``: the run, for the message)."""
        n = duration / self.ts
        if not n <= MAX_RUN_SAMPLES:
            raise RunTooLong(f"battery {what}: a run of {duration:.4g} s at Ts = {self.ts:g} s would be {n:.3g} samples; "
                             f"a run has at most {MAX_RUN_SAMPLES:.0e}")  # fmt: skip
        return max(1, int(round(n)))

    def _remembered(self, what, params, world, compute, *args):
        """``compute()`` once per run: the loop is deterministic, so a run asked for again (a
        claim at the design's own numbers, after the check ran them) is read back.  Parameters
        and world values equal to the loop's defaults do not distinguish runs."""
        pd, wd = self.loop.param_defaults, self.loop.world_defaults
        key = (what, args,
               tuple(sorted((k, float(v)) for k, v in (params or {}).items() if float(v) != pd.get(k))),
               tuple(sorted((k, float(v)) for k, v in (world or {}).items() if float(v) != wd.get(k))))  # fmt: skip
        with self._memo_lock:
            if key in self._memo:
                return self._memo[key]
        value = compute()
        with self._memo_lock:
            self._memo[key] = value
        return value

    # ------------------------------------------------------------------ (a)
    def initial_error_jobs(self, params=None, world=None, limits=True, noise=False, duration=None):
        """One job (a callable returning a :class:`Run`) per ``[check]`` initial error
        (regulation, w = 0)."""
        return [self.initial_error_job(e0, params, world, limits, noise, duration)
                for e0 in self.spec.check.initial_errors]  # fmt: skip

    def initial_error_job(self, e0, params=None, world=None, limits=True, noise=False, duration=None):
        """The job of run (a) from the initial error ``e0`` = (e1, e2) (regulation, w = 0), judged at
        the ``[check]`` tolerance relative to |e(0)|."""
        cs = self.spec.check
        n = self.samples(duration or cs.duration, "(a)")
        params = dict(params or {})
        if not limits and self.spec.actuator is not None:
            params.update(u_min=-UNLIMITED, u_max=UNLIMITED)
        e0n = max(abs(e0[0]), abs(e0[1]))
        w = self.initial_error_world(e0, noise, world)
        return lambda: self._classified(n, params, w, e0n, cs.tolerance * e0n, f"e(0) = ({e0[0]:g}, {e0[1]:g})")

    @staticmethod
    def initial_error_world(e0, noise=False, world=None) -> dict:
        """The world of run (a) from the initial error ``e0``: regulation at x_d = 0, w = 0, the noise
        off unless ``noise``, the run stopped past 1e6 |e(0)|; ``world`` overrides."""
        e0n = max(abs(e0[0]), abs(e0[1]))
        return {"x0": e0[0], "y0": e0[1], "ref_scale": 0.0, "dist_scale": 0.0, "abort_e1": 1.01e6 * e0n,
                **({} if noise else {"noise": 0.0}), **(world or {})}  # fmt: skip

    def initial_error_runs(self, **kw):
        """:meth:`initial_error_jobs`, run (in parallel)."""
        with worker_pool() as pool:
            return [f.result() for f in [pool.submit(j) for j in self.initial_error_jobs(**kw)]]

    def _classified(self, n, params, world, e0n, tol, label) -> Run:
        """:meth:`_classify_run`, remembered."""
        return self._remembered("a", params, world, lambda: self._classify_run(n, params, world, e0n, tol, label),
                                n, e0n, tol, label)

    def _classify_run(self, n, params, world, e0n, tol, label) -> Run:
        """The verdict on one run; a run that ends above tolerance without diverging is run again
        :data:`CONFIRM_FACTOR` times as long, and its verdict is the longer run's: it decays if
        its error at the end halves, or shrinks while the longer run still decays window by
        window; it grows only if it grows by :data:`GROWTH_FACTOR`; otherwise the error is
        sustained (a cycle, chattering, a stall)."""
        log = self._run(n, cols=(PLANT_ERROR, "fault"), params=params, world=world)
        run = classify(log[:, 0], self.ts, e0n, tol, n * self.ts, label, samples=n, faults=_faults(log[:, 1]))
        if run.kind in ("converged", "diverges", "faults"):
            return run
        m = min(n * CONFIRM_FACTOR, MAX_RUN_SAMPLES)
        log = self._run(m, cols=(PLANT_ERROR, "fault"), params=params, world=world)
        longer = classify(log[:, 0], self.ts, e0n, tol, m * self.ts, label, samples=m, faults=_faults(log[:, 1]))
        if longer.kind in ("converged", "diverges", "faults"):
            longer.rerun_ratio = longer.amplitude / run.amplitude if run.amplitude > 0 else None
            return longer
        if longer.amplitude <= 0.5 * run.amplitude or (longer.kind == "decaying" and longer.amplitude < run.amplitude):
            kind = "decaying"
        elif longer.amplitude >= GROWTH_FACTOR * run.amplitude and longer.kind == "growing":
            kind = "growing"
        elif longer.kind in ("limit cycle", "chattering", "stalled"):
            kind = longer.kind
        else:  # still "decaying" or "growing" by a little: sustained at this amplitude
            kind = "limit cycle" if longer.frequency_hz > 0 else "stalled"
        ratio = longer.amplitude / run.amplitude if run.amplitude > 0 else float("inf")
        return Run(kind, longer.amplitude, longer.growth, longer.frequency_hz if kind in ("limit cycle", "chattering")
                   else 0.0, tol, m * self.ts, label, rerun_ratio=ratio, samples=m)

    def holds(self, runs) -> bool:
        """No run fails: each settles, chatters (bounded), or sustains an error no larger than the
        accepted cycle amplitude."""
        return all(self.verdict(r) != "fails" for r in runs)

    def verdict(self, run: Run) -> str:
        """``holds``, ``chatters`` (the sampled switching of a discontinuous law, bounded) or
        ``fails``; a cycle within ``[requirements] max_limit_cycle_amplitude`` holds."""
        if run.kind in SETTLED:
            return "holds"
        if run.kind in FAILED:
            return "fails"
        if self.cycle_accept is not None and run.amplitude <= self.cycle_accept:
            return "holds"
        if run.kind in CHATTER:
            return "chatters"
        return "fails"

    # ------------------------------------------------------------------ (b)
    def sinusoid_durations(self, omega):
        """``(transient, window)`` of battery (b) at ``omega``: 5 filter time constants and 3 periods,
        whichever is longer, then 3 periods."""
        period = 2 * math.pi / omega
        transient = max(5.0 * self.tau_f, 3.0 * period)
        return transient, 3.0 * period

    def sinusoid(self, omega, amp, params=None):
        """Measured gains at ``omega``: |w - w_hat|_1 / A (laws with an estimate) and |e1|_1 / A."""
        return dict(self._remembered("b", params, None, lambda: self._sinusoid(omega, amp, params), omega, amp))

    def _sinusoid(self, omega, amp, params):
        transient, window = self.sinusoid_durations(omega)
        n = self.samples(transient + window, f"(b) at {omega:g} rad/s")
        world = {"x0": 0.0, "y0": 0.0, "ref_scale": 0.0, "dist_scale": 0.0, "test_amp": amp, "test_omega": omega,
                 "noise": 0.0}  # fmt: skip
        cols = ("t", PLANT_ERROR, "w", "fault") + (("w_hat",) if self.has_estimate else ())
        log = self._run(n, cols=cols, params=params, world=world)
        out = {"omega": omega, "amplitude": amp, "transient_s": transient, "window_s": window,
               "fault_samples": _faults(log[:, 3])}  # fmt: skip
        if len(log) < n or not np.all(np.isfinite(log)):
            return out | {"finite": False, "measured_gain": math.inf, "e1_gain": math.inf}
        m = self.loop.samples(window)
        t, e1, w = log[-m:, 0], log[-m:, 1], log[-m:, 2]
        out |= {"finite": True, "e1_gain": fundamental(t, e1, omega) / amp}
        if self.has_estimate:
            out["measured_gain"] = fundamental(t, w - log[-m:, 4], omega) / amp
        return out

    # ------------------------------------------------------------------ (c)
    def step(self, amp, params=None, duration=None):
        """A step of ``amp`` in w from rest: the overshoot of w_hat and the peak |u_n|."""
        duration = duration or max(10.0 * self.tau_f, 2.0)
        n = self.samples(duration, "(c), 10 filter time constants")
        world = {"x0": 0.0, "y0": 0.0, "ref_scale": 0.0, "dist_scale": 0.0, "test_step": amp, "test_step_time": 0.0,
                 "noise": 0.0}  # fmt: skip
        cols = (("t", PLANT_ERROR, "fault") + (("w_hat",) if self.has_estimate else ())
                + (("u_n",) if self.has_un else ()))  # fmt: skip
        log = self._run(n, cols=cols, params=params, world=world)
        out = {"amplitude": amp, "duration_s": duration, "max_abs_e1": float(np.max(np.abs(log[:, 1]))),
               "fault_samples": _faults(log[:, 2]), "finite": bool(len(log) == n and np.all(np.isfinite(log)))}
        j = 3
        if self.has_estimate:
            out["w_hat_overshoot"] = max(0.0, float(np.max(np.sign(amp) * log[:, j])) / abs(amp) - 1.0)
            j += 1
        if self.has_un:
            out["un_peak"] = float(np.max(np.abs(log[:, j])))
        return out

    def un_peak(self, sigma0, params=None, duration=None):
        """Peak |u_n| from e(0) = (sigma0, 0), w = 0 (the u_n transient of Section IV.A)."""
        out = self._remembered("un", params, None, lambda: self._un_peak(sigma0, params, duration), sigma0, duration)
        return dict(out) if out is not None else None

    def _un_peak(self, sigma0, params, duration):
        if not self.has_un:
            return None
        duration = duration or min(self.spec.check.duration, 10.0)
        n = self.samples(duration, "(u_n peak)")
        world = {"x0": sigma0, "y0": 0.0, "ref_scale": 0.0, "dist_scale": 0.0, "noise": 0.0}
        log = self._run(n, cols=("u_n", "fault"), params=params, world=world)
        i = int(np.argmax(np.abs(log[:, 0])))
        return {"peak": float(abs(log[i, 0])), "time_s": float(i * self.ts), "sigma0": sigma0, "duration_s": duration,
                "fault_samples": _faults(log[:, 1])}  # fmt: skip

    # ------------------------------------------------------------------ (d)
    def scenario(self, params=None):
        """The [simulation] scenario on the nominal plant (None without one)."""
        sim = self.spec.simulation
        if sim is None:
            return None
        n = self.samples(sim.duration, "(d)")
        cols = ("t", PLANT_ERROR, "w", "fault") + (("w_hat",) if self.has_estimate else ())
        log = self._run(n, cols=cols, params=params, world={"x0": sim.x0, "y0": sim.y0, "noise": 0.0})
        half = log[len(log) // 2 :]
        out = {"duration_s": sim.duration, "finite": bool(len(log) == n and np.all(np.isfinite(log))),
               "max_abs_e1": float(np.max(np.abs(half[:, 1]))) if len(half) else math.inf,
               "fault_samples": _faults(log[:, 3])}  # fmt: skip
        if self.has_estimate:
            wmax = float(np.max(np.abs(half[:, 2]))) if len(half) else 0.0
            err = float(np.max(np.abs(half[:, 2] - half[:, 4]))) if len(half) else math.inf
            out["max_abs_w_error"] = err
            out["max_abs_w"] = wmax
            out["estimation_error_scenario"] = err / wmax if wmax > 0 else None
        return out

    # ------------------------------------------------------------------ the whole battery
    def run(self, freqs, amps, pool=None, also=None):
        """(a)-(d) at the spec's numbers; a dict of JSON-ready values and :class:`Run` lists.

        ``also(pool)``, when given, is called once the battery's jobs are queued, so that more runs
        share the same workers; its result is then returned beside the battery's."""
        if pool is None:
            with worker_pool() as own:
                return self.run(freqs, amps, own, also)
        gather = self.submit(freqs, amps, pool)
        extra = also(pool) if also is not None else None
        out = gather()
        return (out, extra) if also is not None else out

    def submit(self, freqs, amps, pool):
        """Queue (a)-(d) in ``pool``; returns the function that waits for them and returns
        :meth:`run`'s dict -- so that several worlds' batteries share one pool's workers."""

        def submit(jobs):
            return [pool.submit(j) for j in jobs]

        fa = submit(self.initial_error_jobs(limits=False))
        fl = submit(self.initial_error_jobs(limits=True)) if self.spec.actuator is not None else None
        # the noise floor is reported, not judged: measured on the nominal world only (on the others
        # it would double the cost of (a) for a figure no verdict reads)
        fn = submit(self.initial_error_jobs(noise=True)) if self.noise and self.world == NOMINAL else None
        fs = [pool.submit(self.sinusoid, w, a) for w, a in zip(freqs, amps)]
        fstep = pool.submit(self.step, amps[0] if amps else 1.0)
        fscn = pool.submit(self.scenario)

        def gather():
            return {
                "initial_errors": [f.result() for f in fa],
                "initial_errors_limited": [f.result() for f in fl] if fl else None,
                "initial_errors_noise": [f.result() for f in fn] if fn else None,
                "sinusoids": [f.result() for f in fs],
                "step": fstep.result(),
                "scenario": fscn.result(),
            }

        return gather
