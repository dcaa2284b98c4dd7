"""The battery at perturbed loops, and the battery started in the background.

:func:`margin_points` names where check (m) measures robustness -- the requirement's gain and
delay margins when stated, else :data:`MARGIN_POINTS` -- and :func:`measured_robustness` runs
battery (a) there.  :func:`start` runs the whole measurement (battery (a)-(d) and the margin
points) in a background thread: the runs are C with the GIL released, so they proceed while the
caller loads python-control and makes the symbolic proofs.
"""

from __future__ import annotations

import math
import platform
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

from ..errors import DesignerError
from ..ir import StepIR
from ..model import Model
from ..spec import Spec
from ..util.cc import compiler_version
from .battery import Battery, worker_pool
from .worlds import declared_worlds

__all__ = ["MARGIN_POINTS", "margin_points", "robustness_jobs", "measured_robustness", "measure_design",
           "world_batteries", "battery_on", "Pending", "start", "RESULTS_CACHE", "results_key"]  # fmt: skip

#: the gain factors and extra delay (samples) at which (m) measures robustness when
#: [requirements] states no margin: 6 dB either way and the one-sample computation delay
MARGIN_POINTS = {"gains": (0.5, 2.0), "delay_samples": 1}
#: the interpreter's thread switch interval while a measurement runs in the background (s)
SWITCH_INTERVAL = 1e-3


def margin_points(battery, requirements=None):
    """The robustness points (m) measures: ``(gains, delay_samples)``: the requirement's margins
    when stated, else :data:`MARGIN_POINTS`.  A stated ``min_gain_margin_db = 0`` leaves no gain
    point (``()``) and ``min_delay_margin_s = 0`` no delay point (0): the spec requires none."""
    gains, delay = MARGIN_POINTS["gains"], MARGIN_POINTS["delay_samples"]
    req = requirements
    if req is not None and req.min_gain_margin_db is not None:
        f = 10.0 ** (req.min_gain_margin_db / 20.0)
        gains = (1.0 / f, f) if f > 1.0 else ()
    if req is not None and req.min_delay_margin_s is not None:
        delay = max(1, math.ceil(req.min_delay_margin_s / battery.ts - 1e-9)) if req.min_delay_margin_s > 0 else 0
    return gains, delay


def robustness_jobs(battery, gains, delay):
    """``[(label, [jobs])]``: battery (a) with the actuator limits at each gain factor and with
    ``delay`` extra samples (none for ``delay = 0``)."""
    cases = [(f"gain x{g:g}", {"input_gain": g}) for g in gains]
    cases += [(f"+{delay} sample delay", {"delay_samples": delay})] if delay > 0 else []
    return [(label, battery.initial_error_jobs(world=w)) for label, w in cases]


def measured_robustness(battery, gains, delay, pool=None):
    """``{label: holds}`` of :func:`robustness_jobs`, run in parallel (in ``pool`` when given)."""
    if pool is None:
        with worker_pool() as own:
            return measured_robustness(battery, gains, delay, own)
    futs = [(label, [pool.submit(j) for j in jobs]) for label, jobs in robustness_jobs(battery, gains, delay)]
    return {label: battery.holds([f.result() for f in fs]) for label, fs in futs}


def world_batteries(nominal: Battery) -> list[Battery]:
    """A battery on every declared world but the nominal one (:func:`~designer.measured.worlds.declared_worlds`):
    the worlds on one plant share its compiled loop -- the nominal battery's, or one build of the
    ``[simulation]`` plant's."""
    loops = {"nominal": nominal.loop}
    out = []
    for world in declared_worlds(nominal.spec)[1:]:
        b = Battery(nominal.spec, nominal.model, nominal.ir, loop=loops.get(world.base), world=world)
        loops.setdefault(world.base, b.loop)
        out.append(b)
    return out


def battery_on(spec: Spec, name: str, model: Model | None = None, ir: StepIR | None = None, loop=None) -> Battery:
    """The battery of ``spec`` on its declared world ``name`` (``"nominal"``, ``"simulation"``,
    ``"uncertainty <i>"``: :func:`~designer.measured.worlds.declared_worlds`); ``loop``: that
    world's compiled loop when the caller has one (a world's loop serves every retune of the gains:
    each run takes its parameters).  A name the spec does not declare is a ``KeyError`` naming the
    ones it does."""
    worlds = {w.name: w for w in declared_worlds(spec)}
    if name not in worlds:
        raise KeyError(f"{name!r} is not a world of {spec.name} (one of {', '.join(worlds)})")
    return Battery(spec, model, ir, loop=loop, world=worlds[name])


def measure_design(battery: Battery, workers: int | None = None, others=()):
    """``(measured, points)``: the battery at the spec's [analysis] signals and the robustness
    points of its [requirements], on one pool of ``workers`` threads (default: one per core).
    ``others``: the batteries of the other declared worlds (:func:`world_batteries`), run
    unperturbed on the same pool; their measurements land in each one's :attr:`Battery.measured`."""
    spec = battery.spec
    freqs, amps = spec.analysis.test_signals()
    gains, delay = margin_points(battery, spec.requirements)
    with worker_pool(workers) as pool:
        gathers = [(b, b.submit(freqs, amps, pool)) for b in others]
        out = battery.run(freqs, amps, pool, also=lambda p: measured_robustness(battery, gains, delay, p))
        for b, gather in gathers:
            b.measured = gather()
        return out


class _SwitchInterval:
    """The interpreter's switch interval lowered while any measurement runs in the background:
    the workers take the GIL back after every C run and numpy step, and at the default 5 ms each
    such hand-over waits behind the caller's Python for up to 5 ms."""

    def __init__(self):
        self._lock = threading.Lock()
        self._active = 0
        self._saved = None

    def enter(self):
        with self._lock:
            if self._active == 0:
                self._saved = sys.getswitchinterval()
                sys.setswitchinterval(min(self._saved, SWITCH_INTERVAL))
            self._active += 1

    def leave(self):
        with self._lock:
            self._active -= 1
            if self._active == 0 and self._saved is not None:
                sys.setswitchinterval(self._saved)


_SWITCH = _SwitchInterval()


class Pending:
    """A measurement running in the background (:func:`start`): the battery is built (printed and
    compiled) and run in a thread of its own.

    :attr:`battery` is None when the loop could not be built (no C compiler, say); :attr:`why`
    then says why, and :meth:`result` returns ``(None, None)`` -- as it does, with the reason in
    :attr:`why`, when a run of the battery cannot be made (a run beyond
    :data:`~designer.measured.battery.MAX_RUN_SAMPLES`)."""

    def __init__(self, spec: Spec, model: Model | None = None, ir: StepIR | None = None):
        self.why = ""
        self._battery = None
        self._others = []
        self._built = threading.Event()
        self._done = False
        _SWITCH.enter()
        pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="battery")
        self._future = pool.submit(self._measure, spec, model, ir)
        pool.shutdown(wait=False)  # the thread ends with its one job

    def _measure(self, spec, model, ir):
        try:
            self._battery = Battery(spec, model, ir)
        except DesignerError as exc:  # the measured claims stay unproven; the reason is reported
            self.why = " ".join(str(exc).split())[:400]
            return None, None
        finally:
            self._built.set()
        # every core (worker_pool's default): the caller's proofs and python-control's import take
        # the first seconds, then it only waits for these runs -- a pool that left it a core idled
        # that core for the rest (the rig's ten-world check: 131 s with one run thread, 65 s with two)
        try:
            self._others = world_batteries(self._battery)
            return measure_design(self._battery, None, self._others)
        except (DesignerError, ArithmeticError, ValueError, MemoryError) as exc:
            # a run the battery cannot make (longer than its limit, say): every measured claim is
            # then unproven, with the reason -- never a traceback
            self.why = " ".join(str(exc).split())[:400] or type(exc).__name__
            return None, None

    @property
    def battery(self) -> Battery | None:
        """The design's :class:`~designer.measured.battery.Battery` (waits until it is built)."""
        self._built.wait()
        return self._battery

    def other_worlds(self) -> list[Battery]:
        """The batteries of the declared worlds but the nominal one, each with its
        :attr:`~designer.measured.battery.Battery.measured` (waits for the measurement)."""
        self.result()
        return list(self._others)

    def result(self):
        """``(measured, points)`` of :func:`measure_design` on the nominal world, waiting for it."""
        try:
            return self._future.result()
        finally:
            if not self._done:
                self._done = True
                _SWITCH.leave()


def start(spec: Spec, model: Model | None = None, ir: StepIR | None = None) -> Pending:
    """Build the design's battery and run :func:`measure_design`, both in the background."""
    return Pending(spec, model, ir)


#: the namespace of a spec's check results in the cache (:mod:`designer.util.cache`)
RESULTS_CACHE = "check_results"


def results_key(spec: Spec) -> str:
    """The key of ``spec``'s check results in the cache: the spec's bytes, and the C compiler and
    C library the measured battery is built with and runs on (its numbers are theirs; the cache
    adds the code and the dependencies to every key)."""
    return " ".join((spec.sha256, compiler_version(), "-".join(platform.libc_ver()), platform.machine()))
