"""What a measured run of e1 did: converged, decayed, cycled, stalled, grew, diverged or faulted.

e1 is the plant's position error x - x_d (:data:`designer.engine.PLANT_ERROR`), never the
controller's output.  The run is cut into :data:`N_WINDOWS` equal windows.  The amplitude is the envelope (max |e1|)
of the last window; growth is judged on the windows' RMS, which a bounded irregular oscillation
(quantisation, a chaotic cycle) moves far less than its envelope:

``converged``
    the last window's envelope is at most ``tolerance``;
``diverges``
    a value is not finite, or |e1| exceeds 1e6 times the initial error;
``faults``
    the controller faulted on at least one sample (it computed no u there: the step holds u and
    zeroes its other outputs), whatever the plant did -- a run the controller stopped acting in is
    never converged;
``growing``
    above tolerance and the RMS grew by more than 10 % in the last window and by more than 20 %
    over the last two (the battery re-runs such a run three times as long before it believes
    it, :func:`designer.measured.battery.sustained`);
``limit cycle``
    an oscillation (e1 crosses its straight-line trend at least four times in the last three
    windows) whose RMS changed by less than 10 % down in the last window: sustained, with
    amplitude and frequency;
``chattering``
    a limit cycle at a quarter of the sample rate or faster: the switching of a discontinuous
    law at fixed Ts (its real sliding band), not an oscillation of the loop's dynamics;
``stalled``
    no oscillation, and the RMS shrank by less than 3 % in the last window and by less than 5 %
    over the last three: e1 stays away from zero;
``decaying``
    otherwise: above tolerance but shrinking (a terminal surface converges sub-exponentially
    near e2 = 0, so a slow creep is no failure).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ..util.bounds import at_most

__all__ = ["Run", "classify", "N_WINDOWS", "SETTLED", "FAILED", "CHATTER"]

N_WINDOWS = 10
#: kinds of a run that holds (no sustained error above tolerance) / that fails outright
SETTLED = ("converged", "decaying")
#: bounded, but above tolerance: the sampled switching of a discontinuous law
CHATTER = ("chattering",)
FAILED = ("diverges", "growing", "faults")


@dataclass
class Run:
    """One measured run: its verdict and the numbers behind it."""

    kind: str
    amplitude: float  # envelope of |e1| over the last window
    growth: float  # RMS(last window) / RMS(window before)
    frequency_hz: float  # of e1 over the last three windows (0 when not oscillating)
    tolerance: float
    duration_s: float
    label: str = ""
    #: amplitude at the end of the longer re-run / at the end of the first run (None: no re-run)
    rerun_ratio: float | None = None
    #: samples on which the controller faulted, and the samples run
    faults: int = 0
    samples: int = 0

    def as_dict(self):
        """The run as JSON-ready values."""
        return asdict(self)

    def describe(self) -> str:
        """The verdict in words, with the numbers behind it; a bound is rounded outward
        (:func:`designer.util.bounds.at_most`), so the text never states one the run breaks."""
        if self.kind == "faults":
            return (f"FAULTS: the controller faulted on {self.faults} of {self.samples} samples (it computed no u "
                    f"there), plant |e1| {at_most(self.amplitude)} at the end")  # fmt: skip
        if self.kind == "converged":
            return f"converged, |e1| <= {at_most(self.amplitude)}"
        if self.kind == "decaying":
            if self.rerun_ratio is not None:
                return (f"still decaying, |e1| {self.amplitude:.2g} after {self.duration_s:g} s (x{self.rerun_ratio:.2g} "
                        "over the longer re-run)")  # fmt: skip
            return f"still decaying, |e1| {self.amplitude:.2g} (RMS x{self.growth:.2g} over the last window)"
        if self.kind == "diverges":
            return "diverges" + (f" (the controller faulted on {self.faults} of {self.samples} samples)" if self.faults
                                 else "")  # fmt: skip
        if self.kind == "growing":
            return f"growing, |e1| {self.amplitude:.2g} (RMS x{self.growth:.2g} per window)"
        if self.kind == "stalled":
            return f"stalled, |e1| stays at {self.amplitude:.2g}"
        if self.kind == "chattering":
            return f"chattering, amplitude {self.amplitude:.2g} at {self.frequency_hz:.2g} Hz (switching at the sample rate)"
        return f"limit cycle, amplitude {self.amplitude:.2g} at {self.frequency_hz:.2g} Hz"


def _trend(v):
    """The least-squares straight line through ``v`` against 0, 1, ..., n-1 (closed form: the
    sums of k and k^2 are known, so two passes over v instead of a Vandermonde solve)."""
    n = len(v)
    k = np.arange(n, dtype=float)
    k_mean = (n - 1) / 2.0
    slope = (float(np.dot(k, v)) - k_mean * float(np.sum(v))) / (n * (n * n - 1) / 12.0)
    return (float(np.mean(v)) - slope * k_mean) + slope * k


def classify(e1, ts: float, e0norm: float, tolerance: float, duration: float | None = None, label="",
             samples: int | None = None, faults: int = 0) -> Run:
    """The verdict on one run of e1, the plant's x - x_d (module docstring); ``tolerance`` is
    absolute.  ``samples``: the run asked for; a log shorter than that is a loop that stopped on a
    non-finite state or an |e1| beyond its abort bound -- it diverges.  ``faults``: the samples on
    which the controller faulted; any makes the run ``faults`` unless it diverged."""
    e1 = np.asarray(e1, dtype=float)
    duration = duration if duration is not None else len(e1) * ts
    n_run = len(e1) if samples is None else int(samples)
    stopped = samples is not None and len(e1) < samples
    if (stopped or len(e1) < N_WINDOWS * 4 or not np.all(np.isfinite(e1))
            or np.max(np.abs(e1)) > 1e6 * max(e0norm, tolerance)):
        return Run("diverges", float("inf"), float("inf"), 0.0, tolerance, duration, label, faults=int(faults),
                   samples=n_run)  # fmt: skip
    m = len(e1) - len(e1) % N_WINDOWS
    win = e1[len(e1) - m :].reshape(N_WINDOWS, -1)
    env = np.max(np.abs(win), axis=1)
    rms = np.sqrt(np.mean(win * win, axis=1))

    def ratio(a, b):
        return float(a / b) if b > 0 else (float("inf") if a > 0 else 1.0)

    last = float(env[-1])
    growth = ratio(rms[-1], rms[-2])
    trend = ratio(rms[-1], rms[-3])
    if faults:
        return Run("faults", last, growth, 0.0, tolerance, duration, label, faults=int(faults), samples=n_run)
    if last <= tolerance:  # no oscillation to measure: the common case, kept cheap
        return Run("converged", last, growth, 0.0, tolerance, duration, label, samples=n_run)
    # oscillation: crossings of the tail about its straight-line trend (a creep is no oscillation)
    tail = win[-3:].ravel()
    tail = tail - _trend(tail)
    crossings = int(np.count_nonzero(np.signbit(tail[1:]) != np.signbit(tail[:-1])))
    freq = crossings / (2.0 * len(tail) * ts)
    if growth > 1.1 and trend > 1.2:
        kind = "growing"
    elif crossings >= 4 and growth >= 0.9:
        kind = "chattering" if freq >= 0.25 / ts else "limit cycle"
    elif growth >= 0.97 and ratio(rms[-1], rms[-4]) >= 0.95:
        kind = "stalled"
    else:
        kind = "decaying"
    return Run(kind, last, growth, float(freq) if kind in ("limit cycle", "chattering", "growing") else 0.0, tolerance,
               duration, label, samples=n_run)
