"""Check (dom): the step is defined on every input ``designer verify`` will hold it to.

``verify`` refuses a design whose step faults on its nominal sequences -- finite inputs within
``input_max``: the closed loop around the nominal plant, the seeded random inputs over nine
decades, the edge cases of e1 and e2 (0, -0, subnormals, +-1 ...) -- or gives a non-finite output
on the edge and fault sequences.  A signal with a pole the sequences hit (``1/e1`` at e1 = 0,
``1/(x - 1)`` at x = 1) or a domain they leave (``sqrt(e1)`` at e1 < 0, ``log(e2)`` at e2 <= 0)
does that, in a custom law's expressions above all.  This check drives the very sequences
(:mod:`designer.numeric.sequences`) through the very reference the files will hold (printed from
the step the checks run): what verify would refuse, generate refuses first, and the message names
the signal that is not defined there.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from ..codegen import Target
from ..codegen.python import BACKEND as PY
from ..codegen.python.load import load_reference
from ..ir import StepIR
from ..model import Model, discrete_system
from ..numeric.casadi_bridge import to_casadi
from ..numeric.sequences import verify_sequences
from .results import CheckResult

__all__ = ["domain_check"]

TITLE = "the step defined on verify's inputs"


def _run(ref, seq):
    """``(outputs, states before each step)`` of the reference over the sequence (from reset)."""
    ctrl = ref.Controller()
    outs, before = [], []
    for r in seq.inputs:
        before.append([getattr(ctrl.state, n) for n in ref.STATES])
        outs.append([float(v) for v in ctrl.step(*r[:5], ude_enable=int(r[5]))])
    return np.array(outs).reshape(len(seq.inputs), len(ref.OUTPUTS)), np.array(before)


def _undefined(model: Model, state_row, input_row):
    """The first signal of the model (in its order) that is not finite at the state and inputs, with
    its value: ``(signal, value)`` or None -- evaluated by casadi, not by the printed step."""
    ds = discrete_system(model)
    env = {i.symbol: ca.DM(float(v)) for i, v in zip(model.inputs, input_row)}
    env.update({st.symbol: ca.DM(float(v)) for st, v in zip(ds.states, state_row)})
    env.update({p.symbol: ca.DM(float(p.value)) for p in ds.params})
    for sig in ds.signals:
        v = float(to_casadi(sig.expr, env))
        env[sig.symbol] = ca.DM(v)
        if not math.isfinite(v):
            return sig, v
    return None


def domain_check(model: Model, ir: StepIR) -> CheckResult:
    """(dom) (module docstring)."""
    ref = load_reference(PY.artefacts(Target(ir, model.spec.meta))[PY.file("reference", ir.name)], ir.name)
    input_max = model.spec.limits.input_max
    fcol = list(ref.OUTPUTS).index("fault")
    seqs = verify_sequences(model, ref)
    faults, nonfinite, first, total = [], [], None, 0
    for seq in seqs:
        if not (seq.nominal or seq.require_finite) or seq.states is not None:
            continue  # the states sequence sets the state itself: verify holds it to agreement only
        outs, before = _run(ref, seq)
        total += len(seq.inputs)
        bad = np.zeros(len(seq.inputs), dtype=bool)
        if seq.nominal:  # finite inputs within input_max: verify wants a u computed from them
            ins = seq.inputs[:, :5]
            ok_in = np.all(np.isfinite(ins) & (np.abs(ins) <= input_max), axis=1)
            faulted = ok_in & (outs[:, fcol] != 0)
            if np.any(faulted):
                faults.append(f"{seq.name}: {int(np.count_nonzero(faulted))} of {int(np.count_nonzero(ok_in))}")
            bad |= faulted
        if seq.require_finite:
            rows = ~np.all(np.isfinite(outs), axis=1)
            if np.any(rows):
                nonfinite.append(f"{seq.name}: {int(np.count_nonzero(rows))} of {len(seq.inputs)}")
            bad |= rows
        if first is None and np.any(bad):
            k = int(np.argmax(bad))
            first = (seq.name, seq.inputs[k], before[k])
    if first is None:
        return CheckResult("dom", TITLE, "pass", status="measured",
                           message=f"a u (fault 0) on every finite input within input_max = {input_max:g} of verify's "
                                   f"closed-loop, random and edge sequences, every output finite on the edge and "
                                   f"fault sequences ({total} samples, the generated Python reference)")  # fmt: skip
    name, row, state = first
    at = ", ".join(f"{i.name} = {float(v):.6g}" for i, v in zip(model.inputs, row))
    culprit = _undefined(model, state, row)
    why = (f"the signal {culprit[0].name} = {culprit[0].expr} is {culprit[1]} there (a pole or the edge of its "
           "domain)" if culprit is not None else "an intermediate is not finite there")  # fmt: skip
    what = "; ".join(x for x in (f"faults on finite inputs within input_max ({'; '.join(faults)})" if faults else "",
                                 f"non-finite outputs ({'; '.join(nonfinite)})" if nonfinite else "") if x)  # fmt: skip
    return CheckResult("dom", TITLE, "error", status="violated",
                       message=f"VIOLATED: the step is not defined on inputs designer verify drives it with -- {what}; "
                               f"first in its {name} sequence at {at}: {why}; verify would refuse the files, so none "
                               f"are generated: write the expression so that it is defined for every input within "
                               f"input_max")  # fmt: skip
