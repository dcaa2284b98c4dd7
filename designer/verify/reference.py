"""The generated Python reference, loaded from its verified text and stepped."""

from __future__ import annotations

import types

import numpy as np

__all__ = ["load_reference", "run_python", "run_python_with_states"]


def load_reference(text: str, name: str):
    """The module ``<name>_ref.py`` from its (hash-checked) text -- never imported from a path."""
    mod = types.ModuleType(f"_designer_ref_{name}")
    exec(compile(text, f"{name}_ref.py", "exec"), mod.__dict__)  # noqa: S102 - our own generated file, verified
    return mod


def run_python(ref, inputs):
    """The reference stepped over ``inputs`` from its initial state; one row of outputs per sample."""
    ctrl = ref.Controller()
    return np.array([list(ctrl.step(*r[:5], ude_enable=int(r[5]))) for r in inputs])


def run_python_with_states(ref, inputs, state_names):
    """As :func:`run_python`, with the state before each step and after the last one."""
    ctrl = ref.Controller()
    outs, states = [], []
    for r in inputs:
        states.append([getattr(ctrl.state, n) for n in state_names])
        outs.append(list(ctrl.step(*r[:5], ude_enable=int(r[5]))))
    states.append([getattr(ctrl.state, n) for n in state_names])
    return np.array(outs), np.array(states)
