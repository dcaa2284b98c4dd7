"""The model's discrete step evaluated by casadi: a path that shares nothing with the printers.

:func:`model_function` converts the model's signals one by one, in the model's order (no CSE,
no printer): the definition evaluated directly.  ``designer verify`` compares the printed C and
Python against it; the RK4 reference of ``simulate`` and check (dif) run it.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from ..model import Model, discrete_system
from ..symbolic import Clamp, Positive
from .casadi_bridge import to_casadi, to_casadi_magnitude

__all__ = ["model_function", "run_model", "model_per_step", "decisions", "DECISION_REL"]

#: a decision whose argument is within this fraction of its terms may go either way in two
#: correct evaluation orders (the samples are counted and left out of the comparison)
DECISION_REL = 1e-12


def model_function(model: Model, magnitudes: bool = False):
    """casadi Function (z, inputs) -> (z_next, outputs) built from the model's discrete system.

    Signals are converted one by one in the model's order (no CSE, no printer): the definition
    evaluated directly.  Keeping e1 = x - xd as its own value matters at discontinuities:
    sign(e1 + e2) with e1 = e2 = 0 must not become sign(x + y - xd - xd_dot) != 0 by rounding.
    With ``magnitudes`` it also returns the magnitude of the terms of every next state and
    output (:func:`designer.casadi_bridge.to_casadi_magnitude`), the scale of the comparison.
    """
    ds = discrete_system(model)
    zx, ux, env = _arguments(model, ds)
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
        res += _magnitudes(ds, env, menv, sel_outs, sel_next, zx.shape[0])
    f = ca.Function("model_step", [zx, ux], res)
    return f, (np.array(z0) if z0 else np.zeros(1))


def _arguments(model: Model, ds):
    """``(z, inputs, env)``: the casadi arguments of the step (``z`` at least one element long)
    and the environment of the inputs, states and parameters."""
    ins = [i.symbol for i in model.inputs]
    zs = [st.symbol for st in ds.states]
    zx = ca.SX.sym("z", max(len(zs), 1))
    ux = ca.SX.sym("in", len(ins))
    env = {s: ux[i] for i, s in enumerate(ins)}
    env.update({s: zx[i] for i, s in enumerate(zs)})
    env.update({p.symbol: ca.DM(p.value) for p in ds.params})
    return zx, ux, env


def _magnitudes(ds, env, menv, sel_outs, sel_next, nz) -> list:
    """The magnitude outputs of :func:`model_function`: of the next states (``nz`` zeros when
    there are none) and the outputs, then the decisions' arguments and their magnitudes."""
    mn = [to_casadi_magnitude(e, env, menv) for e in sel_next]
    mo = [to_casadi_magnitude(e, env, menv) for e in sel_outs]
    res = [ca.vertcat(*mn) if mn else ca.DM.zeros(nz), ca.vertcat(*mo)]
    # the arguments of every discontinuous decision, with their magnitudes: where one is
    # within rounding of its threshold, two correct evaluation orders may decide differently
    margins = [(to_casadi(m, env), to_casadi_magnitude(m, env, menv)) for m in decisions(ds)]
    margins = margins or [(ca.DM(1.0), ca.DM(1.0))]
    return res + [ca.vertcat(*[a for a, _ in margins]), ca.vertcat(*[b for _, b in margins])]


def decisions(ds):
    """Arguments of the discontinuities in the step: sign(v), Positive(v), and v - lo, hi - v of
    every Clamp (the fault test and the ude_enable flag are exact and not listed)."""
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
    """The model stepped over ``inputs`` from ``z0``: one row of outputs per sample."""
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
    # a sample is at a decision boundary when a decision's argument is within 1e-12 of its terms;
    # an argument whose terms are all exactly 0 (sign(ude_enable) at 0, e2 = 0 as given) carries
    # no rounding and decides the same everywhere, and an infinite magnitude -- a state set to inf
    # by the states sequence -- decides nothing here
    near = (np.abs(dec) <= DECISION_REL * mdec) & np.isfinite(mdec) & (mdec > 0)
    ambiguous = np.any(near, axis=1)
    return np.asarray(outs).T, np.asarray(znext).T, np.asarray(mouts).T, np.asarray(mnext).T, ambiguous


