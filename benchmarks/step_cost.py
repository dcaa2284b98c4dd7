"""Instructions per sample: designer's generated step against CasADi's and SymPy's generated C.

For a spec (default: the paper example, NTSM+UDE with filter (24), p/q = 5/3, f = 0, g = 1):

* ``designer``  -- the generated ``<name>_step`` (with its fault guard, state clamp and
  saturation; parameters in the run-time struct);
* ``casadi`` / ``casadi+cse`` -- the same discrete law (the model's signals, forward Euler,
  saturation; no fault guard) as a casadi Function with every gain constant-folded, printed by
  ``Function.generate``;
* ``sympy`` / ``sympy+cse`` -- the same expressions printed by SymPy's C99 code printer.

Each is compiled with gcc -O2 -ffp-contract=off into the same driver loop over a fixed table
of inputs (|e2| spread over seven decades), behind the same wrapper ``vstep(in, z, out)``.  Net
instructions per step come from valgrind callgrind: (total - total of the same driver with an
empty step) / N.  ns per step is the median of repeated native runs.  All variants must agree
with the Python reference to 1e-12 (relative to the magnitude of the terms) on the verify
sequences.  Prints a table and a last line ``ours/casadi: R``.

    python benchmarks/step_cost.py [SPEC] [--steps N] [--quick]
"""

from __future__ import annotations

import argparse
import ctypes
import re
import shutil
import statistics
import subprocess
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp
from sympy.printing.c import C99CodePrinter

from designer.numeric import to_casadi
from designer.build import build
from designer.util.files import write_files
from designer.spec import load_spec
from designer.util.cc import flags
from designer.verification.host import load_reference
from designer.verification.reference import run_python
from designer.verification.sequences import closed_loop_inputs, edge_inputs, random_inputs

ROOT = Path(__file__).resolve().parent.parent
CFLAGS = list(flags("opt", "exact", "std"))  # the project's flags (designer/util/cc.py), without -Werror
CPI_603E = 1.5  # assumed cycles per instruction of a PowerPC 603e on this FP-heavy straight-line code
CLOCK_603E = 250e6

DRIVER = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include <math.h>
void vinit(void);
void vstep(const double *in, double *z, double *out);
#define M 1024
static double table[M][6];
int main(int argc, char **argv) {
    long n = argc > 1 ? atol(argv[1]) : 1000000L;
    int reps = argc > 2 ? atoi(argv[2]) : 1;
    double z[64] = {0}, out[3] = {0}, acc = 0.0;
    unsigned long long s = 88172645463325252ULL;
    long k;
    int r, i;
    for (i = 0; i < M; ++i) {           /* |e2| over seven decades, both signs, some exact zeros */
        s ^= s << 13; s ^= s >> 7; s ^= s << 17;
        table[i][0] = ((double)(s % 2001ULL) - 1000.0) * 1e-3;
        table[i][1] = (i % 17 == 0) ? 0.0 : ((s >> 20) & 1 ? 1.0 : -1.0) * pow(10.0, -6.0 + (double)((s >> 8) % 7001ULL) * 1e-3);
        table[i][2] = table[i][3] = table[i][4] = 0.0;
        table[i][5] = 1.0;
    }
    vinit();
    for (r = 0; r < reps; ++r) {
        struct timespec a, b;
        clock_gettime(CLOCK_MONOTONIC, &a);
        for (k = 0; k < n; ++k) {
            vstep(table[k & (M - 1)], z, out);
            acc += out[0];
        }
        clock_gettime(CLOCK_MONOTONIC, &b);
        printf("%.6f\n", ((double)(b.tv_sec - a.tv_sec) * 1e9 + (double)(b.tv_nsec - a.tv_nsec)) / (double)n);
    }
    return acc == 12345.678 ? 1 : 0;    /* keep the results alive */
}
"""

EMPTY = r"""
void vinit(void) {}
__attribute__((noinline)) void vstep(const double *in, double *z, double *out) { (void)z; out[0] = in[0]; }
"""


def ours_wrapper(name, model):
    fields = [i.name for i in model.inputs]
    assign = "\n".join(
        f"    in_.{f} = {'(int)' if f == 'ude_enable' else ''}in[{j}];" for j, f in enumerate(fields)
    )
    return f"""
#include "{name}.h"
static {name}_params_t params;
static {name}_state_t state;
void vinit(void) {{ {name}_params_default(&params); {name}_reset(&state, &params); }}
__attribute__((noinline)) void vstep(const double *in, double *z, double *out) {{
    {name}_in_t in_;
    {name}_out_t o;
    (void)z;
{assign}
    {name}_step(&state, &params, &in_, &o);
    out[0] = o.u; out[1] = o.sigma; out[2] = o.w_hat;
}}
"""


def discrete_law(model):
    """The law as the other generators get it: signals, forward Euler, saturation; numbers
    for every parameter (constant-folded); no fault guard."""
    vals = model.param_values
    ins = [i.symbol for i in model.inputs]
    zs = [st.symbol for st in model.states]
    outs = [model.expand(model.sym(o)).xreplace(vals) for o in ("u", "sigma", "w_hat")]
    nxt = [(st.symbol + model.ts * model.expand(st.rate)).xreplace(vals) for st in model.states]
    return ins, zs, outs, nxt


def casadi_variant(model, cse):
    """Built the way a casadi user writes the law: each signal once, reused by reference."""
    vals = model.param_values
    ins = [i.symbol for i in model.inputs]
    zs = [st.symbol for st in model.states]
    u = ca.SX.sym("in", len(ins))
    z = ca.SX.sym("z", len(zs))
    env = {s: u[i] for i, s in enumerate(ins)}
    env.update({s: z[i] for i, s in enumerate(zs)})
    env.update({p: ca.DM(v) for p, v in vals.items()})
    for sig in model.signals:
        env[sig.symbol] = to_casadi(sig.expr, env)
    outs = [env[model.sym(o)] for o in ("u", "sigma", "w_hat")]
    nxt = [env[st.symbol] + vals[model.ts] * to_casadi(st.rate, env) for st in model.states]
    f = ca.Function("cstep", [u, z], [ca.vertcat(*outs), ca.vertcat(*nxt)], {"cse": cse})
    return f, len(zs)


def casadi_source(model, cse, work: Path):
    f, nz = casadi_variant(model, cse)
    name = "cstep_cse" if cse else "cstep"
    src = work / f"{name}.c"
    cg = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    cg.add(f)
    cg.generate(str(work) + "/")
    text = src.read_text()
    text += f"""
void vinit(void) {{}}
__attribute__((noinline)) void vstep(const double *in, double *z, double *out) {{
    static casadi_real w[{max(f.sz_w(), 1)}];
    static casadi_int iw[{max(f.sz_iw(), 1)}];
    double zn[{max(nz, 1)}];
    const casadi_real *arg[{max(f.sz_arg(), 2)}];
    casadi_real *res[{max(f.sz_res(), 2)}];
    int i;
    arg[0] = in; arg[1] = z; res[0] = out; res[1] = zn;
    cstep(arg, res, iw, w, 0);
    for (i = 0; i < {nz}; ++i) z[i] = zn[i];
}}
"""
    src.write_text(text)
    return src


class _SympyC(C99CodePrinter):
    """SymPy's C99 printer, taught the three designer nodes by their definitions."""

    def _print_Sig(self, e):
        v, a = e.args
        return f"copysign(pow(fabs({self._print(v)}), {self._print(a)}), {self._print(v)})"

    def _print_Clamp(self, e):
        v, lo, hi = (self._print(a) for a in e.args)
        return f"fmin(fmax({v}, {lo}), {hi})"

    def _print_Select(self, e):
        c, a, b = (self._print(x) for x in e.args)
        return f"(({c}) != 0 ? ({a}) : ({b}))"

    def _print_sign(self, e):
        v = self._print(e.args[0])
        return f"(({v}) > 0 ? 1.0 : (({v}) < 0 ? -1.0 : 0.0))"


def sympy_source(model, cse, work: Path):
    ins, zs, outs, nxt = discrete_law(model)
    names = {s: f"in[{i}]" for i, s in enumerate(ins)}
    names.update({s: f"z[{i}]" for i, s in enumerate(zs)})
    exprs = [e.xreplace({s: sp.Symbol(n) for s, n in names.items()}) for e in outs + nxt]
    lines = []
    if cse:
        temps, exprs = sp.cse(exprs, symbols=sp.numbered_symbols("x"))
        pr = _SympyC()
        lines += [f"    const double {t} = {pr.doprint(e)};" for t, e in temps]
    pr = _SympyC()
    n_out = len(outs)
    lines += [f"    out[{i}] = {pr.doprint(e)};" for i, e in enumerate(exprs[:n_out])]
    lines += [f"    zn[{i}] = {pr.doprint(e)};" for i, e in enumerate(exprs[n_out:])]
    body = "\n".join(lines)
    body = re.sub(r"in\[(\d+)\]", r"in[\1]", body)
    src = work / ("sstep_cse.c" if cse else "sstep.c")
    src.write_text(f"""#include <math.h>
void vinit(void) {{}}
__attribute__((noinline)) void vstep(const double *in, double *z, double *out) {{
    double zn[{max(len(zs), 1)}];
    int i;
{body}
    for (i = 0; i < {len(zs)}; ++i) z[i] = zn[i];
}}
""")
    return src


def compile_exe(sources, out, work):
    subprocess.run(["gcc", *CFLAGS, f"-I{work / 'gen'}", "-o", str(out), *map(str, sources), "-lm"], check=True, cwd=work)


def callgrind_ir(exe, n):
    res = subprocess.run(["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(exe), str(n), "1"],
                         capture_output=True, text=True)  # fmt: skip
    m = re.search(r"Collected\s*:\s*(\d+)", res.stderr)
    if not m:
        raise RuntimeError(res.stderr[-500:])
    return int(m.group(1))


def ns_per_step(exe, n, reps=7):
    res = subprocess.run([str(exe), str(n), str(reps)], capture_output=True, text=True, check=True)
    return statistics.median(float(x) for x in res.stdout.split())


def agreement(lib_path, model, ref, seqs, nz):
    lib = ctypes.CDLL(str(lib_path))
    worst = 0.0
    for seq in seqs:
        lib.vinit()
        z = (ctypes.c_double * 64)()
        out = (ctypes.c_double * 3)()
        got = []
        for row in seq:
            arr = (ctypes.c_double * 6)(*row)
            lib.vstep(arr, z, out)
            got.append(list(out))
        got = np.array(got)
        want = run_python(ref, seq)[:, :3]
        for j in range(3):
            scale = max(np.max(np.abs(want[:, j])), 1e-300)
            worst = max(worst, float(np.max(np.abs(got[:, j] - want[:, j]))) / scale)
    return worst


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("spec", nargs="?", default=str(ROOT / "examples" / "paper_sim.toml"))
    ap.add_argument("--steps", type=int, default=200000)
    ap.add_argument("--quick", action="store_true", help="5000 steps (what the test suite runs)")
    args = ap.parse_args()
    if args.quick:
        args.steps = 5000
    for tool in ("gcc", "valgrind"):
        if not shutil.which(tool):
            raise SystemExit(f"{tool} is needed")
    spec = load_spec(args.spec)
    b = build(spec)
    model = b.model
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        gen = write_files(b.files, work / "gen")
        ref = load_reference(gen)
        (work / "driver.c").write_text(DRIVER)
        (work / "empty.c").write_text(EMPTY)
        (work / "ours.c").write_text(ours_wrapper(spec.name, model))
        variants = {
            "designer": [work / "ours.c", gen / f"{spec.name}.c"],
            "casadi": [casadi_source(model, False, work)],
            "casadi+cse": [casadi_source(model, True, work)],
            "sympy": [sympy_source(model, False, work)],
            "sympy+cse": [sympy_source(model, True, work)],
        }
        compile_exe([work / "driver.c", work / "empty.c"], work / "empty", work)
        base = callgrind_ir(work / "empty", args.steps)
        base_ns = ns_per_step(work / "empty", args.steps * 5)
        seqs = [closed_loop_inputs(model, ref, duration=0.5), random_inputs(1000), edge_inputs()]
        rows = {}
        for name, srcs in variants.items():
            exe = work / f"{name}.exe"
            compile_exe([work / "driver.c", *srcs], exe, work)
            ir = (callgrind_ir(exe, args.steps) - base) / args.steps
            ns = ns_per_step(exe, args.steps * 5) - base_ns
            lib = work / f"{name}.so"
            subprocess.run(["gcc", *CFLAGS, "-shared", "-fPIC", f"-I{gen}", "-o", str(lib), *map(str, srcs), "-lm"],
                           check=True)  # fmt: skip
            rel = agreement(lib, model, ref, seqs, len(model.states))
            rows[name] = (ir, ns, rel)
        su = work / "su"
        su.mkdir()
        subprocess.run(["gcc", *CFLAGS, "-fstack-usage", "-c", str(gen / f"{spec.name}.c"), "-o",
                        str(su / "o.o")], check=True, cwd=su)  # fmt: skip
        stack = "\n".join(f.read_text() for f in su.glob("*.su"))
        sizes = work / "sizes.c"
        sizes.write_text(f'#include <stdio.h>\n#include "{spec.name}.h"\nint main(void) {{ printf("%zu %zu %zu %zu\\n", '
                         f"sizeof({spec.name}_state_t), sizeof({spec.name}_params_t), sizeof({spec.name}_in_t), "
                         f"sizeof({spec.name}_out_t)); return 0; }}\n")  # fmt: skip
        subprocess.run(["gcc", f"-I{gen}", str(sizes), "-o", str(work / "sizes")], check=True)
        st, pa, inn, out = subprocess.run([str(work / "sizes")], capture_output=True, text=True).stdout.split()

    print(f"step cost of {spec.name} ({model.parts.title}); gcc -O2, valgrind callgrind, {args.steps} steps")
    print(f"{'variant':<12} {'instr/step':>11} {'ns/step':>9} {'max rel vs reference':>21}")
    for name, (ir, ns, rel) in rows.items():
        print(f"{name:<12} {ir:11.1f} {ns:9.2f} {rel:21.2g}")
    ours = rows["designer"][0]
    cas = min(rows["casadi"][0], rows["casadi+cse"][0])  # the better of CasADi's two outputs
    t_us = ours * CPI_603E / CLOCK_603E * 1e6
    print(f"PowerPC 603e at 250 MHz, CPI {CPI_603E} assumed: {ours:.0f} x {CPI_603E} / 250 MHz = {t_us:.2f} us "
          f"= {t_us / 100.0 * 100:.2f} % of the 100 us sample")  # fmt: skip
    for line in stack.strip().splitlines():
        print(f"stack: {line.split(':')[-1].strip()}")
    print(f"sizes: state {st} B, params {pa} B, in {inn} B, out {out} B")
    assert all(r <= 1e-12 for _, _, r in rows.values()), "a variant disagrees with the reference"
    print(f"ours/casadi: {ours / cas:.3f}")


if __name__ == "__main__":
    main()
