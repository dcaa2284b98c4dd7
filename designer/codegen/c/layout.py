"""The C ABI of a generated controller: ctypes layouts of its four structs, from the IR it was
printed from (the header's field order: params; states, the parameters' copies, the derived values
and the controller's own fault; inputs; outputs)."""

from __future__ import annotations

import ctypes

from ...ir import StepIR
from ...symbolic.names import CONFIG_FAULT_FIELD

__all__ = ["struct_types", "real_ctype"]


def real_ctype(ir: StepIR):
    """The ctypes type of the controller's reals (``float`` for a float32 build)."""
    return ctypes.c_float if ir.dtype == "float" else ctypes.c_double


def struct_types(ir: StepIR):
    """``(Params, State, In, Out)`` ctypes structures of the controller printed from ``ir``."""
    real = real_ctype(ir)
    ct = lambda kind: ctypes.c_int if kind == "int" else real  # noqa: E731
    mk = lambda n, fields: type(n, (ctypes.Structure,), {"_fields_": fields})  # noqa: E731
    params = mk("Params", [(p.name, real) for p in ir.params])
    # the header's order: the states, the parameters' validated copies, the derived values, the
    # controller's own fault
    states = mk("State", [(st.name, real) for st in ir.states] + [(p.name, real) for p in ir.params]
                + [(d.name, real) for d in ir.derived] + [(CONFIG_FAULT_FIELD, ctypes.c_int)])  # fmt: skip
    ins = mk("In", [(i.name, ct(i.ctype)) for i in ir.inputs])
    outs = mk("Out", [(o.name, ct(ir.output_types.get(o.name, "real"))) for o in ir.outputs])
    return params, states, ins, outs
