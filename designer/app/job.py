"""``designer run [SPEC]``: the main job, check -> generate -> verify -> simulate -> report."""

from __future__ import annotations

import sys
import textwrap
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ..analysis import analyze, applies_to
from ..analysis.plots import start_plots
from ..build import build
from ..checks import format_results
from ..laws import style
from ..sim import simulate
from ..spec import load_spec
from ..studies import switch_off
from ..studies.claims import claims as judge
from ..studies.claims import claims_without_comparison
from ..studies.sensing import sensing_section
from ..sweep import format_sweep, sweep, write_sweep
from ..util.files import staged_directory
from ..util.numbers import number
from ..util.terminal import WIDTH, echo, wrapped
from .evidence import failure_section
from .generate import generate
from .report import verdict, write_report

__all__ = ["LINEAR_NOTE", "RUN_SWEEP_SAMPLES", "SWEEP_NOTE", "run", "summary_table"]

#: Monte Carlo draws of the sweep section of ``designer run`` (``designer sweep`` runs any number)
RUN_SWEEP_SAMPLES = 16
#: what the report says above that section
SWEEP_NOTE = (
    "Each draw is the [simulation] scenario, the estimator on throughout, with the generated controller at its "
    "nominal gains against a plant drawn from [uncertainty]; stable = finite, no fault, |e1| settled in the band. "
    "A small sample: `designer sweep SPEC --samples N [--compare all] [--grid ...]` runs thousands on Dask."
)

#: what the report says above the linear analysis of ``designer run``
LINEAR_NOTE = (
    "These are the figures of the loop linearised at one operating point: orientation, not verdicts "
    "(on the paper example they differ from the measured loop by factors of 2 to 24). The verdicts "
    "measured on the nonlinear sampled loop are the checks above with status 'measured' -- (l.sim), "
    "(est), (m), (df) -- and the claims; `designer analyze SPEC --out DIR` adds the measured margins "
    "(by bisection) and the measured (T, k) map. "
)


def _gains_text(table: dict, prefix: str = "") -> str:
    """A law's gains table as the summary prints it (``rho = 150, filter.T = 0.02``)."""
    parts = []
    for k, v in table.items():
        if isinstance(v, dict):
            parts.append(_gains_text(v, f"{prefix}{k}."))
        else:
            parts.append(f"{prefix}{k} = {v:.4g}" if isinstance(v, float) else f"{prefix}{k} = {v}")
    return ", ".join(p for p in parts if p)


def summary_table(sim) -> str:
    """The per-law metrics of a simulation as text at most 100 columns wide: the tracking table
    (l2(e1) split at transient_end and, for NTSM+UDE, the l2 its surface imposes; the settling
    time), the effort table (whether the actuator limited u -- ``sat``: the share of the run --
    and the estimate's error in the steady state, labelled so: not its peak), and each law's gains."""
    rows = []
    for key, m in sim["laws"].items():
        st = f"{m['settling_time']:.3g}" if m["settling_time"] is not None else "never"
        if m.get("diverged_at_sample") is not None:  # the loop stopped: its other figures cover the samples before
            st = f"diverged@{m['diverged_at_sample']}"
        rows.append((style(key)[0], m, st))
    track = [f"  {'law':<24} {'l2(e1)':>10} {'l2 trans':>10} {'l2 steady':>10} {'l2 bound (5)':>12} {'settle [s]':>11}"]
    effort = [f"  {'law':<24} {'energy':>10} {'max|u|':>10} {'sat':>6} {'TV(u)/s':>10} {'max|w-w^| steady':>16}"]
    gains = ["  gains:"]
    for label, m, st in rows:
        tr = number(m.get("l2_transient"))
        ss = number(m.get("l2_steady"), ".3g")
        track.append(f"  {label:<24} {number(m['l2']):>10} {tr:>10} {ss:>10} {number(m.get('l2_surface')):>12} {st:>11}")
        we = number(m.get("max_abs_w_error_steady"), ".3g")
        sat = f"{m['saturated_fraction']:.1%}" if m.get("saturated") else "-"
        effort.append(f"  {label:<24} {number(m['energy']):>10} {number(m['max_abs_u']):>10} {sat:>6} "
                      f"{number(m['tv_u_per_s']):>10} {we:>16}")  # fmt: skip
        gains += textwrap.wrap(f"{label}: {_gains_text(m.get('gains') or {}) or '-'}", WIDTH, initial_indent="    ",
                               subsequent_indent="      ", break_on_hyphens=False)  # fmt: skip
    lines = [*track, "", *effort, "", *gains]
    if sim.get("units"):  # [units]: each metric's unit, as metrics.json holds them
        lines += textwrap.wrap("units: " + ", ".join(f"{k} [{v}]" for k, v in sim["units"].items()), WIDTH,
                               initial_indent="  ", subsequent_indent="    ")  # fmt: skip
    if sim.get("tuned"):
        lines += textwrap.wrap(sim["tuned"]["protocol"], WIDTH, initial_indent="  ", subsequent_indent="  ")
    return "\n".join(lines)


def _analysis_text(result) -> str:
    keys = ("bandwidth_rad_s", "un_transient_peak", "step_overshoot", "gain_margin", "phase_margin_deg",
            "delay_margin_s", "euler_max_Ts_estimator", "euler_max_Ts_loop", "closed_loop_stable")  # fmt: skip
    parts = []
    for k in keys:
        v = result.get(k)
        parts.append(f"{k} = {v:.4g}" if isinstance(v, float) else f"{k} = {v}")
    gains = result.get("estimation_error_gain") or []
    parts += [f"|E(j{g['omega']:g})| = {g['gain']:.4g}" for g in gains[:3]]
    return "; ".join(parts) + ". The full numbers are in analysis/analysis.json."


def _sweep_section(spec, out_dir):
    """The report's Monte Carlo section: :data:`RUN_SWEEP_SAMPLES` draws in-process, written
    (its table as ``sweep.csv``)."""
    doc = sweep(spec, RUN_SWEEP_SAMPLES, workers=1, progress=False)
    return doc, write_sweep(doc, out_dir, table="csv")


def _refused(spec, b, out: Path) -> int:
    """A design a check refused: no code, but the report -- verdict first, the failing checks'
    evidence drawn -- so the engineer sees the cycle or the divergence the check found."""
    print("designer: a check found an error; nothing generated -- the report shows why", file=sys.stderr)
    with staged_directory(out) as stage:
        (stage / "evidence").mkdir()
        section = failure_section(spec, b, stage / "evidence")
        write_report(stage, spec, b.model.parts.title, b.checks, None, None, lead_sections=[section],
                     summary=verdict(b.checks, generated=False))  # fmt: skip
    print(f"report: {out / 'report.html'}")
    return 1


def _generated(spec, b, out: Path, steps: int):
    """Generate and verify (before anything is written); the verification report, or None when
    nothing could be written."""
    print(f"[2/{steps}] generate  {out}")
    print(f"[3/{steps}] verify    the files before they are written")
    done = generate(spec, out, built=b, verify_first=True)
    echo(wrapped(done.report.format()))
    if not done.written:
        print(f"designer: {done.refused}; nothing written to {out}", file=sys.stderr)
        return None
    for name in done.fmus:  # [export] fmu: built from the verified files
        print(f"[+] export    {out / name}")
    return done.report


def _background(spec, b, out: Path):
    """The claims that need no comparison and the sweep section, started beside what follows
    (their runs are C, outside the GIL); ``(measuring, sweeping or None)``."""
    background = ThreadPoolExecutor(max_workers=2)
    measuring = background.submit(claims_without_comparison, spec, b.checks, b.battery)
    sweeping = None
    if spec.uncertainty.entries and spec.simulation is not None:
        print(f"[+] sweep     {RUN_SWEEP_SAMPLES} draws from [uncertainty] (designer sweep for more), in the background")
        # in-process (no cluster to start) and in C, written with its figures as soon as it is done
        sweeping = background.submit(_sweep_section, spec, out / "sweep")
    background.shutdown(wait=False)
    return measuring, sweeping


def _simulated(spec, b, out: Path, steps: int):
    """The scenario: every law on the nominal plant, the spec's own on the rig (None without a
    [simulation])."""
    if spec.simulation is None:
        return None
    compare = spec.simulation.plant_model == "nominal"  # the rig runs the spec's own law
    print(f"[4/{steps}] simulate  {'all laws' if compare else spec.law}, {spec.simulation.duration:g} s")
    # the spec's own law was checked above; the comparison laws are simulated, not checked, and
    # the RK4 reference is the spec's law's (simulate --compare all checks and references all)
    return simulate(spec, compare_all=compare, out_dir=out / "simulation", built=b, checks=False,
                    reference="main", studies=[switch_off.study(decompose_terms=True)])


def _sections(spec, out: Path, linear, sweeping) -> list[dict]:
    """The report's sections beyond the checks and the simulation: the linear analysis, the
    sensing path, the Monte Carlo draws."""
    extra = []
    if linear is not None:
        result, plots = linear
        paths = plots.write()
        extra.append({
            "title": "Frequency response, margins and the (T, k) trade-off of the linearised loop",
            "text": LINEAR_NOTE + _analysis_text(result),
            "dir": "analysis",
            "figures": [p.name for p in paths if str(p).endswith(".png")],
        })  # fmt: skip
    if spec.differentiator is not None and spec.simulation is not None:  # the sensing path (designer.studies.sensing)
        print("[+] sensing   the differentiator: four open-loop conditions, its parameter, the loop's trade-off")
        extra.append(sensing_section(spec, out / "sensing")[1])
    if sweeping is not None:
        doc, where = sweeping.result()
        extra.append({
            "title": f"Robustness over [uncertainty]: {RUN_SWEEP_SAMPLES} Monte Carlo draws",
            "text": SWEEP_NOTE,
            "pre": format_sweep(doc),
            "dir": where.name,
            "figures": [n for n in sorted(p.name for p in where.iterdir()) if n.endswith(".png")],
        })  # fmt: skip
    return extra


def _summary(spec, b, out: Path, report, sim) -> None:
    n_warn = sum(r.severity == "warning" for r in b.checks)
    print(f"\nsummary: {spec.name}: {len(b.checks)} checks ({n_warn} warning), {len(b.files)} files in {out}")
    print(f"  verify {'PASS' if report.ok else 'FAIL'}: C vs Python max rel {report.max_cpy_rel:.3g}, "
          f"C vs model max rel {report.max_cmodel_rel:.3g}")  # fmt: skip
    if sim is None:
        return
    eng = sim["engine"]
    print(f"simulation: {eng['closed_loop_steps']} closed-loop steps at {eng['steps_per_s']:.3g} steps/s")
    echo(wrapped(summary_table(sim)))
    if "e1_rms_with_estimator" in sim:
        print(f"estimator switched off at {sim['experiment']['estimator_off_at']:g} s: e1 RMS "
              f"{sim['e1_rms_with_estimator']:.3g} m with, {sim['e1_rms_without_estimator']:.3g} m without "
              f"(mean {sim['e1_mean_with_estimator']:.3g} / {sim['e1_mean_without_estimator']:.3g} m)")  # fmt: skip


def run(spec_path, out_root, verbose: bool = False) -> int:
    """The main job: check, generate, verify, simulate, analyze, claims, report; the exit code
    (1 when a check refused the design -- its report is written all the same -- or the
    verification failed).  ``verbose``: each check's whole evidence, not its one-line headline."""
    return run_spec(load_spec(spec_path), out_root, verbose, label=str(spec_path))


def run_spec(spec, out_root, verbose: bool = False, label: str | None = None) -> int:
    """:func:`run` on a loaded spec (``label``: how the first line names it, default its origin):
    everything into ``out_root/<name>/``, the report ``report.html`` there."""
    steps = 5 if spec.simulation is not None else 3
    out = Path(out_root) / spec.name
    print(f"[1/{steps}] check     {label or spec.origin or spec.name}")
    b = build(spec)
    echo(format_results(b.model, b.checks, verbose=verbose))
    if not b.ok:
        return _refused(spec, b, out)
    report = _generated(spec, b, out, steps)
    if report is None:
        return 1
    linear = None
    if applies_to(spec):
        print("[+] analyze   linear: frequency response, margins, (T, k) map, cycles (designer analyze measures)")
        result = analyze(b.model, simulate=False)
        # drawn in forked processes from here on: forked before any thread of this job starts
        linear = (result, start_plots(result, out / "analysis"))
    measuring, sweeping = _background(spec, b, out)
    sim = _simulated(spec, b, out, steps)
    if sim is not None:
        print(f"[5/{steps}] report    {out / 'report.html'}")
    print("[+] claims    the paper's claims on this design")
    six = sim is not None and len(sim["laws"]) >= 6
    claims = judge(spec, checks=b.checks, sim=sim if six else None, battery=b.battery, measured=measuring.result())
    extra = _sections(spec, out, linear, sweeping)
    path = write_report(out, spec, b.model.parts.title, b.checks, report, sim, extra_sections=extra, claims=claims)
    _summary(spec, b, out, report, sim)
    print(f"report: {path}")
    return 0 if report.ok else 1
