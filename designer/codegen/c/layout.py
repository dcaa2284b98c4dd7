"""The C ABI of a generated controller: ctypes layouts of its four structs, from the IR it was
printed from (the header's field order: params, states then the derived values, inputs, outputs)."""

from __future__ import annotations

import ctypes

from ...ir import StepIR

__all__ = ["struct_types", "real_ctype"]


def real_ctype(ir: StepIR):
    """The ctypes type of the controller's reals (``float`` for a float32 build)."""
    return ctypes.c_float if ir.dtype == "float" else ctypes.c_double


def struct_types(ir: StepIR):
    """``(Params, State, In, Out)`` ctypes structures of the controller printed from ``ir``."""
    real = real_ctype(ir)
    ct = lambda kind: ctypes.c_int if kind == "int" else real  # noqa: E731
    mk = lambda n, fields: type(n, (ctypes.Structure,), {"_fields_": fields})  # noqa: E731
    params = mk("Params", [(n, real) for n, _, _ in ir.params])
    states = mk("State", [(n, real) for n, _, _ in ir.states] + [(n, real) for n, _, _ in ir.derived]
                or [("unused", ctypes.c_int)])  # fmt: skip
    ins = mk("In", [(n, ct(c)) for n, c, _ in ir.inputs])
    outs = mk("Out", [(n, ct(ir.output_types.get(n, "real"))) for n, _, _ in ir.outputs])
    return params, states, ins, outs
