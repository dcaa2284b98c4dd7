"""The ``designer`` command line (CONTRACT section 2).

Exit codes: 0 success; 1 a check found an error, verification failed, or the tool could not do
its job (missing compiler, unwritable directory); 2 an invalid spec or command line.  Every
failure is one line on stderr; set ``DESIGNER_DEBUG=1`` to see a traceback of an internal error.

Each command imports its own stage of the pipeline when it runs (the only function-level imports
in the package, for start-up time, not to dodge a cycle): ``designer check`` builds the design and
starts the measured battery -- C, in background threads -- before python-control is loaded, so
the import and the battery overlap.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import warnings
from pathlib import Path

# The tool's matrices are a few states wide: a BLAS thread pool never speeds them up, and its idle
# threads spin on the core the measured battery runs on.  Set before numpy loads; an explicit
# setting of the user's wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from ._version import __version__
from .errors import DesignerError, SpecError
from .measured.robustness import RESULTS_CACHE, results_key
from .measured.robustness import start as start_measurement
from .measured.worlds import declared_worlds
from .model import build_model
from .spec import load_spec
from .util.cache import json_stored
from .util.files import check_out_dir, make_out_dir
from .util.progress import Activity
from .util.terminal import echo, wrapped


def _emit_json(doc, default=None) -> None:
    """Print ``doc`` as strict JSON (every ``--json``): a non-finite number is null, its reason in
    ``null_reasons`` (:mod:`designer.util.strict_json`); ``default`` converts what JSON lacks."""
    from .util import strict_json

    plain = json.loads(json.dumps(doc, default=default))  # NaN/Infinity survive this round trip as floats
    print(strict_json.dumps(plain))


def _paths():
    here = Path(__file__).resolve().parent
    for cand in (here / "examples", here.parent / "examples"):
        if (cand / "paper_sim.toml").is_file():
            return cand
    raise DesignerError("the shipped examples are missing from this installation")


def default_spec() -> Path:
    return _paths() / "paper_sim.toml"


def cmd_check(args) -> int:
    spec = load_spec(args.spec)
    model = build_model(spec)
    # the battery starts only for a spec not checked before (its results are in the cache else)
    stored = json_stored(RESULTS_CACHE, results_key(spec)) is not None
    pending = None if stored else start_measurement(spec, model)
    from .checks import checked, format_results, worst  # python-control loads while the battery runs

    results = checked(model, pending=pending)
    if args.json:
        worlds = [w.as_dict() for w in declared_worlds(spec)]  # the worlds the measured checks ran on
        _emit_json({"name": spec.name, "checks": [r.as_dict() for r in results], "worlds": worlds}, default=float)
    else:
        echo(format_results(model, results, verbose=args.verbose))
    return 1 if worst(results) == "error" else 0


def cmd_generate(args) -> int:
    from .app import generate
    from .checks import format_results

    spec = load_spec(args.spec)
    done = generate(spec, args.out)
    b = done.build
    if not done.written:
        if not b.ok:
            echo(format_results(b.model, b.checks, verbose=args.verbose), file=sys.stderr)
        else:
            echo(wrapped(done.report.format()), file=sys.stderr)
        print(f"designer: {done.refused}; nothing written to {args.out}", file=sys.stderr)
        return 1
    for r in (r for r in b.checks if r.severity == "warning"):
        echo(wrapped(f"warning ({r.id}) {r.title}: {r.message}"), file=sys.stderr)
    echo(wrapped(f"wrote {', '.join(sorted(b.files))} to {done.out}"))
    for name in done.fmus:  # [export] fmu
        print(f"wrote {done.out / name}")
    return 0


def cmd_verify(args) -> int:
    from .verification import verify

    report = verify(args.dir, target=args.target)
    if args.json:
        _emit_json(report.as_dict())
    else:
        echo(wrapped(report.format()))
    return 0 if report.ok else 1


def cmd_simulate(args) -> int:
    from .app import summary_table
    from .sim import simulate
    from .sim.tuned import load_tuned
    from .studies import switch_off

    spec = load_spec(args.spec)
    tuned = load_tuned(args.tuned, spec) if args.tuned is not None else None
    make_out_dir(args.out)  # before the work: a --out that cannot be a directory is refused first
    doc = simulate(spec, compare_all=compared(args.compare), out_dir=args.out, progress=not args.json,
                   studies=[switch_off.study(decompose_terms=args.decompose)], tuned=tuned)
    if args.json:
        _emit_json(doc)
    else:
        echo(wrapped(summary_table(doc)))
        echo(wrapped(f"figures and metrics.json in {args.out}"))
    return 0


def cmd_analyze(args) -> int:
    from .analysis import analyze, applies_to, jsonable, not_applicable, write_plots
    from .analysis.summary import format_summary

    spec = load_spec(args.spec)
    check_out_dir(args.out)
    if not applies_to(spec):
        raise DesignerError(not_applicable(spec))
    result = analyze(build_model(spec))
    paths = write_plots(result, args.out)
    if args.json:
        _emit_json(jsonable(result, keep_nonfinite=True))
    else:
        echo(wrapped(format_summary(result, paths)))
    return 0


def cmd_claims(args) -> int:
    from .sim.tuned import load_tuned
    from .studies.claims import claims, format_claims

    spec = load_spec(args.spec)
    doc = claims(spec, tuned=load_tuned(args.tuned, spec) if args.tuned is not None else None)
    if args.json:
        _emit_json(doc)
    else:
        echo(wrapped(format_claims(doc)))
    return 0


def cmd_sweep(args) -> int:
    from .sweep import format_sweep, public, sweep, write_sweep
    from .util import strict_json

    spec = load_spec(args.spec)
    check_out_dir(args.out)  # before the runs, not after them
    doc = sweep(spec, args.samples, seed=args.seed, compare_all=compared(args.compare), grid=args.grid or (),
                workers=args.workers, scheduler=args.scheduler, progress=not args.json,
                sensitivity_method=args.sensitivity)  # fmt: skip
    out = write_sweep(doc, args.out)
    if args.sensitivity:  # its report page, after the figures it embeds are written
        from .app.report import sensitivity_report
        from .util.files import write_file

        write_file(out / "report.html", sensitivity_report(spec, doc, out))
    if args.json:
        print(strict_json.dumps(public(doc)))  # what sweep.json holds: non-finite values null, with reasons
    else:
        echo(wrapped(format_sweep(doc)))
        echo(wrapped(f"sweep.json, the per-run table and the figures in {out}"))
    return 0


def cmd_fit(args) -> int:
    from .app.report import fit_report
    from .fit import fit, fit_files, format_fit, parse_bounds, parse_columns, public, read_log
    from .spec import parse_spec
    from .util.files import write_files

    spec = load_spec(args.spec)
    check_out_dir(args.out)  # before the fit, not after it
    log = read_log(args.data, parse_columns(args.columns)) if args.data is not None else None
    doc = fit(spec, log, params=args.params, bounds=parse_bounds(args.bounds), fit_initial=args.fit_initial,
              starts=args.starts)  # fmt: skip
    files = fit_files(doc)
    calibrated = parse_spec(doc["_calibrated"].encode("utf-8"), origin=doc["calibrated_spec"])
    files["report.html"] = fit_report(calibrated, doc, files)
    out = write_files(files, args.out, last="fit.json")
    if args.json:
        _emit_json(public(doc))
    else:
        echo(wrapped(format_fit(doc)))
        echo(wrapped(f"{doc['calibrated_spec']}, fit.json, the figures and report.html in {out}"))
    return 0


def cmd_tune(args) -> int:
    from .app.report import tuning_report
    from .tune import DEFAULT_BUDGET, format_tune, tune

    spec = load_spec(args.spec)
    check_out_dir(args.out)  # before the search, not after it
    budget = DEFAULT_BUDGET if args.budget is None else args.budget
    result = tune(spec, law=args.law, budget=budget, seed=args.seed, workers=args.workers, scheduler=args.scheduler,
                  progress=True)  # fmt: skip
    out = result.write(args.out, extra={"report.html": tuning_report(spec, result)})
    if args.json:
        _emit_json(result.doc)
    else:
        echo(wrapped(format_tune(result.doc)))
        echo(wrapped(f"tune.json, the tuned specs, the Pareto figure and report.html in {out}"))
    # a law without a feasible design is the tool not doing its job for it (tune.json says why)
    return 0 if len(result.feasible) == len(result.laws) else 1


def cmd_export(args) -> int:
    from .export import export_fmu

    suffix = ".ssp" if args.closed_loop else ".fmu"
    if Path(args.out).suffix.lower() != suffix:
        what = "an SSP package of both FMUs" if args.closed_loop else "an FMU"
        print(f"designer: --out {args.out!r}: {what} is written to a FILE{suffix}", file=sys.stderr)
        return 2
    print(f"wrote {export_fmu(args.dir, int(args.fmi), args.out, closed_loop=args.closed_loop)}")
    return 0


def cmd_run(args) -> int:
    from .app import run

    check_out_dir(args.out)
    return run(args.spec or default_spec(), args.out, verbose=args.verbose)


VERBOSE_HELP = "each check's whole evidence (default: one line of at most 100 characters per check)"


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="designer", description="Check, generate and verify NTSM+UDE controllers.")
    p.add_argument("--version", action="version", version=f"designer {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    c = sub.add_parser("check", help="prove the design's conditions")
    c.add_argument("spec")
    c.add_argument("--json", action="store_true", help="results as JSON on stdout")
    c.add_argument("--verbose", action="store_true", help=VERBOSE_HELP)
    c.set_defaults(func=cmd_check)

    g = sub.add_parser("generate", help="write <name>.h, <name>.c, <name>_ref.py and manifest.json")
    g.add_argument("spec")
    g.add_argument("--out", required=True, metavar="DIR")
    g.add_argument("--verbose", action="store_true", help=VERBOSE_HELP)
    g.set_defaults(func=cmd_generate)

    v = sub.add_parser("verify", help="compile the C and test it against the Python reference")
    v.add_argument("dir")
    v.add_argument("--target", choices=("host", "ppc", "armhf", "sanitize"), default="host",
                   help="host: ctypes; ppc, armhf: cross-compiled, under qemu-user; sanitize: ASan+UBSan build")
    v.add_argument("--json", action="store_true", help="report as JSON on stdout")
    v.set_defaults(func=cmd_verify)

    sm = sub.add_parser("simulate", help="closed-loop simulation of the [simulation] scenario")
    sm.add_argument("spec")
    sm.add_argument("--compare", metavar="all|LAW,...", help="also simulate the other laws of the comparison: all of "
                                                              "them, or the variant keys named (e.g. pid,fosm)")
    sm.add_argument("--out", required=True, metavar="DIR")
    sm.add_argument("--json", action="store_true", help="metrics as JSON on stdout")
    sm.add_argument("--decompose", action="store_true",
                    help="on the rig with estimator_off_at: the switch-off experiment over the model's terms and the "
                         "parameter search (switch_off_decomposition; designer run does it)")
    sm.add_argument("--tuned", metavar="DIR", help="every law at the gains designer tune wrote into DIR (tune.json, "
                                                   "<law>.toml)")
    sm.set_defaults(func=cmd_simulate)

    a = sub.add_parser("analyze", help="frequency response, margins, (T, k) map, limit cycles; figures into DIR")
    a.add_argument("spec")
    a.add_argument("--out", required=True, metavar="DIR")
    a.add_argument("--json", action="store_true", help="the analysis as JSON on stdout")
    a.set_defaults(func=cmd_analyze)

    cl = sub.add_parser("claims", help="the paper's claims judged on this design: verified, refuted, not checkable")
    cl.add_argument("spec")
    cl.add_argument("--json", action="store_true", help="the claims as JSON on stdout")
    cl.add_argument("--tuned", metavar="DIR", help="judge the comparison claims on every law's tuned gains (designer "
                                                   "tune's DIR)")
    cl.set_defaults(func=cmd_claims)

    sw = sub.add_parser("sweep", help="Monte Carlo over [uncertainty] and gain grids, on Dask")
    sw.add_argument("spec")
    sw.add_argument("--samples", type=int, default=0, metavar="N", help="Monte Carlo draws from [uncertainty]")
    sw.add_argument("--seed", type=int, help="seed of the draws (default: [simulation] seed)")
    sw.add_argument("--compare", metavar="all|LAW,...", help="every law of the comparison (all) or those named "
                                                              "(e.g. pid,fosm), on the same draws")
    sw.add_argument("--grid", nargs="+", metavar="NAME=LO:HI:POINTS", help="a grid over the law's run-time gains")
    where = sw.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="W", help="local Dask workers (default: one per core; 1: in-process)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    sw.add_argument("--sensitivity", choices=("sobol", "morris"),
                    help="indices of every metric over the [uncertainty] entries and the --grid ranges (SALib): "
                         "--samples N is Saltelli's base sample, N (2D+2) runs (a power of two), or N Morris "
                         "trajectories, N (D+1) runs")
    sw.add_argument("--out", required=True, metavar="DIR")
    sw.add_argument("--json", action="store_true", help="the summary as JSON on stdout")
    sw.set_defaults(func=cmd_sweep)

    ft = sub.add_parser("fit", help="fit the plant's parameters to a rig log (CSV or Parquet) or to [fit.targets]; the "
                                    "calibrated spec into DIR")
    ft.add_argument("spec")
    ft.add_argument("--data", metavar="LOG", help="the log: columns t, x and u (open loop) or xd (closed loop), "
                                                  "optionally ude_enable; without it the spec's [fit.targets]")
    ft.add_argument("--params", metavar="NAME,...", help="the plant parameters to fit (default: the [uncertainty] "
                                                         "entries that are plant parameters)")
    ft.add_argument("--columns", metavar="t=COL,x=COL,...", help="the log's column of each signal")
    ft.add_argument("--bounds", nargs="+", metavar="NAME=LO:HI", help="bounds of a fitted parameter")
    ft.add_argument("--fit-initial", action="store_true", help="also fit the initial position x0 and velocity y0")
    ft.add_argument("--starts", type=int, default=1, metavar="N", help="starting points of the solver (default 1: "
                                                                        "the spec's values)")
    ft.add_argument("--out", required=True, metavar="DIR")
    ft.add_argument("--json", action="store_true", help="fit.json on stdout")
    ft.set_defaults(func=cmd_fit)

    tu = sub.add_parser("tune", help="search each law's gains for the spec's objective, checked; tuned specs into DIR")
    tu.add_argument("spec")
    tu.add_argument("--law", metavar="NAME", help="a law of the comparison (fosm, pid, ntsm_ude_classical, ...) or all "
                                                  "(default: the spec's own)")
    tu.add_argument("--budget", type=int, metavar="N", help="evaluations per law (default 100)")
    tu.add_argument("--seed", type=int, help="seed of the sampler and the draws (default: [simulation] seed)")
    where = tu.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="W", help="local Dask workers (default: one per core; 1: in-process)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    tu.add_argument("--out", required=True, metavar="DIR")
    tu.add_argument("--json", action="store_true", help="tune.json on stdout")
    tu.set_defaults(func=cmd_tune)

    ex = sub.add_parser("export", help="the generated controller for other tools")
    exs = ex.add_subparsers(dest="format", required=True)
    ef = exs.add_parser("fmu", help="a co-simulation FMU of DIR (FMI 2.0 or 3.0), or the closed loop as an SSP")
    ef.add_argument("dir")
    ef.add_argument("--fmi", choices=("2", "3"), required=True, help="FMI 2.0 or FMI 3.0")
    ef.add_argument("--out", required=True, metavar="FILE", help="FILE.fmu (with --closed-loop FILE.ssp)")
    ef.add_argument("--closed-loop", action="store_true",
                    help="also the [simulation] plant as an FMU, both connected in an SSP package")
    ef.set_defaults(func=cmd_export)

    r = sub.add_parser("run", help="the main job: check, generate, verify, simulate, analyze, report")
    r.add_argument("spec", nargs="?", help="spec file (default: the shipped paper example)")
    r.add_argument("--out", default="designer-out", metavar="DIR", help="output directory (default: designer-out)")
    r.add_argument("--verbose", action="store_true", help=VERBOSE_HELP)
    r.set_defaults(func=cmd_run)
    return p


def compared(value: str | None):
    """``--compare``'s value as :func:`designer.sim.variants` takes it: False (absent), True
    (``all``) or the list of variant keys it names (``pid,fosm``); ValueError naming the key that is
    no variant of :data:`designer.laws.VARIANTS`."""
    from .laws import VARIANTS

    if value is None:
        return False
    if value.strip() == "all":
        return True
    known = [v.key for v in VARIANTS]
    keys = [k.strip() for k in value.split(",")]
    for k in keys:
        if k not in known:
            raise ValueError(f"{k!r} is no law of the comparison (all, or a comma-separated list of: "
                             f"{', '.join(known)})")  # fmt: skip
    return keys


def _bad_argument(args) -> str | None:
    """The one-line complaint about an argument argparse cannot see is wrong, or None: an empty
    ``--out`` or DIR would quietly mean the current directory; a ``--compare`` naming no law."""
    for attr, flag in (("out", "--out"), ("dir", "DIR")):
        value = getattr(args, attr, None)
        if value is not None and not str(value).strip():
            return f"{flag}: must name a directory, got an empty string"
    try:
        compared(getattr(args, "compare", None))
    except ValueError as exc:
        return f"--compare: {exc}"
    return None


class Terminated(BaseException):
    """SIGTERM, raised in the main thread so that every ``finally`` (staging folders, worker
    pools) runs as for an interrupt."""


#: how soon a stop signal's exception is raised again when it was lost (s)
_RETRY_S = 0.25
#: the exception of the stop signal received and not yet caught by :func:`main` (None: none)
_pending: list = [None]


def _on_stop_signal(exc_type):
    """The handler of SIGINT (KeyboardInterrupt) or SIGTERM (:class:`Terminated`): raise it in the
    main thread, and arm a retry.  A handler's exception that lands inside a weakref callback or a
    ``__del__`` (importlib's module-lock callback, measured: one run in a few with the signal in the
    first second) is printed as "Exception ignored" and lost, and the command ran on to the end."""

    def handler(signum, frame):
        _pending[0] = exc_type
        signal.setitimer(signal.ITIMER_REAL, _RETRY_S)
        raise exc_type

    return handler


def _retry_stop(signum, frame):
    """SIGALRM after a stop signal: raise its exception again unless :func:`main` caught it or it
    is still on its way out (an ``except``/``finally`` on the way is running: leave it be)."""
    exc_type = _pending[0]
    if exc_type is None:
        return
    signal.setitimer(signal.ITIMER_REAL, _RETRY_S)
    if not isinstance(sys.exc_info()[1], exc_type):
        raise exc_type


def _caught_stop() -> None:
    """:func:`main` has the stop signal's exception: no more retries."""
    _pending[0] = None
    signal.setitimer(signal.ITIMER_REAL, 0.0)


def _stop(code: int, what: str) -> int:
    """One line, then the exit code; worker threads still running C (a battery, a loop) are not
    waited for -- the interpreter would join them before exiting."""
    print(f"designer: {what}", file=sys.stderr)
    if threading.active_count() > 1 and threading.current_thread() is threading.main_thread():
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


#: what each command does, on the live line of a terminal's stderr while it works
#: (:class:`designer.util.progress.Activity`: from 2 s on, until the command's own output)
ACTIVITY = {
    "check": "designer check: the proofs and the measured battery",
    "generate": "designer generate: the checks, then the files",
    "verify": "designer verify: compiling the C and testing it against the Python reference",
    "simulate": "designer simulate: the closed loops",
    "analyze": "designer analyze: frequency response, margins, (T, k) map, limit cycles",
    "claims": "designer claims: measuring the paper's claims",
    "sweep": "designer sweep: compiling the loops",
    "fit": "designer fit: fitting the plant to the log",
    "tune": "designer tune: searching the gains",
    "export": "designer export: building the FMU",
    "run": "designer run: working",
}


def main(argv=None) -> int:
    handlers = {}
    if threading.current_thread() is threading.main_thread():
        for sig, handler in ((signal.SIGTERM, _on_stop_signal(Terminated)),
                             (signal.SIGINT, _on_stop_signal(KeyboardInterrupt)), (signal.SIGALRM, _retry_stop)):
            handlers[sig] = signal.signal(sig, handler)
    try:
        args = parser().parse_args(argv)
        bad = _bad_argument(args)
        if bad is not None:
            print(f"designer: invalid argument: {bad}", file=sys.stderr)
            return 2
        with warnings.catch_warnings():
            # numerical warnings of numpy/scipy on an extreme design are not the user's business:
            # the checks grade what they found (DESIGNER_DEBUG=1 shows them)
            if not os.environ.get("DESIGNER_DEBUG"):
                warnings.simplefilter("ignore")
            with Activity(ACTIVITY.get(args.command, f"designer {args.command}")):
                return args.func(args)
    except SpecError as exc:
        for e in getattr(exc, "errors", [exc]):  # SpecErrors: every independent error, one line each
            print(f"designer: {e.line()}", file=sys.stderr)
        return 2
    except DesignerError as exc:
        print(f"designer: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    except OSError as exc:  # the file system refused (full, read-only, permissions): not a bug
        where = f" ({exc.filename!r})" if exc.filename else ""
        print(f"designer: error: {' '.join(str(exc.strerror or exc).split())}{where}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        _caught_stop()
        return _stop(130, "interrupted")
    except Terminated:
        _caught_stop()
        return _stop(143, "terminated")
    except Exception as exc:  # an internal bug: one line unless asked for the traceback
        if os.environ.get("DESIGNER_DEBUG"):
            raise
        print(f"designer: internal error: {type(exc).__name__}: {exc} (DESIGNER_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 3
    finally:
        if handlers:
            _caught_stop()
            for sig, previous in handlers.items():
                if previous is not None:  # None: a handler not installed from Python, left as it was
                    signal.signal(sig, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
