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
import sys
import warnings
from pathlib import Path

# The tool's matrices are a few states wide: a BLAS thread pool never speeds them up, and its idle
# threads spin on the core the measured battery runs on.  Set before numpy loads; an explicit
# setting of the user's wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

from ._version import __version__  # noqa: E402 -- after the thread settings above
from .errors import DesignerError, SpecError  # noqa: E402
from .measured.robustness import start as start_measurement  # noqa: E402
from .model import build_model  # noqa: E402
from .spec import load_spec  # noqa: E402
from .util.files import check_out_dir, make_out_dir  # noqa: E402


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
    pending = start_measurement(spec, model)
    from .checks import format_results, run_checks, worst  # python-control loads while the battery runs

    results = run_checks(model, pending=pending)
    if args.json:
        print(json.dumps({"name": spec.name, "checks": [r.as_dict() for r in results]}, indent=2, default=float))
    else:
        print(format_results(model, results))
    return 1 if worst(results) == "error" else 0


def cmd_generate(args) -> int:
    from .build import artefact_family, build
    from .checks import format_results
    from .export import export_spec_fmus
    from .util.files import write_files

    spec = load_spec(args.spec)
    check_out_dir(args.out)  # before the checks: a --out that cannot be a directory is refused first
    b = build(spec)
    if not b.ok:
        print(format_results(b.model, b.checks), file=sys.stderr)
        print(f"designer: a check found an error; nothing written to {args.out}", file=sys.stderr)
        return 1
    for r in (r for r in b.checks if r.severity == "warning"):
        print(f"warning ({r.id}) {r.title}: {r.message}", file=sys.stderr)
    # a file of an earlier design of this name that this one lacks (an ISR after [io] went) goes
    out = write_files(b.files, args.out, remove=artefact_family(spec.name))
    print(f"wrote {', '.join(sorted(b.files))} to {out}")
    for path in export_spec_fmus(out):  # [export] fmu
        print(f"wrote {path}")
    return 0


def cmd_verify(args) -> int:
    from .verification import verify

    report = verify(args.dir, target=args.target)
    if args.json:
        print(json.dumps(report.as_dict(), indent=2))
    else:
        print(report.format())
    return 0 if report.ok else 1


def cmd_simulate(args) -> int:
    from .app import summary_table
    from .sim import simulate
    from .studies import switch_off

    spec = load_spec(args.spec)
    make_out_dir(args.out)  # before the work: a --out that cannot be a directory is refused first
    doc = simulate(spec, compare_all=args.compare == "all", out_dir=args.out, progress=not args.json,
                   studies=[switch_off.study(decompose_terms=args.decompose)])
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print(summary_table(doc))
        print(f"figures and metrics.json in {args.out}")
    return 0


def cmd_analyze(args) -> int:
    from .analysis import analyze, applies_to, jsonable, write_plots
    from .analysis.summary import format_summary

    spec = load_spec(args.spec)
    check_out_dir(args.out)
    if not applies_to(spec):
        raise DesignerError("analyze: the estimator analysis is defined for the ntsm_ude law with the paper's "
                            f"estimator, not {spec.law!r} / {spec.gains.get('estimator')!r}")  # fmt: skip
    result = analyze(build_model(spec))
    paths = write_plots(result, args.out)
    if args.json:
        print(json.dumps(jsonable(result), indent=2, allow_nan=False))
    else:
        print(format_summary(result, paths))
    return 0


def cmd_claims(args) -> int:
    from .studies.claims import claims, format_claims

    doc = claims(load_spec(args.spec))
    if args.json:
        print(json.dumps(doc, indent=2, allow_nan=False))
    else:
        print(format_claims(doc))
    return 0


def cmd_sweep(args) -> int:
    from .sweep import format_sweep, public, sweep, write_sweep

    spec = load_spec(args.spec)
    check_out_dir(args.out)  # before the runs, not after them
    doc = sweep(spec, args.samples, seed=args.seed, compare_all=args.compare == "all", grid=args.grid or (),
                workers=args.workers, scheduler=args.scheduler, progress=not args.json)  # fmt: skip
    out = write_sweep(doc, args.out)
    if args.json:
        print(json.dumps(public(doc), indent=2, allow_nan=False))
    else:
        print(format_sweep(doc))
        print(f"sweep.json, the per-run table and the figures in {out}")
    return 0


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
    return run(args.spec or default_spec(), args.out)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="designer", description="Check, generate and verify NTSM+UDE controllers.")
    p.add_argument("--version", action="version", version=f"designer {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    c = sub.add_parser("check", help="prove the design's conditions")
    c.add_argument("spec")
    c.add_argument("--json", action="store_true", help="results as JSON on stdout")
    c.set_defaults(func=cmd_check)

    g = sub.add_parser("generate", help="write <name>.h, <name>.c, <name>_ref.py and manifest.json")
    g.add_argument("spec")
    g.add_argument("--out", required=True, metavar="DIR")
    g.set_defaults(func=cmd_generate)

    v = sub.add_parser("verify", help="compile the C and test it against the Python reference")
    v.add_argument("dir")
    v.add_argument("--target", choices=("host", "ppc", "armhf", "sanitize"), default="host",
                   help="host: ctypes; ppc, armhf: cross-compiled, under qemu-user; sanitize: ASan+UBSan build")
    v.add_argument("--json", action="store_true", help="report as JSON on stdout")
    v.set_defaults(func=cmd_verify)

    sm = sub.add_parser("simulate", help="closed-loop simulation of the [simulation] scenario")
    sm.add_argument("spec")
    sm.add_argument("--compare", choices=("all",), help="also simulate the other five laws and both estimators")
    sm.add_argument("--out", required=True, metavar="DIR")
    sm.add_argument("--json", action="store_true", help="metrics as JSON on stdout")
    sm.add_argument("--decompose", action="store_true",
                    help="on the rig with estimator_off_at: the switch-off experiment over the model's terms and the "
                         "parameter search (switch_off_decomposition; designer run does it)")
    sm.set_defaults(func=cmd_simulate)

    a = sub.add_parser("analyze", help="frequency response, margins, (T, k) map, limit cycles; figures into DIR")
    a.add_argument("spec")
    a.add_argument("--out", required=True, metavar="DIR")
    a.add_argument("--json", action="store_true", help="the analysis as JSON on stdout")
    a.set_defaults(func=cmd_analyze)

    cl = sub.add_parser("claims", help="the paper's claims judged on this design: verified, refuted, not checkable")
    cl.add_argument("spec")
    cl.add_argument("--json", action="store_true", help="the claims as JSON on stdout")
    cl.set_defaults(func=cmd_claims)

    sw = sub.add_parser("sweep", help="Monte Carlo over [uncertainty] and gain grids, on Dask")
    sw.add_argument("spec")
    sw.add_argument("--samples", type=int, default=0, metavar="N", help="Monte Carlo draws from [uncertainty]")
    sw.add_argument("--seed", type=int, help="seed of the draws (default: [simulation] seed)")
    sw.add_argument("--compare", choices=("all",), help="every law of the comparison, on the same draws")
    sw.add_argument("--grid", nargs="+", metavar="NAME=LO:HI:POINTS", help="a grid over the law's run-time gains")
    where = sw.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="W", help="local Dask workers (default: one per core; 1: in-process)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://127.0.0.1:8786")
    sw.add_argument("--out", required=True, metavar="DIR")
    sw.add_argument("--json", action="store_true", help="the summary as JSON on stdout")
    sw.set_defaults(func=cmd_sweep)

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
    r.set_defaults(func=cmd_run)
    return p


def _bad_argument(args) -> str | None:
    """The one-line complaint about an argument argparse cannot see is wrong, or None: an empty
    ``--out`` or DIR would quietly mean the current directory."""
    for attr, flag in (("out", "--out"), ("dir", "DIR")):
        value = getattr(args, attr, None)
        if value is not None and not str(value).strip():
            return f"{flag}: must name a directory, got an empty string"
    return None


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    bad = _bad_argument(args)
    if bad is not None:
        print(f"designer: invalid argument: {bad}", file=sys.stderr)
        return 2
    try:
        with warnings.catch_warnings():
            # numerical warnings of numpy/scipy on an extreme design are not the user's business:
            # the checks grade what they found (DESIGNER_DEBUG=1 shows them)
            if not os.environ.get("DESIGNER_DEBUG"):
                warnings.simplefilter("ignore")
            return args.func(args)
    except SpecError as exc:
        for e in getattr(exc, "errors", [exc]):  # SpecErrors: every independent error, one line each
            print(f"designer: invalid spec: {e.key}: {e.message}", file=sys.stderr)
        return 2
    except DesignerError as exc:
        print(f"designer: error: {' '.join(str(exc).split())}", file=sys.stderr)
        return 1
    except OSError as exc:  # the file system refused (full, read-only, permissions): not a bug
        where = f" ({exc.filename!r})" if exc.filename else ""
        print(f"designer: error: {' '.join(str(exc.strerror or exc).split())}{where}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("designer: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal bug: one line unless asked for the traceback
        if os.environ.get("DESIGNER_DEBUG"):
            raise
        print(f"designer: internal error: {type(exc).__name__}: {exc} (DESIGNER_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 3


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
