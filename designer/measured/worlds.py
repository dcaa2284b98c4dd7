"""The worlds a spec declares, on which the measured battery runs.

A verdict is about a world: the plant, its integration, its sensing path and its parameters.
The spec declares

``nominal``
    the nominal plant of ``[plant]``, forward Euler at Ts (:func:`designer.model.nominal_world`):
    the design model itself -- always, and the only world where (m)'s perturbations are applied;
``simulation``
    the ``[simulation]`` plant when it differs from the nominal one (the rig's pneumatic model, or
    a ``[simulation.plant]`` with other f, g or parameters), with its own solver, substeps and
    sensing path (:class:`designer.engine.Loop` of the spec itself);
``uncertainty <i>``
    the ``[uncertainty]`` ranges: every corner of their box (each entry at either end of its
    :meth:`~designer.spec.uncertainty.Distribution.support`) when there are at most
    :data:`MAX_CORNERS`, else -- or when ``[check] uncertainty_worlds = N`` says so -- N
    Latin-hypercube quantile draws (each entry's range cut into N strata of equal probability,
    one draw at the middle of each, the strata paired by a permutation seeded by ``[simulation]
    seed``).  They set the world's parameters on the ``simulation`` world when there is one, else
    on the nominal world.

A check passes only when it holds in every world; its result names the worst
(:func:`designer.checks.measured.combine_worlds`).
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from ..spec import Spec

__all__ = ["World", "NOMINAL", "declared_worlds", "simulation_differs", "uncertainty_values", "MAX_CORNERS"]

#: the corners of [uncertainty] are run when there are at most this many; beyond, as many
#: Latin-hypercube quantile draws (the battery's cost stays bounded for any number of entries)
MAX_CORNERS = 8


@dataclass(frozen=True)
class World:
    """One declared world: its name, the loop it runs on (``base``: ``"nominal"`` or
    ``"simulation"``), the world parameters it sets (``values``: world name -> value) and what it
    is, in words."""

    name: str
    base: str = "nominal"
    values: dict = field(default_factory=dict)
    description: str = "the nominal plant of [plant], forward Euler at Ts"

    def as_dict(self) -> dict:
        """The world as JSON-ready values."""
        return {"name": self.name, "base": self.base, "values": dict(self.values), "description": self.description}


NOMINAL = World("nominal")


def simulation_differs(spec: Spec) -> bool:
    """The ``[simulation]`` plant is another plant than the nominal one: the rig's model, or other
    f, g or parameter values (the solver and the noise alone do not make another plant: the
    battery's stability runs are noiseless, and the solver converges to the same plant)."""
    sim = spec.simulation
    if sim is None:
        return False
    if sim.plant_model != "nominal":
        return True
    p, q = sim.plant, spec.plant
    return (p.f_text, p.g_text, dict(p.params)) != (q.f_text, q.g_text, dict(q.params))


def uncertainty_values(spec: Spec) -> tuple[list[dict], str]:
    """``(worlds, how)``: the world parameters of each [uncertainty] world (module docstring) and
    how they were chosen, in words; ``([], "")`` without ``[uncertainty]``."""
    entries = spec.uncertainty.entries
    if not entries:
        return [], ""
    asked = spec.check.uncertainty_worlds
    corners = 2 ** len(entries)
    if asked == "corners" or (asked is None and corners <= MAX_CORNERS):
        out = [{e.world: e.law.quantile(e.nominal, float(p)) for e, p in zip(entries, ends)}
               for ends in itertools.product((0, 1), repeat=len(entries))]  # fmt: skip
        return _distinct(out), f"the {corners} corners of [uncertainty]"
    n = int(asked) if asked is not None else MAX_CORNERS
    seed = spec.simulation.seed if spec.simulation is not None else 1
    strata = [np.random.default_rng([int(seed), j]).permutation(n) for j in range(len(entries))]
    out = [{e.world: e.law.quantile(e.nominal, (perm[i] + 0.5) / n) for e, perm in zip(entries, strata)}
           for i in range(n)]  # fmt: skip
    why = ("[check] uncertainty_worlds" if asked is not None
           else f"{corners} corners are more than {MAX_CORNERS}")  # fmt: skip
    return _distinct(out), f"{n} Latin-hypercube quantile draws of [uncertainty] ({why})"


def _distinct(worlds: list[dict]) -> list[dict]:
    """``worlds`` without repeats (a range of zero width has one corner), in order."""
    seen, out = set(), []
    for w in worlds:
        key = tuple(sorted(w.items()))
        if key not in seen:
            seen.add(key)
            out.append(w)
    return out


def declared_worlds(spec: Spec) -> list[World]:
    """Every world the spec declares (module docstring), the nominal one first."""
    worlds = [NOMINAL]
    base = "nominal"
    if simulation_differs(spec):
        sim = spec.simulation
        what = "the rig's pneumatic model" if sim.plant_model == "pneumatic" else "the [simulation] plant"
        sensing = " and its sensing path" if spec.io is not None else ""
        worlds.append(World("simulation", "simulation", {},
                            f"{what}, {sim.plant_solver} x {sim.plant_substeps} per sample{sensing}"))  # fmt: skip
        base = "simulation"
    values, how = uncertainty_values(spec)
    names = {e.world: e.name for e in spec.uncertainty.entries}
    for i, v in enumerate(values, 1):
        text = ", ".join(f"{names[k]} = {x:.4g}" for k, x in v.items())
        worlds.append(World(f"uncertainty {i}", base, v, f"{how}, #{i} on the {base} world: {text}"))
    return worlds
