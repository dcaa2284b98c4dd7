"""The comparison: C against the Python reference, the reference against the casadi model.

See :mod:`designer.verification` for the criteria.  A bug in one printer shows in the first comparison,
a bug both printers share in the second; a float32 build is held to its derived bound.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import DesignerError
from ..ir import StepIR
from ..model import Model, discrete_system
from ..numeric import ErrorBound, model_function, model_per_step
from .reference import run_python_states
from .report import REL_BOUND, Comparison, VerifyReport

__all__ = ["compare"]


def _rel_elementwise(a, b):
    both = np.isfinite(a) & np.isfinite(b)
    diff = np.abs(np.where(both, a, 0.0) - np.where(both, b, 0.0))  # the finite pairs only: no inf - inf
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
    diff = np.abs(a[ok] - b[ok])
    scale = np.abs(mag[ok])
    mx = float(diff.max(initial=0.0))
    if mx == 0.0:
        return 0.0, 0.0
    with np.errstate(over="ignore"):  # a difference where the terms are 0 is infinitely relative
        rel = np.where(diff == 0, 0.0, diff / np.where(scale > 0, scale, 1e-300))
    return mx, float(rel.max(initial=0.0))


def _agrees(a, b, mag):
    """Per sample (rows): every column of ``a`` within :data:`REL_BOUND` of ``b`` relative to its
    terms' magnitude, or the same non-finite value."""
    with np.errstate(all="ignore"):
        close = np.abs(a - b) <= REL_BOUND * np.abs(mag)
    same = (a == b) | (np.isnan(a) & np.isnan(b))
    return np.all(close | same, axis=1)


def _rel_normwise(a, b, mag=None):
    """max|a - b| over the sequence relative to the largest magnitude of the terms (or of b)."""
    both = np.isfinite(a) & np.isfinite(b)
    diff = np.abs(a[both] - b[both])
    scale = np.abs(b[both] if mag is None else mag[both]).max(initial=0.0)
    mx = float(diff.max(initial=0.0))
    if mx == 0.0:
        return 0.0, 0.0
    return mx, mx / scale if scale > 0 else math.inf


def compare(model: Model, ir: StepIR, ref, seqs, c_outs, target, compiler_desc, c_states=None, cctl=None) -> VerifyReport:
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
    names = [o.name for o in discrete_system(model).outputs]
    rows = {o: Comparison(o) for o in names}
    snames = [st.name for st in discrete_system(model).states]
    for st in snames:
        rows[f"{st}'"] = Comparison(f"{st}'")
    fcol = names.index("fault")
    input_max = spec.limits.input_max
    for k, (seq, c_out) in enumerate(zip(seqs, c_outs)):
        py_out, py_before, py_after = run_python_states(ref, seq.inputs, snames, seq.states)
        m_out, m_next, m_mag, m_next_mag, near = model_per_step(fn, py_before, seq.inputs)
        ambiguous = near & ~_agreeing_samples(len(seq.inputs), py_out, py_after, m_out, m_next, m_mag, m_next_mag)
        report.decision_samples += int(np.count_nonzero(ambiguous))
        if seq.nominal:
            _nominal_faults(report, seq, c_out, py_out, fcol, input_max)
        if f32 and cctl is not None:
            _float_bound(report, model, ir, ref, cctl, seq.inputs, names)
        _compare_states(rows, snames, py_after, m_next, m_next_mag, ambiguous, None if f32 else c_states, k)
        _compare_outputs(report, rows, names, seq, c_out, py_out, m_out, m_mag, ambiguous, f32)
    report.rows = list(rows.values())
    return report


def _agreeing_samples(n, py_out, py_after, m_out, m_next, m_mag, m_next_mag):
    """Per sample: whether the reference and the model agree anyway on every output and next state."""
    # a sample at a decision boundary is left out only where the two evaluations really took
    # different branches: where they agree anyway (u = u_raw exactly, so e1*u - e1*u_raw is
    # exactly 0 in both) it is compared like any other
    width = py_out.shape[1] if py_out.ndim == 2 else 0
    agree = _agrees(py_out.reshape(n, width), m_out.reshape(n, width), m_mag.reshape(n, width))
    if py_after.shape[1]:
        agree &= _agrees(py_after, m_next[:, : py_after.shape[1]], m_next_mag[:, : py_after.shape[1]])
    return agree


def _nominal_faults(report, seq, c_out, py_out, fcol, input_max):
    """Record in ``report`` the samples of a nominal sequence where the C or the reference faulted."""
    # finite inputs within input_max: a working design computes a u from them
    ins = seq.inputs[:, :5]
    ok_in = np.all(np.isfinite(ins) & (np.abs(ins) <= input_max), axis=1)
    faulted = ok_in & ((c_out[:, fcol] != 0) | (py_out[:, fcol] != 0))
    if np.any(faulted):
        report.nominal_faults.append(f"{seq.name}: {int(np.count_nonzero(faulted))} of "
                                     f"{int(np.count_nonzero(ok_in))}")  # fmt: skip


def _compare_states(rows, snames, py_after, m_next, m_next_mag, ambiguous, c_states, k):
    """The next states' rows of sequence ``k``: the reference against the model, and the C's
    (``c_states[k]``) against the reference when there are any."""
    for j, st in enumerate(snames):
        r = rows[f"{st}'"]
        mab, mrel = _rel_magnitude(py_after[:, j], m_next[:, j], m_next_mag[:, j], ambiguous)
        r.cmodel_abs, r.cmodel_rel = max(r.cmodel_abs, mab), max(r.cmodel_rel, mrel)
        if c_states is not None:
            ab, rel, _ = _rel_elementwise(c_states[k][:, j], py_after[:, j])
            r.cpy_abs, r.cpy_rel = max(r.cpy_abs, ab), max(r.cpy_rel, rel)


def _compare_outputs(report, rows, names, seq, c_out, py_out, m_out, m_mag, ambiguous, f32):
    """The outputs' rows: the C against the reference, the reference against the model; the
    sequence's non-finite values noted in ``report``."""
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


def _float_bound(report, model, ir, ref, cctl, inputs, names):
    """float32, one step at a time: from the double reference's state (rounded to float), every
    output and next state of the C must lie within the running-error bound of
    :mod:`designer.errbound`."""
    ds = discrete_system(model)
    eb = ErrorBound(ir, {p.name: p.value for p in ds.params})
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
        pairs += [(f"{n}'", getattr(cctl.state, n), getattr(py.state, n), eb.state_bound(n)) for n in snames]
        for o, c, p, bound in pairs:
            d = abs(float(c) - float(p))
            if not math.isfinite(d):
                d = 0.0 if (math.isnan(c) and math.isnan(p)) else math.inf
            ratio = 0.0 if d == 0.0 else (d / bound if bound > 0 else math.inf)
            pd, pb, pr = report.float_bound.get(o, (0.0, 0.0, 0.0))
            report.float_bound[o] = (max(pd, d), max(pb, bound if math.isfinite(bound) else pb), max(pr, ratio))

