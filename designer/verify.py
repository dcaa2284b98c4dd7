"""``designer verify DIR``: the generated C against the Python reference and the model itself.

1. The manifest's file hashes are checked (a hand-edited file is reported, not tested).
2. The C is compiled into a shared library with strict warnings and ``-ffp-contract=off`` (no
   fused multiply-add, so the C performs exactly the operations the Python reference does) and
   loaded with ctypes; the structs are laid out from the model rebuilt from the spec stored in
   the manifest.
3. Both are driven with the same input sequences: a closed-loop run of the nominal plant (the
   Python reference in the loop, its inputs replayed into the C), seeded random sequences over
   several decades with the estimator randomly on and off, edge cases of e2 -- 0, -0,
   +-1e-300, subnormals -- on and off the surface, and inputs with NaN and +-inf injected.
4. A third evaluation shares nothing with the printers: the model's signals, substituted into one
   expression per output and evaluated by casadi (:mod:`designer.casadi_bridge`), stepped by
   forward Euler.

Pass criteria (double precision): C vs Python, every sample and every output and next state,
``|c - py| <= 1e-12 max(|c|, |py|)`` (non-finite values must match exactly); C vs model, one
step at a time from the C's own state (so that legitimate rounding differences cannot
accumulate through an integrating state), per sequence and output or next state,
``max|c - m| / max M <= 1e-12`` where M is the magnitude of the terms the value is made of (sums
and products of absolute values): near the sliding surface sigma is a small difference of large
terms, and two correct evaluation orders legitimately differ there by a few ulps of the terms; and every output finite on the edge cases.  For float32 see
:mod:`designer.errbound`.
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

from .casadi_bridge import to_casadi, to_casadi_magnitude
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
    cpy_rel_norm: float = 0.0  # normwise to the output's own scale: reported
    cpy_rel_mag: float = 0.0  # normwise to the magnitude of the terms: the criterion off the host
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
    #: float32 only: output -> (max |C - Python|, largest bound, max |C - Python|/bound)
    float_bound: dict = field(default_factory=dict)
    #: samples left out of the model comparison: a discontinuous decision within rounding
    decision_samples: int = 0

    @property
    def max_bound_ratio(self):
        return max((r for _, _, r in self.float_bound.values()), default=0.0)

    @property
    def max_cpy_rel_mag(self):
        return max((r.cpy_rel_mag for r in self.rows), default=0.0)

    @property
    def max_cpy_rel(self):
        return max((r.cpy_rel for r in self.rows), default=0.0)

    @property
    def max_cmodel_rel(self):
        return max((r.cmodel_rel for r in self.rows), default=0.0)

    @property
    def ok(self):
        if self.precision == "float32":
            c_ok = self.max_bound_ratio <= 1.0
        elif self.target in ("host", "sanitize"):
            c_ok = self.max_cpy_rel <= REL_BOUND  # the same libm: bit for bit, sample by sample
        else:
            # another processor's libm rounds pow/sin/exp differently by an ulp: the bound is then
            # 1e-12 of the magnitude of the terms, as for the model
            c_ok = self.max_cpy_rel_mag <= REL_BOUND
        return c_ok and self.max_cmodel_rel <= REL_BOUND and not self.nonfinite and not self.mismatched_nonfinite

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
                    "c_vs_python_max_rel_magnitude": r.cpy_rel_mag,
                    "c_vs_model_max_abs": r.cmodel_abs,
                    "c_vs_model_max_rel_normwise": r.cmodel_rel,
                }
                for r in self.rows
            },
            "nonfinite_on_edge_cases": self.nonfinite,
            "model_samples_at_a_decision_boundary": self.decision_samples,
            "float32_bound": {o: {"max_abs_difference": d, "max_bound": b, "max_ratio": r}
                              for o, (d, b, r) in self.float_bound.items()},  # fmt: skip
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
            lines.append("  every output finite for e2 = 0, -0, +-1e-300, subnormal e2 and NaN/inf inputs")
        if self.mismatched_nonfinite:
            lines.append(f"  non-finite values differ between C and Python: {', '.join(self.mismatched_nonfinite)}")
        if self.decision_samples:
            lines.append(f"  {self.decision_samples} samples at a decision boundary within rounding (sign, saturation): "
                         "left out of the model comparison")  # fmt: skip
        verdict = "PASS" if self.ok else "FAIL"
        if self.precision == "float32":
            lines.append("  float32, one step at a time from the reference's state: |C - Python| against the derived bound"
                         " (' = next state):")  # fmt: skip
            for o, (d, b, r) in self.float_bound.items():
                lines.append(f"  {o:<8} max |diff| {d:10.3g}   max bound {b:10.3g}   max |diff|/bound {r:8.3g}")
            lines.append(
                f"{verdict}: float32 C within its derived bound (max ratio {self.max_bound_ratio:.3g} <= 1); "
                f"Python vs model max rel {self.max_cmodel_rel:.3g} (bound {REL_BOUND:g})"
            )
            return "\n".join(lines)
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
    from .lower import lower

    derived = [n for n, _, _ in lower(model).derived]
    params = mk("Params", [(p.name, real) for p in ds.params])
    states = mk("State", [(st.name, real) for st in ds.states] + [(n, real) for n in derived]
                or [("unused", ctypes.c_int)])  # fmt: skip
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


def compile_object(out_dir, filename, workdir):
    """Compile one generated file to an object with the strict flags (no linking)."""
    flags = [f for f in CFLAGS if f not in ("-fPIC", "-shared")]
    cmd = [compiler(), *flags, f"-I{out_dir}", "-c", str(Path(out_dir) / filename), "-o",
           str(Path(workdir) / (filename + ".o"))]  # fmt: skip
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        first = (res.stderr.strip().splitlines() or ["(no output)"])[0]
        raise DesignerError(f"compiling {filename} failed: {first}")


class CController:
    """The compiled C controller behind the same step() as the Python reference."""

    def __init__(self, lib_path, model):
        self.lib = ctypes.CDLL(str(lib_path))
        name = model.spec.name
        self.name = name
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

    def retune(self):
        """After changing self.params: the C's <name>_retune (the derived values)."""
        fn = getattr(self.lib, f"{self.name}_retune")
        fn.restype = None
        fn(ctypes.byref(self.state), ctypes.byref(self.params))

    def step_row(self, row):
        for n, v in zip(self.input_names, row):
            setattr(self.inp, n, int(v) if n == "ude_enable" else float(v))
        self._step(ctypes.byref(self.state), ctypes.byref(self.params), ctypes.byref(self.inp), ctypes.byref(self.out))
        return [getattr(self.out, o) for o in self.outputs]

    def run(self, inputs):
        self.reset()
        return np.array([self.step_row(r) for r in inputs])

    def run_with_states(self, inputs, state_names):
        """Outputs, and the state before each step and after the last one (rows)."""
        self.reset()
        outs, states = [], []
        for r in inputs:
            states.append([getattr(self.state, n) for n in state_names])
            outs.append(self.step_row(r))
        states.append([getattr(self.state, n) for n in state_names])
        return np.array(outs), np.array(states)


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


def run_python_with_states(ref, inputs, state_names):
    ctrl = ref.Controller()
    outs, states = [], []
    for r in inputs:
        states.append([getattr(ctrl.state, n) for n in state_names])
        outs.append(list(ctrl.step(*r[:5], ude_enable=int(r[5]))))
    states.append([getattr(ctrl.state, n) for n in state_names])
    return np.array(outs), np.array(states)


# --------------------------------------------------------------------------- the model path
def model_function(model, magnitudes=False):
    """casadi Function (z, inputs) -> (z_next, outputs) built from the model's discrete system.

    Signals are converted one by one in the model's order (no CSE, no printer): the definition
    evaluated directly.  Keeping e1 = x - xd as its own value matters at discontinuities:
    sign(e1 + e2) with e1 = e2 = 0 must not become sign(x + y - xd - xd_dot) != 0 by rounding.
    With ``magnitudes`` it also returns the magnitude of the terms of every next state and
    output (:func:`designer.casadi_bridge.to_casadi_magnitude`), the scale of the comparison.
    """
    ds = discrete_system(model)
    ins = [i.symbol for i in model.inputs]
    zs = [st.symbol for st in ds.states]
    zx = ca.SX.sym("z", max(len(zs), 1))
    ux = ca.SX.sym("in", len(ins))
    env = {s: ux[i] for i, s in enumerate(ins)}
    env.update({s: zx[i] for i, s in enumerate(zs)})
    env.update({p.symbol: ca.DM(p.value) for p in ds.params})
    menv = {s: ca.fabs(v) for s, v in env.items()}
    for sig in ds.signals:
        env[sig.symbol] = to_casadi(sig.expr, env)
        if magnitudes:
            menv[sig.symbol] = to_casadi_magnitude(sig.expr, env, menv)
    sel_outs, sel_next = ds.select_form()
    outs = [to_casadi(e, env) for e in sel_outs]
    nxt = [to_casadi(e, env) for e in sel_next]
    z0 = [float(sp.sympify(st.init).subs(model.param_values)) for st in ds.states]
    znext = ca.vertcat(*nxt) if nxt else zx
    res = [znext, ca.vertcat(*outs)]
    if magnitudes:
        mn = [to_casadi_magnitude(e, env, menv) for e in sel_next]
        mo = [to_casadi_magnitude(e, env, menv) for e in sel_outs]
        res += [ca.vertcat(*mn) if mn else ca.DM.zeros(zx.shape[0]), ca.vertcat(*mo)]
        # the arguments of every discontinuous decision, with their magnitudes: where one is
        # within rounding of its threshold, two correct evaluation orders may decide differently
        margins = [(to_casadi(m, env), to_casadi_magnitude(m, env, menv)) for m in _decisions(ds)]
        margins = margins or [(ca.DM(1.0), ca.DM(1.0))]
        res += [ca.vertcat(*[a for a, _ in margins]), ca.vertcat(*[b for _, b in margins])]
    f = ca.Function("model_step", [zx, ux], res)
    return f, (np.array(z0) if z0 else np.zeros(1))


def _decisions(ds):
    """Arguments of the discontinuities in the step: sign(v), Positive(v), and v - lo, hi - v of
    every Clamp (the fault test and the ude_enable flag are exact and not listed)."""
    from .symbolic import Clamp, Positive

    out = []
    for sig in ds.signals:
        for node in sig.expr.atoms(sp.sign, Positive, Clamp):
            if isinstance(node, Clamp):
                v, lo, hi = node.args
                out += [v - lo, hi - v]
            else:
                out.append(node.args[0])
    return list(dict.fromkeys(out))


def run_model(fn, z0, inputs):
    sim = fn.mapaccum("model_sim", inputs.shape[0])
    _, outs = sim(z0, inputs.T)
    return np.asarray(outs).T


def model_per_step(fn, states, inputs):
    """The model evaluated at given states, one step each: (outputs, next states, magnitudes of
    the outputs' terms, magnitudes of the next states' terms) as rows.

    Comparing one step at a time from the same state keeps legitimate rounding differences
    from accumulating through an integrating state over thousands of samples, and still catches
    a wrong output or a wrong state update in the very step it happens."""
    n = inputs.shape[0]
    z = states[:n].T if states.shape[1] else np.zeros((1, n))
    znext, outs, mnext, mouts, dec, mdec = fn.map(n)(z, inputs.T)
    dec, mdec = np.asarray(dec).T, np.asarray(mdec).T
    # a sample is at a decision boundary when a decision's argument is within 1e-12 of its terms
    ambiguous = np.any(np.abs(dec) <= REL_BOUND * mdec, axis=1) & np.any(mdec > 0, axis=1)
    return np.asarray(outs).T, np.asarray(znext).T, np.asarray(mouts).T, np.asarray(mnext).T, ambiguous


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


def fault_inputs(n=600, seed=7):
    """Random inputs with NaN and +-inf injected into random fields of ~10 % of the samples:
    every output must stay finite (the guard) and C, Python and the model must agree."""
    rng = np.random.default_rng(seed)
    rows = np.column_stack([rng.normal(0, 0.3, (n, 5)), rng.integers(0, 2, n)])
    bad = rng.random(n) < 0.1
    cols = rng.integers(0, 5, n)
    vals = rng.choice([np.nan, np.inf, -np.inf], n)
    rows[bad, cols[bad]] = vals[bad]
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


def _rel_magnitude(a, b, mag, skip=None):
    """max_k |a_k - b_k| / M_k: each sample against the magnitude of its own terms (skipping the
    samples in ``skip``: at a decision boundary within rounding)."""
    ok = np.isfinite(a) & np.isfinite(b)
    if skip is not None:
        ok &= ~skip
    diff = np.abs(a - b)[ok]
    scale = np.abs(mag[ok])
    mx = float(diff.max(initial=0.0))
    if mx == 0.0:
        return 0.0, 0.0
    rel = np.where(diff == 0, 0.0, diff / np.where(scale > 0, scale, 1e-300))
    return mx, float(rel.max(initial=0.0))


def _rel_normwise(a, b, mag=None):
    """max|a - b| over the sequence relative to the largest magnitude of the terms (or of b)."""
    both = np.isfinite(a) & np.isfinite(b)
    diff = np.abs(a - b)[both]
    scale = np.abs(b[both] if mag is None else mag[both]).max(initial=0.0)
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
    snames = [st.name for st in discrete_system(model).states]
    with tempfile.TemporaryDirectory(prefix="designer-verify-") as work:
        lib = compile_shared(out_dir, spec.name, work)
        if (Path(out_dir) / f"{spec.name}_isr.c").is_file():
            compile_object(out_dir, f"{spec.name}_isr.c", work)  # the fixed-rate entry builds cleanly too
        cctl = CController(lib, model)
        runs = [cctl.run_with_states(seq.inputs, snames) for seq in seqs]
        return compare(model, ref, seqs, [o for o, _ in runs], "host", _compiler_version(),
                       c_states=[st for _, st in runs], cctl=cctl)  # fmt: skip


def prepare(out_dir):
    """The checked output directory: (spec, model, Python reference module)."""
    man, spec, model = load_generated(out_dir)
    return spec, model, load_reference(out_dir, spec.name)


def verify_sequences(model, ref) -> list[Sequence]:
    """The input sequences every target is driven with (module docstring, item 3)."""
    f32 = model.spec.precision == "float32"
    return [
        Sequence("closed_loop", closed_loop_inputs(model, ref, duration=0.5 if f32 else 2.0)),
        Sequence("random", random_inputs()),
        Sequence("edge_e2", edge_inputs(), require_finite=True),
        Sequence("faults", fault_inputs(), require_finite=True),
    ]


def compare(model, ref, seqs, c_outs, target, compiler_desc, c_states=None, cctl=None) -> VerifyReport:
    """The report for C outputs ``c_outs`` (one array per sequence, columns in output order).

    The C is compared with the Python reference sample by sample (outputs, and next states when
    the target reports them); the reference is compared with the casadi model one step at a time
    from its own state.  A bug in one printer shows in the first comparison, a bug both printers
    share in the second.  For float32 (host only) the C is held to the derived bound instead.
    """
    spec = model.spec
    f32 = spec.precision == "float32"
    if f32 and cctl is None:
        raise DesignerError(f"--target {target}: a float32 build is verified on the host only (its bound needs "
                            "the C's state at every step)")  # fmt: skip
    fn, _ = model_function(model, magnitudes=True)
    report = VerifyReport(spec.name, target, compiler_desc, spec.precision, [s.name for s in seqs],
                          sum(len(s.inputs) for s in seqs))  # fmt: skip
    names = output_names(model)
    rows = {o: Comparison(o) for o in names}
    snames = [st.name for st in discrete_system(model).states]
    for st in snames:
        rows[f"{st}'"] = Comparison(f"{st}'")
    for k, (seq, c_out) in enumerate(zip(seqs, c_outs)):
        py_out, py_states = run_python_with_states(ref, seq.inputs, snames)
        m_out, m_next, m_mag, m_next_mag, ambiguous = model_per_step(fn, py_states, seq.inputs)
        report.decision_samples += int(np.count_nonzero(ambiguous))
        if f32 and cctl is not None:
            _float_bound(report, model, ref, cctl, seq.inputs, names)
        for j, st in enumerate(snames):
            r = rows[f"{st}'"]
            mab, mrel = _rel_magnitude(py_states[1:, j], m_next[:, j], m_next_mag[:, j], ambiguous)
            r.cmodel_abs, r.cmodel_rel = max(r.cmodel_abs, mab), max(r.cmodel_rel, mrel)
            if c_states is not None and not f32:
                ab, rel, _ = _rel_elementwise(c_states[k][1:, j], py_states[1:, j])
                r.cpy_abs, r.cpy_rel = max(r.cpy_abs, ab), max(r.cpy_rel, rel)
        for j, o in enumerate(names):
            ab, rel, same = _rel_elementwise(c_out[:, j], py_out[:, j])
            mab, mrel = _rel_magnitude(py_out[:, j], m_out[:, j], m_mag[:, j], ambiguous)
            _, nrel = _rel_normwise(c_out[:, j], py_out[:, j])
            _, mgrel = _rel_magnitude(c_out[:, j], py_out[:, j], m_mag[:, j], ambiguous)
            r = rows[o]
            r.cpy_abs, r.cpy_rel = max(r.cpy_abs, ab), max(r.cpy_rel, rel)
            r.cpy_rel_norm = max(r.cpy_rel_norm, nrel)
            r.cpy_rel_mag = max(r.cpy_rel_mag, mgrel)
            r.cmodel_abs, r.cmodel_rel = max(r.cmodel_abs, mab), max(r.cmodel_rel, mrel)
            if not same and not f32:
                report.mismatched_nonfinite.append(f"{o} ({seq.name})")
            if seq.require_finite and not (np.all(np.isfinite(c_out[:, j])) and np.all(np.isfinite(py_out[:, j]))):
                report.nonfinite.append(f"{o} ({seq.name})")
    report.rows = list(rows.values())
    return report


def _float_bound(report, model, ref, cctl, inputs, names):
    """float32, one step at a time: from the double reference's state (rounded to float), every
    output and next state of the C must lie within the running-error bound of
    :mod:`designer.errbound`."""
    from .errbound import ErrorBound
    from .lower import lower

    ds = discrete_system(model)
    eb = ErrorBound(lower(model), {p.name: p.value for p in ds.params})
    py = ref.Controller()
    snames = [st.name for st in ds.states]
    in_names = [i.name for i in model.inputs]
    for row in inputs:
        before = {n: getattr(py.state, n) for n in snames}
        for n, v in before.items():
            setattr(cctl.state, n, v)
        eb.set_state(before)
        c_out = cctl.step_row(row)
        p_out = py.step(*row[:5], ude_enable=int(row[5]))
        bounds = eb.step(dict(zip(in_names, row)))
        pairs = [(o, c_out[j], p_out[j], bounds[o][1]) for j, o in enumerate(names)]
        pairs += [(f"{n}'", getattr(cctl.state, n), getattr(py.state, n), eb.state[eb_sym(eb, n)][1]) for n in snames]
        for o, c, p, bound in pairs:
            d = abs(float(c) - float(p))
            if not math.isfinite(d):
                d = 0.0 if (math.isnan(c) and math.isnan(p)) else math.inf
            ratio = 0.0 if d == 0.0 else (d / bound if bound > 0 else math.inf)
            pd, pb, pr = report.float_bound.get(o, (0.0, 0.0, 0.0))
            report.float_bound[o] = (max(pd, d), max(pb, bound if math.isfinite(bound) else pb), max(pr, ratio))


def eb_sym(eb, name):
    return next(s for s in eb.ir.kinds if s.name == name)


def _compiler_version():
    try:
        res = subprocess.run([compiler(), "--version"], capture_output=True, text=True, timeout=30)
        return (res.stdout.splitlines() or ["cc"])[0]
    except (OSError, subprocess.TimeoutExpired):
        return "cc"

