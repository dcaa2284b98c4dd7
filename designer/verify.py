"""``designer verify DIR``: the generated C against the Python reference and the model itself.

1. The manifest's file hashes are checked (a hand-edited file is reported, not tested).
2. The C is compiled into a shared library with strict warnings and ``-ffp-contract=off`` (no
   fused multiply-add, so the C performs exactly the operations the Python reference does) and
   loaded with ctypes; the structs are laid out from the model rebuilt from the spec stored in
   the manifest.
3. Both are driven with the same input sequences: a closed-loop run of the nominal plant (the
   Python reference in the loop, its inputs replayed into the C), seeded random sequences over
   several decades with the estimator randomly on and off, and edge cases of e2 -- 0, -0,
   +-1e-300, subnormals -- on and off the surface.
4. A third evaluation shares nothing with the printers: the model's signals, substituted into one
   expression per output and evaluated by casadi (:mod:`designer.casadi_bridge`), stepped by
   forward Euler.

Pass criteria (double precision): C vs Python, every sample, ``|c - py| <= 1e-12 max(|c|, |py|)``
(non-finite values must match exactly); C vs model, per sequence and output, the normwise
relative difference ``max|c - m| / max|m| <= 1e-12`` (normwise, because near the sliding surface
sigma is a small difference of large terms and two correct evaluation orders legitimately differ
there by a few ulps of the terms); and every output finite on the edge cases.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.util
import json
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
import sympy as sp

from .casadi_bridge import to_casadi
from .errors import DesignerError, SpecError
from .model import build_model, discrete_system
from .spec import parse_spec

REL_BOUND = 1e-12
CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off", "-fPIC", "-shared"]
EDGE_E2 = (0.0, -0.0, 1e-300, -1e-300, 5e-324, -5e-324, 2.2250738585072014e-308, -1e-310, 1e-200,
           -1e-100, 1e-16, -1e-8, 1.0, -1.0, 1e3, -1e3)  # fmt: skip
EDGE_E1 = (0.0, 1e-300, -0.5, 1.0)


@dataclass
class Sequence:
    name: str
    inputs: np.ndarray  # (N, 6): x, y, xd, xd_dot, xd_ddot, ude_enable
    require_finite: bool = False


@dataclass
class Comparison:
    output: str
    cpy_abs: float = 0.0
    cpy_rel: float = 0.0
    cpy_rel_norm: float = 0.0  # normwise, as for the model: reported, not a pass criterion
    cmodel_abs: float = 0.0
    cmodel_rel: float = 0.0


@dataclass
class VerifyReport:
    name: str
    target: str
    compiler: str
    precision: str
    sequences: list
    samples: int
    rows: list = field(default_factory=list)
    nonfinite: list = field(default_factory=list)
    mismatched_nonfinite: list = field(default_factory=list)

    @property
    def max_cpy_rel(self):
        return max((r.cpy_rel for r in self.rows), default=0.0)

    @property
    def max_cmodel_rel(self):
        return max((r.cmodel_rel for r in self.rows), default=0.0)

    @property
    def ok(self):
        return (
            self.max_cpy_rel <= REL_BOUND
            and self.max_cmodel_rel <= REL_BOUND
            and not self.nonfinite
            and not self.mismatched_nonfinite
        )

    def as_dict(self):
        return {
            "name": self.name,
            "target": self.target,
            "compiler": self.compiler,
            "precision": self.precision,
            "sequences": self.sequences,
            "samples": self.samples,
            "bound_rel": REL_BOUND,
            "outputs": {
                r.output: {
                    "c_vs_python_max_abs": r.cpy_abs,
                    "c_vs_python_max_rel": r.cpy_rel,
                    "c_vs_python_max_rel_normwise": r.cpy_rel_norm,
                    "c_vs_model_max_abs": r.cmodel_abs,
                    "c_vs_model_max_rel_normwise": r.cmodel_rel,
                }
                for r in self.rows
            },
            "nonfinite_on_edge_cases": self.nonfinite,
            "ok": self.ok,
        }

    def format(self) -> str:
        lines = [
            f"verify {self.name} ({self.target}, {self.compiler}, {self.precision}): "
            f"{len(self.sequences)} sequences ({', '.join(self.sequences)}), {self.samples} samples",
            f"  {'output':<8} {'C-Python abs':>13} {'rel':>9} {'rel(norm)':>9}   {'C-model abs':>12} {'rel(norm)':>9}",
        ]
        for r in self.rows:
            lines.append(
                f"  {r.output:<8} {r.cpy_abs:13.3g} {r.cpy_rel:9.3g} {r.cpy_rel_norm:9.3g}   {r.cmodel_abs:12.3g} "
                f"{r.cmodel_rel:9.3g}"
            )
        if self.nonfinite:
            lines.append(f"  NON-FINITE outputs on edge cases: {', '.join(self.nonfinite)}")
        else:
            lines.append("  every output finite for e2 = 0, -0, +-1e-300 and subnormal e2")
        if self.mismatched_nonfinite:
            lines.append(f"  non-finite values differ between C and Python: {', '.join(self.mismatched_nonfinite)}")
        verdict = "PASS" if self.ok else "FAIL"
        lines.append(
            f"{verdict}: C vs Python max rel {self.max_cpy_rel:.3g}, C vs model max rel {self.max_cmodel_rel:.3g} "
            f"(bound {REL_BOUND:g})"
        )
        return "\n".join(lines)


# --------------------------------------------------------------------------- loading
def load_generated(out_dir):
    """Read and check DIR/manifest.json; returns (manifest, spec, model)."""
    d = Path(out_dir)
    mpath = d / "manifest.json"
    try:
        man = json.loads(mpath.read_text(encoding="utf-8"))
    except OSError as exc:
        raise DesignerError(f"cannot read {str(mpath)!r}: {exc.strerror or exc}") from None
    except json.JSONDecodeError as exc:
        raise DesignerError(f"{str(mpath)!r} is not valid JSON: {exc}") from None
    for key in ("files", "spec_source", "name"):
        if key not in man:
            raise DesignerError(f"{str(mpath)!r} has no {key!r}: not a designer output directory")
    for name, digest in man["files"].items():
        if name == "manifest.json":
            continue
        try:
            data = (d / name).read_bytes()
        except OSError:
            raise DesignerError(f"{name} listed in the manifest is missing from {str(d)!r}") from None
        if hashlib.sha256(data).hexdigest() != digest:
            raise DesignerError(f"{name} differs from what was generated (hash mismatch): regenerate it")
    try:
        spec = parse_spec(man["spec_source"].encode("utf-8"), origin=str(mpath))
    except SpecError as exc:
        raise DesignerError(f"the spec stored in the manifest is invalid: {exc}") from None
    return man, spec, build_model(spec)


def _ctype(model):
    return ctypes.c_float if model.spec.precision == "float32" else ctypes.c_double


def struct_types(model):
    """ctypes layouts of the four structs, from the model (not from the generated header)."""
    ds = discrete_system(model)
    real = _ctype(model)
    ct = lambda kind: ctypes.c_int if kind == "int" else real  # noqa: E731
    mk = lambda n, fields: type(n, (ctypes.Structure,), {"_fields_": fields})  # noqa: E731
    params = mk("Params", [(p.name, real) for p in ds.params])
    states = mk("State", [(st.name, real) for st in ds.states] or [("unused", ctypes.c_int)])
    ins = mk("In", [(i.name, ct(i.ctype)) for i in model.inputs])
    outs = mk("Out", [(o, ct(ds.output_types[o])) for o, _, _ in ds.outputs])
    return params, states, ins, outs


def output_names(model):
    return [o for o, _, _ in discrete_system(model).outputs]


def compiler() -> str:
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc") or shutil.which("clang")
    if not cc:
        raise DesignerError("no C compiler found (set CC or install gcc)")
    return cc


def compile_shared(out_dir, name, workdir) -> Path:
    cc = compiler()
    lib = Path(workdir) / f"lib{name}.so"
    cmd = [cc, *CFLAGS, "-o", str(lib), str(Path(out_dir) / f"{name}.c"), "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        first = (res.stderr.strip().splitlines() or ["(no output)"])[0]
        raise DesignerError(f"compiling {name}.c failed: {first}")
    return lib


class CController:
    """The compiled C controller behind the same step() as the Python reference."""

    def __init__(self, lib_path, model):
        self.lib = ctypes.CDLL(str(lib_path))
        name = model.spec.name
        self.P, self.S, self.I, self.O = struct_types(model)
        self.params, self.state, self.inp, self.out = self.P(), self.S(), self.I(), self.O()
        self._default = getattr(self.lib, f"{name}_params_default")
        self._init = getattr(self.lib, f"{name}_init")
        self._step = getattr(self.lib, f"{name}_step")
        for f in (self._default, self._init, self._step):
            f.restype = None
        self._default(ctypes.byref(self.params))
        self.outputs = output_names(model)
        self.input_names = [i.name for i in model.inputs]
        self.reset()

    def reset(self):
        self._init(ctypes.byref(self.state), ctypes.byref(self.params))

    def step_row(self, row):
        for n, v in zip(self.input_names, row):
            setattr(self.inp, n, int(v) if n == "ude_enable" else float(v))
        self._step(ctypes.byref(self.state), ctypes.byref(self.params), ctypes.byref(self.inp), ctypes.byref(self.out))
        return [getattr(self.out, o) for o in self.outputs]

    def run(self, inputs):
        self.reset()
        return np.array([self.step_row(r) for r in inputs])


def load_reference(out_dir, name):
    path = Path(out_dir) / f"{name}_ref.py"
    modname = f"_designer_ref_{name}_{abs(hash(str(path.resolve())))}"
    spec = importlib.util.spec_from_file_location(modname, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_python(ref, inputs):
    ctrl = ref.Controller()
    return np.array([list(ctrl.step(*r[:5], ude_enable=int(r[5]))) for r in inputs])


# --------------------------------------------------------------------------- the model path
def model_function(model):
    """casadi Function (z, inputs) -> (z_next, outputs) built from the model's discrete system.

    Signals are converted one by one in the model's order (no CSE, no printer): the definition
    evaluated directly.  Keeping e1 = x - xd as its own value matters at discontinuities:
    sign(e1 + e2) with e1 = e2 = 0 must not become sign(x + y - xd - xd_dot) != 0 by rounding.
    """
    ds = discrete_system(model)
    ins = [i.symbol for i in model.inputs]
    zs = [st.symbol for st in ds.states]
    zx = ca.SX.sym("z", max(len(zs), 1))
    ux = ca.SX.sym("in", len(ins))
    env = {s: ux[i] for i, s in enumerate(ins)}
    env.update({s: zx[i] for i, s in enumerate(zs)})
    env.update({p.symbol: ca.DM(p.value) for p in ds.params})
    for sig in ds.signals:
        env[sig.symbol] = to_casadi(sig.expr, env)
    outs = [env[sym] for _, sym, _ in ds.outputs]
    nxt = [to_casadi(st.next, env) for st in ds.states]
    z0 = [float(sp.sympify(st.init).subs(model.param_values)) for st in ds.states]
    znext = ca.vertcat(*nxt) if nxt else zx
    f = ca.Function("model_step", [zx, ux], [znext, ca.vertcat(*outs)])
    return f, (np.array(z0) if z0 else np.zeros(1))


def run_model(fn, z0, inputs):
    sim = fn.mapaccum("model_sim", inputs.shape[0])
    _, outs = sim(z0, inputs.T)
    return np.asarray(outs).T


# --------------------------------------------------------------------------- sequences
def closed_loop_inputs(model, ref, duration=2.0):
    """Inputs seen by the Python reference closing the loop around the nominal plant (Euler)."""
    spec = model.spec
    x, y = model.sym("x"), model.sym("y")
    vals = {sym: v for sym, v in ((spec.plant.symbols[n], v) for n, v in spec.plant.params.items())}
    f = sp.lambdify((x, y), spec.plant.f.subs(vals), "math")
    g = sp.lambdify((x, y), spec.plant.g.subs(vals), "math")
    ts = spec.sample_time
    n = int(round(duration / ts))
    ctrl = ref.Controller()
    xs, ys = 0.0, 0.0
    rows = np.empty((n, 6))
    for kk in range(n):
        t = kk * ts
        xd, xdd, xddd = math.sin(t), math.cos(t), -math.sin(t)
        ude = 0 if 1.0 <= t < 1.5 else 1  # exercise the estimator switch-off too
        rows[kk] = (xs, ys, xd, xdd, xddd, ude)
        out = ctrl.step(xs, ys, xd, xdd, xddd, ude_enable=ude)
        w = 0.5 * math.sin(3.0 * t) + 0.2
        try:
            xs, ys = xs + ts * ys, ys + ts * (f(xs, ys) + g(xs, ys) * out.u + w)
        except (OverflowError, ZeroDivisionError, ValueError):  # math raises where C gives inf/nan
            xs = math.nan
        if not (math.isfinite(xs) and math.isfinite(ys)):
            rows = rows[: kk + 1]
            break
    return rows


def random_inputs(n=3000, seed=20261213):
    rng = np.random.default_rng(seed)

    def spread(size):  # magnitudes over nine decades, random signs, some exact zeros
        v = rng.choice([-1.0, 1.0], size) * 10.0 ** rng.uniform(-8, 1, size)
        v[rng.random(size) < 0.05] = 0.0
        return v

    rows = np.column_stack([spread(n), spread(n), spread(n), spread(n), spread(n), rng.integers(0, 2, n)])
    # some samples with y == xd_dot exactly (e2 = 0) and x == xd (e1 = 0)
    idx = rng.random(n) < 0.1
    rows[idx, 1] = rows[idx, 3]
    idx = rng.random(n) < 0.1
    rows[idx, 0] = rows[idx, 2]
    return rows


def edge_inputs():
    rows = []
    for ude in (1, 0):
        for e1 in EDGE_E1:
            for e2 in EDGE_E2:
                rows.append((e1, e2, 0.0, 0.0, 0.0, ude))
    return np.array(rows)


# --------------------------------------------------------------------------- comparison
def _rel_elementwise(a, b):
    both = np.isfinite(a) & np.isfinite(b)
    diff = np.where(both, np.abs(a - b), 0.0)
    scale = np.maximum(np.abs(a), np.abs(b))
    rel = np.where(diff == 0, 0.0, diff / np.where(scale == 0, 1.0, scale))
    same_nonfinite = np.all((np.isnan(a) == np.isnan(b)) & (np.isinf(a) == np.isinf(b)) & (~np.isinf(a) | (a == b)))
    return float(diff.max(initial=0.0)), float(rel.max(initial=0.0)), bool(same_nonfinite)


def _rel_normwise(a, b):
    both = np.isfinite(a) & np.isfinite(b)
    diff = np.abs(a - b)[both]
    scale = np.abs(b[both]).max(initial=0.0)
    mx = float(diff.max(initial=0.0))
    if mx == 0.0:
        return 0.0, 0.0
    return mx, mx / scale if scale > 0 else math.inf


def verify(out_dir, target="host") -> VerifyReport:
    """Verify DIR on ``target``: "host" loads the C with ctypes; any other target (an emulated
    processor, the sanitizer build) runs the generated harness (:mod:`designer.targets`)."""
    if target != "host":
        from .targets import verify_target

        return verify_target(out_dir, target)
    spec, model, ref = prepare(out_dir)
    seqs = verify_sequences(model, ref)
    with tempfile.TemporaryDirectory(prefix="designer-verify-") as work:
        lib = compile_shared(out_dir, spec.name, work)
        cctl = CController(lib, model)
        c_outs = [cctl.run(seq.inputs) for seq in seqs]
    return compare(model, ref, seqs, c_outs, "host", _compiler_version())


def prepare(out_dir):
    """The checked output directory: (spec, model, Python reference module)."""
    man, spec, model = load_generated(out_dir)
    if spec.precision == "float32":
        raise DesignerError("verify: float32 output has no derived error bound in this build")
    return spec, model, load_reference(out_dir, spec.name)


def verify_sequences(model, ref) -> list[Sequence]:
    """The input sequences every target is driven with (module docstring, item 3)."""
    return [
        Sequence("closed_loop", closed_loop_inputs(model, ref)),
        Sequence("random", random_inputs()),
        Sequence("edge_e2", edge_inputs(), require_finite=True),
    ]


def compare(model, ref, seqs, c_outs, target, compiler_desc) -> VerifyReport:
    """The report for C outputs ``c_outs`` (one array per sequence, columns in output order)
    against the Python reference and the casadi model driven with the same sequences."""
    spec = model.spec
    fn, z0 = model_function(model)
    report = VerifyReport(spec.name, target, compiler_desc, spec.precision, [s.name for s in seqs],
                          sum(len(s.inputs) for s in seqs))  # fmt: skip
    names = output_names(model)
    rows = {o: Comparison(o) for o in names}
    for seq, c_out in zip(seqs, c_outs):
        py_out = run_python(ref, seq.inputs)
        m_out = run_model(fn, z0, seq.inputs)
        for j, o in enumerate(names):
            ab, rel, same = _rel_elementwise(c_out[:, j], py_out[:, j])
            mab, mrel = _rel_normwise(c_out[:, j], m_out[:, j])
            _, nrel = _rel_normwise(c_out[:, j], py_out[:, j])
            r = rows[o]
            r.cpy_abs, r.cpy_rel = max(r.cpy_abs, ab), max(r.cpy_rel, rel)
            r.cpy_rel_norm = max(r.cpy_rel_norm, nrel)
            r.cmodel_abs, r.cmodel_rel = max(r.cmodel_abs, mab), max(r.cmodel_rel, mrel)
            if not same:
                report.mismatched_nonfinite.append(f"{o} ({seq.name})")
            if seq.require_finite and not (np.all(np.isfinite(c_out[:, j])) and np.all(np.isfinite(py_out[:, j]))):
                report.nonfinite.append(f"{o} ({seq.name})")
    report.rows = list(rows.values())
    return report


def _compiler_version():
    try:
        res = subprocess.run([compiler(), "--version"], capture_output=True, text=True, timeout=30)
        return (res.stdout.splitlines() or ["cc"])[0]
    except (OSError, subprocess.TimeoutExpired):
        return "cc"

