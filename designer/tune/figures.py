"""``designer tune``'s figure: l2(e1) against TV(u)/s of every evaluation of every law, in the
scenario's own world -- each law's feasible points, its Pareto front (no other feasible point of
the law is better on both), its starting gains and the tuned result."""

from __future__ import annotations

import math

from ..laws import style
from ..util.figures import png, subplots

__all__ = ["CAPTIONS", "PARETO", "pareto_front", "pareto_png"]

PARETO = "fig_tune_pareto.png"
CAPTIONS = {
    PARETO: "designer tune: l2(e1) against TV(u)/s of every feasible candidate of every law in the scenario (dots), "
            "each law's Pareto front (line), its starting gains (open circle) and the tuned design (star); a law "
            "far to the right chatters, one high up tracks poorly whatever its gains",
}


def pareto_front(points):
    """The points ``(x, y)`` no other point beats on both (smaller is better), by increasing x."""
    front, best = [], math.inf
    for x, y in sorted(points):
        if y < best:
            front.append((x, y))
            best = y
    return front


def _positive(v):
    return v is not None and math.isfinite(v) and v > 0


def _on_log_axes(m: dict) -> bool:
    """Whether a history row or metrics ``m`` has a point on the log axes (positive TV(u)/s and l2(e1))."""
    return _positive(m["tv_u_per_s"]) and _positive(m["l2"])


def _draw_law(ax, key: str, doc: dict) -> bool:
    """One law's feasible points, Pareto front, starting gains and tuned design (or its legend entry
    alone); True if it drew a point."""
    drawn = False
    label, colour, _ = style(key)
    pts = [(h["tv_u_per_s"], h["l2"]) for h in doc["history"] if h["feasible"] and _on_log_axes(h)]
    if pts:
        drawn = True
        ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=6, color=colour, alpha=0.35, lw=0)
        front = pareto_front(pts)
        ax.plot([p[0] for p in front], [p[1] for p in front], "-", color=colour, lw=1.0)
    first = doc["history"][0] if doc["history"] else None
    if first is not None and _on_log_axes(first):
        drawn = True
        ax.scatter([first["tv_u_per_s"]], [first["l2"]], s=40, facecolors="none", edgecolors=colour, lw=1.2)
    m = doc.get("metrics")
    tag = f"{label}: {'tuned' if doc.get('feasible') else 'no feasible design'}"
    if doc.get("feasible") and m and _on_log_axes(m):
        ax.scatter([m["tv_u_per_s"]], [m["l2"]], s=120, marker="*", color=colour, edgecolors="black", lw=0.5,
                   label=tag)  # fmt: skip
    else:
        ax.scatter([], [], s=40, facecolors="none", edgecolors=colour, label=tag)
    return drawn


def pareto_png(laws: dict) -> bytes:
    """The figure (module docstring) of tune.json's ``laws``, as PNG bytes."""
    fig, ax = subplots(figsize=(7.5, 5.0))
    drawn = False
    for key, doc in laws.items():
        drawn = _draw_law(ax, key, doc) or drawn
    if drawn:  # a log axis needs a positive point (a loop that never moves u has TV(u) = 0)
        ax.set_xscale("log")
        ax.set_yscale("log")
    else:
        ax.text(0.5, 0.5, "no candidate with a positive l2(e1) and TV(u)", ha="center", va="center",
                transform=ax.transAxes)
    ax.set_xlabel("TV(u) per second (the scenario)")
    ax.set_ylabel("l2(e1) (the scenario)")
    ax.set_title("designer tune: every law's candidates, same budget, objective and constraints", fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    return png(fig)
