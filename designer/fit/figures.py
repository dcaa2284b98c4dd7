"""The fit's figures: the log against the model (at the spec's values and fitted), and the residuals."""

from __future__ import annotations

import numpy as np

from ..util.figures import subplots

__all__ = ["CAPTIONS", "OVERLAY", "RESIDUALS", "TARGETS", "figure_jobs"]

OVERLAY = "fit_overlay.png"
RESIDUALS = "fit_residuals.png"
TARGETS = "fit_targets.png"
#: file -> what to look for, for the report
CAPTIONS = {
    OVERLAY: "The logged position against the model's replay at the spec's values and at the fitted ones: the fitted "
             "curve should lie on the log wherever the log is above its noise.",
    RESIDUALS: "The residual (model - log) over time and its histogram: a fit that explains the log leaves noise, a "
               "band without structure; a trend or a periodic pattern is model error the parameters cannot absorb.",
    TARGETS: "Each summary target's miss in its tolerances, at the spec's values and fitted: a fitted bar inside the "
             "green band meets its statement.",
}

#: points drawn at most per curve (the figures thin a long log evenly)
MAX_POINTS = 20_000


def _thin(n: int) -> slice:
    return slice(None, None, max(1, n // MAX_POINTS))


def _overlay(t, x, start, model, mode):
    def build():
        fig, ax = subplots(figsize=(8.0, 4.2))
        s = _thin(len(t))
        ax.plot(t[s], x[s], color="0.7", lw=2.6, label="log")  # wide and pale: the fitted curve shows on top of it
        ax.plot(t[s], start[s], color="tab:orange", lw=1.0, ls="--", label="model, spec's values")
        ax.plot(t[s], model[s], color="tab:blue", lw=1.0, label="model, fitted")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("x (m)")
        ax.set_title(f"Log and model ({mode} replay)", fontsize=10)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig

    return build


def _residuals(t, r):
    def build():
        fig, (a, b) = subplots(1, 2, figsize=(9.0, 3.8), gridspec_kw={"width_ratios": [3, 1]})
        s = _thin(len(t))
        a.plot(t[s], r[s], color="tab:blue", lw=0.6)
        a.axhline(0.0, color="0.3", lw=0.6)
        a.set_xlabel("t (s)")
        a.set_ylabel("model - log (m)")
        a.set_title(f"Residual: rms {float(np.sqrt(np.mean(r * r))):.3g} m", fontsize=10)
        a.grid(True, alpha=0.3)
        b.hist(r, bins=50, orientation="horizontal", color="tab:blue", alpha=0.7)
        b.set_xlabel("samples")
        b.grid(True, alpha=0.3)
        fig.tight_layout()
        return fig

    return build


def _targets(targets):
    def build():
        names = list(targets)
        fig, ax = subplots(figsize=(max(5.0, 1.5 + 1.2 * len(names)), 3.8))
        x = np.arange(len(names))
        for dx, key, label in ((-0.2, "start", "model, spec's values"), (0.2, "fitted", "model, fitted")):
            vals = [np.nan if targets[n][key] is None else (targets[n][key] - targets[n]["value"]) / targets[n]["tolerance"]
                    for n in names]  # fmt: skip
            ax.bar(x + dx, vals, width=0.4, label=label)
        ax.axhspan(-1.0, 1.0, color="tab:green", alpha=0.12, label="within the tolerance")
        ax.axhline(0.0, color="0.3", lw=0.6)
        ax.set_xticks(x)
        ax.set_xticklabels(names, rotation=20, ha="right", fontsize=8)
        ax.set_ylabel("(model - target) / tolerance")
        ax.set_title("Summary targets: the model against the statements", fontsize=10)
        ax.grid(True, axis="y", alpha=0.3)
        ax.legend(fontsize=8)
        fig.tight_layout()
        return fig

    return build


def figure_jobs(doc: dict) -> list:
    """``[(file name, builder)]`` of a fit document's figures (a fit to targets: the targets' chart)."""
    d = doc["_"]
    if d is None:
        return [(TARGETS, _targets(doc["targets"]))]
    return [(OVERLAY, _overlay(d["t"], d["x"], d["start"], d["model"], doc["replay"]["mode"])),
            (RESIDUALS, _residuals(d["t"], d["residuals"]))]  # fmt: skip
