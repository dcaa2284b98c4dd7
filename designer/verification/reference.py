"""The generated Python reference, loaded from its verified text and stepped."""

from __future__ import annotations

import numpy as np

from ..codegen.python.load import load_reference

__all__ = ["load_reference", "run_python", "run_python_states", "preset"]


def run_python(ref, inputs):
    """The reference stepped over ``inputs`` from its initial state; one row of outputs per sample."""
    ctrl = ref.Controller()
    return np.array([list(ctrl.step(*r[:5], ude_enable=int(r[5]))) for r in inputs])


def preset(state, state_names, row) -> None:
    """Set the states of ``row`` (NaN: keep) on a state object (the reference's or the C's)."""
    for n, v in zip(state_names, row):
        if v == v:
            setattr(state, n, float(v))


def run_python_states(ref, inputs, state_names, states=None):
    """``(outputs, before, after)``: the reference stepped over ``inputs`` from its initial state,
    with the state before and after each step -- and, when ``states`` is given, each row of it
    set before the step (:func:`preset`)."""
    ctrl = ref.Controller()
    outs, before, after = [], [], []
    for k, r in enumerate(inputs):
        if states is not None:
            preset(ctrl.state, state_names, states[k])
        before.append([getattr(ctrl.state, n) for n in state_names])
        outs.append(list(ctrl.step(*r[:5], ude_enable=int(r[5]))))
        after.append([getattr(ctrl.state, n) for n in state_names])
    width = len(state_names)
    return np.array(outs), np.array(before).reshape(-1, width), np.array(after).reshape(-1, width)
