"""The getting-started page's two designs (msd.toml and joint.toml, the full specs on the page)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

import designer

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "getting-started.md"


def spec_text(name: str) -> str:
    """The full spec the page gives as ```` ```toml title="NAME" ````."""
    m = re.search(rf'```toml title="{re.escape(name)}"\n(.*?)^```', PAGE.read_text(encoding="utf-8"), re.DOTALL | re.MULTILINE)
    return m[1]


def _scenario(design) -> dict:
    return design.simulate().metrics["ntsm_ude"]


def msd() -> dict:
    """msd.toml: its scenario, the same with T = 0.01, a 200-draw sweep, the filter's bandwidth and the
    checks at a sample time beyond Euler's bound."""
    d = designer.load(spec_text("msd.toml"))
    sweep = d.sweep(200)["laws"]["ntsm_ude"]
    analysis = d.analyze(measure=False)
    bandwidth = analysis["bandwidth_rad_s"]
    return {
        "scenario": _scenario(d),
        "T_0.01": _scenario(d.with_params(T=0.01)),
        "sweep_200": {"stable_fraction": sweep["stable_fraction"], "l2_p95": sweep["l2"]["p95"]},
        "bandwidth_rad_s": bandwidth,
        "bandwidth_times_T": bandwidth * d.spec.gains["T"],
        "sample_time_0.02": _beyond_euler(),
    }


def _beyond_euler() -> dict:
    """msd.toml with ``sample_time = 0.02`` (beyond Euler's bound): check (k)'s bound and the checks that fail."""
    d = designer.load(re.sub(r"(?m)^sample_time = .*$", "sample_time = 0.02", spec_text("msd.toml")))
    results = d.check()
    errors = [r.id for r in results if r.severity == "error"]
    return {"euler_max_Ts_filter": results["k"].data["euler_max_Ts_filter"], "errors": errors}


def _steps(reference: str) -> list[tuple[float, float]]:
    return [(float(t0), float(a)) for a, t0 in re.findall(r"([\d.]+)\*step\(t - ([\d.]+)\)", reference)]


def joint() -> dict:
    """joint.toml: each set-point step's settling, max |u|, the estimate's error after each step,
    on the true link and on the nominal model; (est) with the run cut to 6 s."""
    text = spec_text("joint.toml")
    d = designer.load(text)
    run = d.simulate()["ntsm_ude"]
    t, e1, werr = run.t, run["x"] - run["xd"], np.abs(run["w"] - run["w_hat"])
    band = run.metrics["settling_band"]
    steps = _steps(re.search(r'reference = "([^"]+)"', text)[1])
    ends = [s[0] for s in steps[1:]] + [t[-1] + 1]
    per_step = []
    for (t0, size), t1 in zip(steps, ends):
        window = (t >= t0) & (t < t1)
        outside = np.nonzero(window & (np.abs(e1) > band))[0]
        settled = (t[outside[-1] + 1] - t0) if outside.size else 0.0
        peak = int(np.argmax(np.where(window, werr, -1)))
        above = np.nonzero(window & (werr >= 1.0))[0]
        overshoot = float(np.max(np.where(window, e1 * np.sign(size), 0.0)))
        per_step.append({"t0": t0, "size": size, "overshoot_mrad": max(overshoot, 0.0) * 1e3, "settles_after_s": settled, "max_abs_w_error": werr[peak],
                         "w_error_below_1_after_s": t[above[-1] + 1] - t[peak]})
    nominal_text = re.sub(r"\[simulation\.plant\.params\].*?(?=\n\[|\Z)", "", text, flags=re.DOTALL)
    nominal = designer.load(nominal_text).simulate()["ntsm_ude"]
    nt, nwerr = nominal.t, np.abs(nominal["w"] - nominal["w_hat"])
    est6 = designer.load(text.replace("duration = 8.0", "duration = 6.0")).check()["est"]
    est8 = d.check()["est"]
    params, true = d.spec.plant.params, d.spec.simulation.plant.params
    return {
        "metrics": run.metrics,
        "steps": per_step,
        "nominal_w_error_after_last_step": float(nwerr[nt >= steps[-1][0]].max()),
        "est_duration_6": {"severity": est6.severity, "data": est6.data},
        "est": {"severity": est8.severity, "data": est8.data},
        "J_true_over_nominal_percent": (true["J"] / params["J"] - 1) * 100,
    }


MEASUREMENTS = {"getting_started_msd": msd, "getting_started_joint": joint}


def _designer(*args, cwd) -> tuple[int, list[str]]:
    """A ``designer`` command as the reader types it: its exit code and its output lines."""
    res = subprocess.run([sys.executable, "-m", "designer", *args], cwd=cwd, capture_output=True, text=True, timeout=600, check=False,
                         env=dict(os.environ, COLUMNS="100"))  # fmt: skip
    return res.returncode, (res.stdout + res.stderr).splitlines()


def transcripts() -> dict:
    """What the page shows the reader's terminal print: ``check`` and ``verify`` of msd.toml,
    what fails at T = 0.01, the errors of rho = 2, k = 0.5."""
    with tempfile.TemporaryDirectory() as tmp:
        spec = spec_text("msd.toml")
        Path(tmp, "msd.toml").write_text(spec, encoding="utf-8")
        _, check = _designer("check", "msd.toml", cwd=tmp)
        _designer("generate", "msd.toml", "--out", "out/msd", cwd=tmp)
        _, verify = _designer("verify", "out/msd", cwd=tmp)
        Path(tmp, "msd.toml").write_text(re.sub(r"(?m)^T = 0\.02", "T = 0.01", spec), encoding="utf-8")
        _, t001 = _designer("check", "msd.toml", cwd=tmp)
        Path(tmp, "msd.toml").write_text(re.sub(r"(?m)^k = 2\.0", "k = 0.5", re.sub(r"(?m)^rho = 150\.0", "rho = 2.0", spec)),
                                         encoding="utf-8")  # fmt: skip
        code, cycling = _designer("check", "msd.toml", cwd=tmp)
    return {
        "check": check,
        "verify": [line for line in verify if line.startswith(("PASS", "FAIL"))],
        "T_0.01_findings": [line for line in t001 if line.lstrip().startswith(("warning", "error"))],
        "cycling_errors": [line for line in cycling if line.lstrip().startswith("error") or line.startswith("designer:")],
        "cycling_exit": code,
    }


def _fenced(lines, command=None, indent="") -> str:
    body = ([f"$ {command}"] if command else []) + list(lines)
    return "\n".join([f"{indent}```text", *(f"{indent}{line}".rstrip() for line in body), f"{indent}```"])


#: the page's transcripts, each a block of tools/docs_numbers.py rendered from getting_started_transcripts.json
RENDER = {
    "getting_started_check": ("getting_started_transcripts", lambda doc: _fenced(doc["check"], "designer check msd.toml")),
    "getting_started_verify": ("getting_started_transcripts", lambda doc: _fenced(doc["verify"])),
    "getting_started_T_001": ("getting_started_transcripts", lambda doc: _fenced(doc["T_0.01_findings"])),
    "getting_started_cycling": ("getting_started_transcripts", lambda doc: _fenced(doc["cycling_errors"], indent="    ")),
}
MEASUREMENTS["getting_started_transcripts"] = transcripts
