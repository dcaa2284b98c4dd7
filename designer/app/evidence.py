"""The evidence of a design that was not generated, drawn for the report (``designer run`` on a
design a check refused).

When a check finds an error the engineer most needs the pictures: the loop is run again from each
``[check]`` initial error on the world the battery judged (regulation, w = 0, the generated step
and the actuator limits, exactly run (a) of the battery), and the plant's own state is drawn --
e1 = x - x_d over time and the phase portrait (e1, e2) -- so a limit cycle, a divergence or a
stall is seen, not only read.
"""

from __future__ import annotations

import math

import numpy as np

from ..checks.hints import hint
from ..measured import Battery
from ..util.figures import png, subplots

__all__ = ["EVIDENCE_CAPTION", "EVIDENCE_FIGURE", "MAX_EVIDENCE_SECONDS", "failure_section"]

EVIDENCE_FIGURE = "fig_failure_evidence.png"
EVIDENCE_CAPTION = (
    "The loop from each [check] initial error (regulation, w = 0, the generated step with the actuator "
    "limits: the battery's run (a)), drawn from the plant's state: left e1 = x - x_d over time, right the "
    "phase portrait (e1, e2) of the last half of each run, where the loop has settled or not. A closed orbit is a limit cycle; a curve leaving the frame diverges."
)
#: the longest run drawn (the battery's (a) duration, at most this)
MAX_EVIDENCE_SECONDS = 20.0


def _runs(battery: Battery, spec):
    """``[(label, t, e1, e2)]`` of run (a) from each initial error, on the battery's world."""
    cs = spec.check
    duration = min(cs.duration, MAX_EVIDENCE_SECONDS)
    n = battery.samples(duration, "evidence")
    out = []
    for e0 in cs.initial_errors:
        world = battery.initial_error_world(e0)
        log = battery._run(n, cols=("t", "x", "y", "xd", "xd_dot"), world=world)
        e1, e2 = log[:, 1] - log[:, 3], log[:, 2] - log[:, 4]
        keep = np.isfinite(e1) & np.isfinite(e2)
        out.append((f"e(0) = ({e0[0]:g}, {e0[1]:g})", log[keep, 0], e1[keep], e2[keep]))
    return out


def _figure(runs, x_unit: str | None):
    fig, (ax_t, ax_p) = subplots(1, 2, figsize=(10.5, 4.2))
    unit = f" [{x_unit}]" if x_unit else ""
    for label, t, e1, e2 in runs:
        ax_t.plot(t, e1, lw=0.8, label=label)
        # the steady part (the last half): where a cycle closes its orbit, at its own scale
        half = len(e1) // 2
        ax_p.plot(e1[half:], e2[half:], lw=0.6)
    ax_t.set_xlabel("time t [s]")
    ax_t.set_ylabel(f"e1 = x - x_d{unit}")
    ax_t.set_yscale("symlog", linthresh=max(1e-9, _small(runs)))
    ax_t.grid(True, alpha=0.3)
    ax_p.set_title("phase portrait, last half of each run", fontsize=9)
    ax_p.set_xlabel(f"e1{unit}")
    ax_p.set_ylabel("e2 = y - x_d'")
    ax_p.grid(True, alpha=0.3)
    # the legend beside the data, never on it
    ax_t.legend(loc="upper left", bbox_to_anchor=(0.0, -0.18), ncol=min(4, len(runs)), fontsize=8, frameon=False)
    fig.tight_layout()
    return fig


def _small(runs) -> float:
    """A linear threshold for the symlog axis: a tenth of the smallest steady amplitude drawn."""
    tails = [float(np.max(np.abs(e1[len(e1) // 2:]))) for _, _, e1, _ in runs if len(e1) > 1]
    tails = [a for a in tails if a > 0 and math.isfinite(a)]
    return 0.1 * min(tails) if tails else 1e-6


def failure_section(spec, build, out_dir) -> dict:
    """The report section of a design a check refused: why (each check in error with its hint)
    and the figure of :data:`EVIDENCE_FIGURE`, written into ``out_dir``.

    Returns
    -------
    dict
        A section for :func:`designer.app.report.write_report` (title, text, tables, dir, figures).
    """
    errors = [r for r in build.checks if r.severity == "error"]
    battery = build.battery or Battery(spec, build.model, build.ir)
    runs = _runs(battery, spec)
    units = getattr(spec, "units", None) or {}
    (out_dir / EVIDENCE_FIGURE).write_bytes(png(_figure(runs, units.get("x"))))
    rows = [[f"({r.id})", r.title, (r.message.split(":")[0] or r.message)[:60], hint(r.id) or ""] for r in errors]
    return {
        "title": "Not generated: why",
        "text": (f"{len(errors)} check(s) found an error, so no code was written. Each is listed with what to change; "
                 "`designer tune SPEC --out DIR` searches the gains under these same checks."),
        "tables": [{"caption": "the checks in error", "header": ["check", "title", "finding", "what to change"],
                    "rows": rows}],
        "dir": out_dir.name,
        "figures": [EVIDENCE_FIGURE],
    }
