"""docs/robustness.md's figures: a garbage sample with the run-time input check switched off, and
the time resolution of the rig's fixed-rate entry on a 64-bit sample counter."""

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
