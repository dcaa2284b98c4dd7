"""``designer claims examples/paper_sim.toml --json``: the verdicts and the numbers of their
evidence, as docs/paper.md cites them.

The tool's document is stored whole (``claims``); its evidence is text, so the figures the page
quotes are read out of it here into named fields (a changed wording fails the measurement, it
never yields a wrong number).
"""

from __future__ import annotations

import re
from pathlib import Path

import designer

ROOT = Path(__file__).resolve().parents[2]
PAPER_SIM = ROOT / "examples" / "paper_sim.toml"

NUM = r"(-?\d+(?:\.\d+)?(?:e[-+]?\d+)?|inf|n/a)"


def _num(text: str) -> float | None:
    return None if text == "n/a" else float(text)


def _match(pattern: str, text: str) -> re.Match:
    m = re.search(pattern, text)
    if m is None:
        raise ValueError(f"the evidence no longer reads as expected: {pattern!r} not in {text!r}")
    return m


def _eq22(ev: str) -> list[dict]:
    rows = re.findall(rf"w = {NUM} rad/s: \|E\(jw\)\| = {NUM}, measured \|w - w_hat\|/A = {NUM} \(x{NUM}", ev)
    if not rows:
        raise ValueError(f"eq22's evidence no longer reads as expected: {ev!r}")
    return [{"omega": _num(w), "linear": _num(e), "measured": _num(m), "ratio": _num(r)} for w, e, m, r in rows]


def _ranking(ev: str) -> dict:
    body = _match(r"ranking (.*?); protocol", ev)[1]
    return {k: _num(v) for k, v in re.findall(rf"(\w+) {NUM}", body)}


def _filter(ev: str) -> dict:
    m = _match(rf"error {NUM}: \(24\) T = {NUM}, k = {NUM}: u_n peak {NUM}.*?\(21\) T = {NUM}: u_n peak {NUM}.*?"
               rf"difference {NUM} against the resolution {NUM}", ev)  # fmt: skip
    error, t24, k24, p24, t21, p21, diff, res = (_num(x) for x in m.groups())
    return {"error": error, "T_24": t24, "k_24": k24, "peak_24": p24, "T_21": t21, "peak_21": p21,
            "difference": diff, "resolution": res,
            # how much smaller (24)'s u_n peak is than (21)'s, as a fraction of (21)'s (the
            # difference, printed to more digits than the peaks, with the peaks' sign)
            "advantage_24": (diff if p24 <= p21 else -diff) / p21}  # fmt: skip


def _trade(ev: str, name: str) -> dict:
    m = _match(rf"at {name} = {NUM} / {NUM} / {NUM}", ev)
    out = {name: [_num(x) for x in m.groups()]}
    out["error"] = [_num(x) for x in _match(rf"estimation error {NUM} / {NUM} / {NUM}", ev).groups()]
    out["peak"] = [_num(x) for x in _match(rf"u_n peak {NUM} / {NUM} / {NUM}", ev).groups()]
    return out


def _estimator_off(ev: str) -> dict:
    m = _match(rf"e1 RMS {NUM} with the estimator, {NUM} without \(x{NUM}\)", ev)
    on, off, ratio = (_num(x) for x in m.groups())
    return {"rms_on": on, "rms_off": off, "ratio": ratio}


def paper_sim() -> dict:
    """``designer claims examples/paper_sim.toml --json``: every verdict and the figures of its evidence."""
    doc = designer.load(PAPER_SIM).claims()
    by_id = {c["id"]: c for c in doc["claims"]}
    ev = {k: c["evidence"] for k, c in by_id.items()}
    out = {
        "claims": doc,
        "verdicts": {k: c["verdict"] for k, c in by_id.items()},
        "eq22": _eq22(ev["eq22"]),
        "l2": _ranking(ev["l2_best"]),
        "max_abs_u": _ranking(ev["low_amplitude_u"]),
        "tv_u_per_s": _ranking(ev["smooth_u"]),
        "T_tradeoff": _trade(ev["T_tradeoff"], "T"),
        "k_tradeoff": _trade(ev["k_tradeoff"], "k"),
        "filter24_vs_21": _filter(ev["filter24_vs_21"]),
        "estimator_off_error": _estimator_off(ev["estimator_off_error"]),
    }
    out["eq22_worst_ratio"] = max(r["ratio"] for r in out["eq22"])
    return out


MEASUREMENTS = {"claims_paper_sim": paper_sim}
