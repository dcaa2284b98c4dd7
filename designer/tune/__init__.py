"""``designer tune``: the gains of each law found by the tool, on the loop of the spec's own plant.

For every law asked for (the spec's own, or ``--law all``: every variant of the comparison), the
law's gains are searched within documented bounds (:mod:`.space`) to minimise one objective
(:mod:`.objective`, weighted by the spec's ``[tune]`` table) under the tool's own verdicts --
the same budget, objective and constraints for every law:

1. **search**: Optuna's TPE sampler proposes gains in fixed batches (:mod:`.search`); each
   candidate is screened cheaply in C on the workers (:mod:`.screen`: the scenario in the search
   worlds of :mod:`.plan`, and a short battery).  The first evaluation is the law's own gains.
2. **confirm**: the feasible candidates, best first, are written back into the spec's text
   (:func:`tuned_text`: the changed keys edited in place, comments kept, each annotated with what
   it measured) and run through the full ``designer check`` (:func:`designer.build.build`), until
   one passes: the result.  A law with none is reported infeasible with the constraint that
   binds, and no spec is written for it.
3. **held out**: the result and the starting gains are re-measured on worlds the search never
   saw (:func:`.plan.held_out_worlds`).

The candidates run on :class:`designer.sweep.backends.Session` -- in this process for one worker,
else on a Dask ``LocalCluster`` on 127.0.0.1 or an existing scheduler; one compiled library per
law and structure serves every candidate (the gains are run-time parameters).  One seed gives the
same gains at any number of workers.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from ..build import build
from ..engine import Loop
from ..errors import SpecError
from ..laws import LAWS, VARIANTS, style, variant_key
from ..model import nominal_world
from ..sim import variants
from ..sim.metrics import settling_band, transient_end
from ..spec import Spec, parse_spec
from ..spec.edit import edited_in_place
from ..sweep.backends import Session
from ..util.files import write_files
from ..util.numbers import number
from ..util.progress import Progress
from .figures import CAPTIONS, PARETO, pareto_png
from .objective import CONSTRAINTS, Objective
from .plan import held_out_worlds, screen_of, search_worlds
from .screen import Candidate, evaluate
from .search import BATCH, LawSearch
from .space import SENSING, Space, pq_of, space_of, with_pq

__all__ = [
    "CAPTIONS",
    "DEFAULT_BUDGET",
    "MAX_BUDGET",
    "MAX_CONFIRM",
    "PARETO",
    "TUNE_JSON",
    "TuneResult",
    "format_tune",
    "law_keys",
    "tune",
    "tuned_text",
]  # fmt: skip

DEFAULT_BUDGET = 100
MAX_BUDGET = 10_000
#: at most this many of the best screened candidates go through the full check, per law
MAX_CONFIRM = 5
TUNE_JSON = "tune.json"
PROTOCOL = ("every law tuned by designer tune with the same budget of evaluations, the same seed, the same objective "
            "(tune.json objective) and the same constraints (the screen's finite, band, actuator, battery and "
            "estimation, and the full designer check on the result)")


def law_keys(spec: Spec, law: str | None) -> list[str]:
    """The variant keys ``--law`` names: the spec's own law (None), ``"all"`` (every variant of the
    comparison, the spec's own first) or one key.

    Raises
    ------
    designer.errors.SpecError
        ``--law`` names no law of this spec's comparison.
    """
    main = variant_key(spec.law, spec.gains)
    known = [main] + [v.key for v in VARIANTS if v.key != main]
    if law is None:
        return [main]
    if law == "all":
        return known
    if law not in known:
        raise SpecError("--law", f"{law!r} is not a law of this spec's comparison (one of {', '.join(known)}, or all)")
    return [law]


class TuneResult:
    """What :func:`tune` found: the ``tune.json`` document, the tuned spec of each feasible law
    and its check results.

    Attributes
    ----------
    doc : dict
        ``tune.json``: ``seed``, ``budget``, ``objective``, ``laws`` (per law ``gains``,
        ``objective``, ``initial_objective``, ``initial_feasible``, ``metrics``, ``evaluations``,
        ``feasible_fraction``, ``history``, ``feasible``, ``binding``, ``held_out``), ``engine``.
    texts : dict
        ``{law: TOML text}`` of every law with a feasible design (``DIR/<law>.toml``).
    specs : dict
        ``{law: designer.spec.Spec}`` read from those texts.
    checks : dict
        ``{law: [CheckResult]}``: the full check of each tuned spec.
    """

    def __init__(self, doc: dict, texts: dict, specs: dict, checks: dict):
        self.doc, self.texts, self.specs, self.checks = doc, texts, specs, checks
        self._figure: bytes | None = None

    @property
    def figure(self) -> bytes:
        """The Pareto figure (:data:`PARETO`) as PNG bytes."""
        if self._figure is None:
            self._figure = pareto_png(self.doc["laws"])
        return self._figure

    @property
    def laws(self) -> list[str]:
        """The laws tuned, in order."""
        return list(self.doc["laws"])

    @property
    def feasible(self) -> list[str]:
        """The laws with a tuned design (a spec that passes ``designer check``)."""
        return [k for k, v in self.doc["laws"].items() if v["feasible"]]

    def gains(self, law: str) -> dict | None:
        """The tuned gains of ``law`` (None: no feasible design)."""
        return self.doc["laws"][law]["gains"]

    def files(self) -> dict:
        """``{file name: text or bytes}``: ``<law>.toml`` of each feasible law, the Pareto figure and
        ``tune.json``."""
        out = {f"{k}.toml": text for k, text in self.texts.items()}
        out[PARETO] = self.figure
        out[TUNE_JSON] = json.dumps(self.doc, indent=2, allow_nan=False, default=_jsonable) + "\n"
        return out

    def write(self, out_dir, extra: dict | None = None) -> Path:
        """:meth:`files` (and ``extra``) into ``out_dir``, all or nothing, ``tune.json`` last."""
        return write_files({**self.files(), **(extra or {})}, out_dir, last=TUNE_JSON,
                           remove=[f"{v.key}.toml" for v in VARIANTS if v.key not in self.texts])  # fmt: skip

    def __repr__(self):
        parts = [f"{k}: J {v['initial_objective']:.4g} -> {v['objective']:.4g}" if v["feasible"] else f"{k}: infeasible"
                 for k, v in self.doc["laws"].items()]  # fmt: skip
        return f"<TuneResult {self.doc['name']!r}, budget {self.doc['budget']}, seed {self.doc['seed']}: {'; '.join(parts)}>"


def _jsonable(v):
    if isinstance(v, (np.floating, np.integer)):
        return v.item()
    if isinstance(v, np.bool_):
        return bool(v)
    raise TypeError(type(v).__name__)


def _flat(table: dict, prefix=()) -> dict:
    out = {}
    for k, v in table.items():
        if isinstance(v, dict):
            out.update(_flat(v, prefix + (k,)))
        else:
            out[prefix + (k,)] = v
    return out


def _g(v) -> str:
    return number(v) if isinstance(v, float) else str(v)


def tuned_text(spec: Spec, vspec: Spec, space: Space, gains: dict, note: str, header: str) -> str:
    """``spec``'s text with the law of ``vspec`` at ``gains``: for the spec's own law the changed keys
    of its ``[controller]`` (:meth:`~designer.laws.Law.to_table`) edited in place, for another law
    the ``[controller]`` table replaced by that law's; every searched value annotated with
    ``note`` and the gain it replaced (:func:`designer.spec.edit.edited_in_place`)."""
    law = LAWS[vspec.law]
    law_gains = space.law_gains(gains)
    new = _flat(law.to_table(law_gains))
    searched = set(space.searched(gains))
    start = space.start
    notes = {("controller",) + p: f"{note}; was {_g(start.get(p[-1]))}" for p in new if p[-1] in searched}
    # the searched [differentiator] key (designer.tune.space.SENSING), edited in that table
    sensing = {("differentiator", k): v for k, v in space.sensing(gains).items()}
    notes.update({p: f"{note}; was {_g(start.get(SENSING + p[-1]))}" for p in sensing})
    if vspec.law == spec.law:
        old = _flat(LAWS[spec.law].to_table(spec.gains))
        values = {("controller",) + p: v for p, v in new.items() if old.get(p) != v or p[-1] in searched}
        return edited_in_place(spec.source, {**values, **sensing}, notes, header)
    table = {"law": vspec.law, **law.to_table(law_gains)}
    values = {("controller",) + p: v for p, v in new.items() if p[-1] in searched}
    return edited_in_place(spec.source, {**values, **sensing}, notes, header, replace={("controller",): table})


def _scales(spec: Spec, loop: Loop) -> tuple[float, float, float]:
    """``(band, E, U)`` of the objective from the spec's own design in its scenario."""
    n = loop.samples(spec.simulation.duration)
    log = loop.run(n, cols=("x", "xd", "u"))
    e1 = log[:, 0] - log[:, 1]
    band = settling_band(spec, e1, log[:, 1])
    error = max(abs(float(e1[0])), band)
    if spec.actuator is not None:
        command = max(abs(spec.actuator.u_min), abs(spec.actuator.u_max))
    else:
        finite = log[:, 2][np.isfinite(log[:, 2])]
        command = float(np.max(np.abs(finite))) if len(finite) else 0.0
        command = command if command > 0 else 1.0
    return band, error, command


def _structure_spec(vspec: Spec, structure: str) -> Spec:
    """``vspec`` at the surface exponents of ``structure`` (``"7/5"``; ``""``: as it is)."""
    if not structure:
        return vspec
    p, q = (int(v) for v in structure.split("/"))
    if pq_of(vspec.law, vspec.gains) == (p, q):
        return vspec
    return dataclasses.replace(vspec, gains=with_pq(vspec.law, vspec.gains, p, q))


def _describe_violation(name: str, value: float, best: dict, screen) -> str:
    """The words and numbers of one violated constraint of the candidate ``best`` (a history row)."""
    if name == "band":
        return (f"band: |e1| after {screen.transient_end:g} s reaches {(value + 1.0) * screen.band:.4g}, the settling "
                f"band is {screen.band:.4g}")  # fmt: skip
    if name == "actuator":
        return (f"actuator: u at a limit {value + screen.max_saturated_fraction:.2%} of the run, at most "
                f"{screen.max_saturated_fraction:.2%} allowed ([tune] max_saturated_fraction)")  # fmt: skip
    if name == "finite":
        return "finite: a run stopped (a non-finite state, or |e1| past the abort bound)"
    if name == "estimation":
        return (f"estimation: max |w - w_hat| / max |w| in the scenario's second half is "
                f"{value + screen.estimation_limit:.4g}, at most {screen.estimation_limit:g} allowed")  # fmt: skip
    return f"battery: {'; '.join(best['battery_failures'][:4])}"


def _binding(history: list, attempts: list, screen) -> dict:
    """Why a law has no feasible design: the constraint that binds, with the numbers."""
    if attempts:
        fails = "; ".join(f"trial {a['trial']}: {', '.join(a['errors'])}" for a in attempts)
        return {"constraint": "check", "counts": None,
                "text": f"the {len(attempts)} best screened candidates each fail designer check ({fails})"}
    counts = {c: sum(h["constraints"][c] > 0 for h in history) for c in CONSTRAINTS}

    def distance(h):
        cons = h["constraints"]
        return sum(v > 0 for v in cons.values()), sum(max(v, 0.0) for v in cons.values())

    best = min(history, key=distance)
    violated = [c for c in CONSTRAINTS if best["constraints"][c] > 0]
    binding = max(violated, key=lambda c: counts[c])
    text = "; ".join(_describe_violation(c, best["constraints"][c], best, screen) for c in violated)
    return {"constraint": binding, "counts": counts,
            "text": f"no candidate passes the screen; the closest (trial {best['trial']}) violates {text}"}  # fmt: skip


def _say(progress: bool, text: str) -> None:
    if progress:
        print(f"tune: {text}", file=sys.stderr, flush=True)


def tune(spec: Spec, law: str | None = None, budget: int = DEFAULT_BUDGET, seed: int | None = None,
         workers: int | None = None, scheduler: str | None = None, progress: bool = True,
         cluster: bool | None = None) -> TuneResult:
    """Tune the gains of ``law`` (module docstring).

    Parameters
    ----------
    spec : designer.spec.Spec
        With a ``[simulation]`` scenario; its ``[tune]`` table states the objective.
    law : str, optional
        A variant key of the comparison (``"fosm"``, ``"ntsm_ude_classical"``, ...), ``"all"``, or
        None for the spec's own law.
    budget : int
        Evaluations per law (the first is the law's own gains).
    seed : int, optional
        Of the sampler and of the uncertainty draws (default ``[simulation] seed``).
    workers, scheduler, cluster
        Where the candidates run (:class:`designer.sweep.backends.Session`).
    progress : bool
        Progress on stderr.

    Returns
    -------
    TuneResult

    Raises
    ------
    designer.errors.SpecError
        No ``[simulation]``, or a bad ``--law``, ``--budget`` or ``--workers`` (the key names it).
    """
    _check_arguments(spec, budget, workers)
    keys = law_keys(spec, law)
    seed = int(spec.simulation.seed if seed is None else seed)
    t_start = time.perf_counter()
    main = variant_key(spec.law, spec.gains)
    todo = {k: s for k, s in variants(spec, [k for k in keys if k != main] or False) if k in keys}
    spaces = {k: space_of(k, s, spec.tune.span) for k, s in todo.items()}
    loops = _compiled_loops(todo, spaces, len(keys), progress)
    objective, band = _objective(spec, main, spaces, loops)
    t_end = transient_end(spec)
    search_screen = screen_of(spec, objective, band, t_end, search_worlds(spec, seed))
    held_screen = screen_of(spec, objective, band, t_end, held_out_worlds(spec, seed), with_battery=False)
    searches = {k: LawSearch(spaces[k], budget, seed) for k in keys}
    bar = Progress(budget * len(keys), "tune") if progress else None
    with Session(workers, scheduler, cluster) as session:
        _say(progress, f"{session.backend}, {session.workers} worker(s); {budget} evaluations per law, batches of {BATCH}")
        session.ship(("screen",), search_screen)
        session.ship(("held",), held_screen)
        for key, lp in loops.items():
            session.ship(key, lp.portable())
        c_seconds, evaluations, search_seconds = _run_search(session, keys, searches, bar)
        confirmed, attempts = {}, {}
        for k in keys:
            confirmed[k], attempts[k] = _confirm(spec, todo[k], spaces[k], searches[k], seed, budget, progress)
        held = _held_out(session, keys, spaces, searches, confirmed, held_screen)
        backend, n_workers = session.backend, session.workers
    laws_doc, texts, specs, checks = {}, {}, {}, {}
    for k in keys:
        c = confirmed[k]
        laws_doc[k] = _law_doc(k, spaces[k], searches[k], c, attempts[k], held, search_screen, held_screen)
        if c:
            texts[k], specs[k], checks[k] = c["text"], c["spec"], c["checks"]
    doc = {
        "name": spec.name,
        "spec_sha256": spec.sha256,
        "seed": seed,
        "budget": budget,
        "objective": objective.as_dict(),
        "constraints": list(CONSTRAINTS) + ["check"],
        "protocol": PROTOCOL,
        "transient_end": t_end,
        "search_worlds": [w.label for w in search_screen.worlds],
        "held_out_worlds": [w.label for w in held_screen.worlds],
        "laws": laws_doc,
        "engine": _engine_doc(backend, n_workers, evaluations, search_seconds, c_seconds, t_start),
        "figures": [PARETO],
    }
    return TuneResult(doc, texts, specs, checks)


def _check_arguments(spec: Spec, budget, workers) -> None:
    """Refuse a spec without a scenario, and a bad ``--budget`` or ``--workers``."""
    if spec.simulation is None:
        raise SpecError("simulation", "designer tune measures every candidate on the [simulation] scenario; the spec "
                                      "has none")  # fmt: skip
    if isinstance(budget, bool) or not isinstance(budget, int) or not 1 <= budget <= MAX_BUDGET:
        raise SpecError("--budget", f"must be an integer from 1 to {MAX_BUDGET}, got {budget!r}")
    if workers is not None and workers < 1:
        raise SpecError("--workers", f"must be >= 1, got {workers}")


def _compiled_loops(todo: dict, spaces: dict, n_laws: int, progress: bool) -> dict:
    """``{("loop" | "battery", law, structure): Loop}`` of every law and structure searched, compiled."""
    loops = {}
    for k, s in todo.items():
        for st in spaces[k].structures():
            ss = _structure_spec(s, st)
            loops[("loop", k, st)] = Loop(ss, compile=False)
            loops[("battery", k, st)] = Loop(nominal_world(ss), compile=False)
    _say(progress, f"compiling {len(loops)} loops ({n_laws} laws)")
    with ThreadPoolExecutor(max_workers=2) as pool:  # the compilers run in parallel
        list(pool.map(Loop.compile, loops.values()))
    return loops


def _objective(spec: Spec, main: str, spaces: dict, loops: dict) -> tuple[Objective, float]:
    """``(objective, band)``, scaled by the spec's own design (its compiled loop when it is tuned too)."""
    main_loop = loops.get(("loop", main, spaces[main].structure(spaces[main].start))) if main in spaces else None
    band, error, command = _scales(spec, main_loop if main_loop is not None else Loop(spec))
    return Objective(dict(spec.tune.weights), error, band, command, float(spec.simulation.duration)), band


def _run_search(session, keys: list, searches: dict, bar) -> tuple[float, int, float]:
    """``(C seconds, evaluations, wall seconds)`` of the search: every law's batches until each budget is spent."""
    t0 = time.perf_counter()
    c_seconds, evaluations = 0.0, 0
    while any(s.remaining for s in searches.values()):
        batch = [(k, cand) for k in keys for _, cand in searches[k].ask()]
        tasks = [((("loop", k, c.structure), ("battery", k, c.structure), ("screen",)), c) for k, c in batch]
        for (k, _), res in zip(batch, session.map(evaluate, tasks, bar)):
            searches[k].tell(res)
            c_seconds += res["c_seconds"]
            evaluations += 1
    return c_seconds, evaluations, time.perf_counter() - t0


def _held_out(session, keys: list, spaces: dict, searches: dict, confirmed: dict, held_screen) -> dict:
    """``{(law, "initial" | "tuned"): result}`` on the held-out worlds (empty: there are none)."""
    held_tasks, held_index = [], []
    for k in keys:
        s = searches[k]
        first = s.results()[0]
        picks = [("initial", first[0])] + ([("tuned", confirmed[k]["gains"])] if confirmed[k] else [])
        for what, gains in picks:
            st = spaces[k].structure(gains)
            cand = dataclasses.replace(_candidate(spaces[k], gains), trial=-1)
            held_tasks.append(((("loop", k, st), ("battery", k, st), ("held",)), cand))
            held_index.append((k, what))
    return dict(zip(held_index, session.map(evaluate, held_tasks))) if held_screen.worlds else {}


def _law_doc(k: str, space: Space, search: LawSearch, c: dict | None, attempts: list, held: dict, search_screen,
             held_screen) -> dict:
    """One law's entry of ``tune.json``'s ``laws`` (``c``: its confirmed design, None if infeasible)."""
    hist = search.history
    initial = search.results()[0][1]
    return {
        "label": style(k)[0],
        "law": space.law,
        "feasible": c is not None,
        "gains": space.searched(c["gains"]) if c else None,
        "objective": c["result"]["objective"] if c else None,
        "initial_gains": space.searched(space.start),
        "initial_objective": initial["objective"],
        "initial_feasible": initial["feasible"],
        "metrics": c["result"]["worlds"][0] if c else None,
        "initial_metrics": initial["worlds"][0],
        "evaluations": len(hist),
        "feasible_fraction": sum(h["feasible"] for h in hist) / len(hist) if hist else 0.0,
        "trial": c["trial"] if c else None,
        "checks_run": attempts,
        "binding": None if c else _binding(hist, attempts, search_screen),
        "space": {a.name: a.as_dict() for a in space.axes}
        | ({"p/q": [f"{p}/{q}" for p, q in space.pq]} if space.pq else {}),
        "held_out": _held_doc(held, k, held_screen),
        "spec": f"{k}.toml" if c else None,
        "history": hist,
    }


def _engine_doc(backend, n_workers: int, evaluations: int, search_seconds: float, c_seconds: float,
                t_start: float) -> dict:
    """``tune.json``'s ``engine``: where the candidates ran and how fast (``seconds`` since ``t_start``)."""
    return {
        "backend": backend, "workers": n_workers, "evaluations": evaluations, "batch": BATCH,
        "search_seconds": search_seconds, "seconds": time.perf_counter() - t_start,
        "evaluations_per_s": evaluations / search_seconds if search_seconds > 0 else None,
        "c_fraction": c_seconds / (search_seconds * n_workers) if search_seconds > 0 else None,
    }


def _candidate(space: Space, gains: dict) -> Candidate:
    """The candidate that runs ``gains`` of ``space``'s law."""
    return Candidate(space.variant, space.structure(gains), 0, space.runtime(gains))


def _held_doc(held: dict, key: str, screen) -> dict | None:
    """The held-out figures of ``key``: the objective and the verdicts of the tuned design and of
    the starting gains on the worlds the search never saw."""
    if not held:
        return None
    out = {"worlds": [w.label for w in screen.worlds]}
    for what in ("initial", "tuned"):
        r = held.get((key, what))
        if r is None:
            continue
        c = r["constraints"]
        out[what] = {"objective": r["objective"],
                     "feasible": all(c[n] <= 0 for n in ("finite", "band", "actuator", "estimation")),
                     "worst_max_abs_e1_steady": max(w["max_abs_e1_steady"] for w in r["worlds"]),
                     "worst_l2": max(w["l2"] for w in r["worlds"])}  # fmt: skip
    return out


def _confirm(spec, vspec, space, search, seed, budget, progress):
    """``(result or None, attempts)``: the full check on the screen-feasible candidates, best first,
    until one passes (at most :data:`MAX_CONFIRM`)."""
    results = search.results()
    initial = results[0][1]
    ranked = sorted(((r["objective"], t, g, r) for t, (g, r) in results.items() if r["feasible"]), key=lambda x: x[:2])
    attempts = []
    for objective, trial, gains, res in ranked[:MAX_CONFIRM]:
        m = res["worlds"][0]
        note = (f"designer tune (seed {seed}, {budget} evaluations): J {objective:.4g} (at the starting gains "
                f"{initial['objective']:.4g}), l2(e1) {m['l2']:.4g}, TV(u)/s {m['tv_u_per_s']:.4g}, max|u| "
                f"{m['max_abs_u']:.4g}")  # fmt: skip
        header = (f"designer tune: {space.variant}'s gains tuned from {spec.origin or spec.name} (sha256 "
                  f"{spec.sha256[:16]}), seed {seed}, budget {budget}, trial {trial}; the lines not annotated are "
                  "as written")  # fmt: skip
        text = tuned_text(spec, vspec, space, gains, note, header)
        tuned = parse_spec(text.encode("utf-8"), origin=f"{space.variant}.toml (designer tune)")
        b = build(tuned)
        errors = [r.id for r in b.checks if r.severity == "error"]
        _say(progress, f"{space.variant}: designer check of trial {trial} (J {objective:.4g}): "
                       f"{'pass' if b.ok else 'error in ' + ', '.join(errors)}")  # fmt: skip
        attempts.append({"trial": trial, "objective": objective, "ok": b.ok, "errors": errors})
        if b.ok:
            return {"trial": trial, "gains": gains, "result": res, "text": text, "spec": tuned, "checks": b.checks}, attempts
    if not ranked:
        _say(progress, f"{space.variant}: no candidate passes the screen")
    return None, attempts


def _f(x, spec=".4g") -> str:
    return number(x, spec)


def format_tune(doc: dict) -> str:
    """The table ``designer tune`` prints: each law's objective before and after, its gains, its
    scenario metrics and the held-out figure."""
    eng = doc["engine"]
    weights = " + ".join(f"{w:g} {k}" for k, w in doc["objective"]["weights"].items() if w)
    head = (f"  {'law':<24} {'J start':>9} {'J tuned':>9} {'J held-out':>10} {'l2(e1)':>9} {'TV(u)/s':>9} "
            f"{'max|u|':>8} {'sat':>6} {'feasible':>9}  gains")
    lines = [f"{doc['name']}: designer tune, budget {doc['budget']} per law, seed {doc['seed']}; J = {weights}", head]
    for v in doc["laws"].values():
        m = v["metrics"] or {}
        held = ((v.get("held_out") or {}).get("tuned") or {}).get("objective")
        if v["feasible"]:
            gains = ", ".join(f"{n} = {_g(x)}" for n, x in v["gains"].items())
        else:
            gains = f"infeasible: {v['binding']['text']}"
        lines.append(f"  {v['label']:<24} {_f(v['initial_objective']):>9} {_f(v['objective']):>9} {_f(held):>10} "
                     f"{_f(m.get('l2')):>9} {_f(m.get('tv_u_per_s')):>9} {_f(m.get('max_abs_u')):>8} "
                     f"{_f(m.get('saturated_fraction'), '.1%'):>6} {_f(v['feasible_fraction'], '.0%'):>9}  {gains}")  # fmt: skip
    lines.append(f"engine: {eng['backend']}, {eng['workers']} worker(s), {eng['evaluations']} evaluations in "
                 f"{eng['search_seconds']:.1f} s = {_f(eng['evaluations_per_s'], '.3g')}/s, "
                 f"{_f(eng['c_fraction'], '.0%')} of the workers' time in C; {eng['seconds']:.1f} s in all")  # fmt: skip
    return "\n".join(lines)
