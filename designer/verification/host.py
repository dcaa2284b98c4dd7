"""The host target: the controller compiled into a shared library and loaded with ctypes."""

from __future__ import annotations

import ctypes

import numpy as np

from ..codegen.c import BACKEND as C
from ..codegen.c import struct_types
from ..ir import StepIR
from ..util.cc import compile_object, compile_shared, compiler_version
from .compare import compare
from .helpers import compare_helpers, helper_sources
from .manifest import Generated, load_generated
from .reference import preset
from .report import VerifyReport
from .sequences import verify_sequences

__all__ = ["CController", "verify_host", "open_controller", "load_reference"]


class CController:
    """The compiled C controller behind the same step() as the Python reference."""

    def __init__(self, lib_path, ir: StepIR):
        self.lib_path, self.ir = lib_path, ir
        self.lib = ctypes.CDLL(str(lib_path))
        name = ir.name
        self.name = name
        self.P, self.S, self.I, self.O = struct_types(ir)
        self.params, self.state, self.inp, self.out = self.P(), self.S(), self.I(), self.O()
        self._default = getattr(self.lib, f"{name}_params_default")
        self._init = getattr(self.lib, f"{name}_init")
        self._step = getattr(self.lib, f"{name}_step")
        for f in (self._default, self._init, self._step):
            f.restype = None
        self._default(ctypes.byref(self.params))
        self.outputs = [o.name for o in ir.outputs]
        self.input_names = [i.name for i in ir.inputs]
        self.reset()

    def reset(self):
        """The initial state (``<name>_init``) at the current parameters."""
        self._init(ctypes.byref(self.state), ctypes.byref(self.params))

    def retune(self) -> int:
        """After changing self.params: the C's <name>_retune -- 0, or the number of the first field
        it refused (then nothing changed)."""
        fn = getattr(self.lib, f"{self.name}_retune")
        fn.restype = ctypes.c_int
        return int(fn(ctypes.byref(self.state), ctypes.byref(self.params)))

    def params_check(self) -> int:
        """The C's <name>_params_check of self.params: 0, or the number of the first field outside
        its rule."""
        fn = getattr(self.lib, f"{self.name}_params_check")
        fn.restype = ctypes.c_int
        return int(fn(ctypes.byref(self.params)))

    def step_row(self, row):
        """One ``<name>_step`` on a row ``(x, y, xd, xd_dot, xd_ddot, ude_enable)``; the outputs in order."""
        for n, v in zip(self.input_names, row):
            setattr(self.inp, n, int(v) if n == "ude_enable" else float(v))
        self._step(ctypes.byref(self.state), ctypes.byref(self.params), ctypes.byref(self.inp), ctypes.byref(self.out))
        return [getattr(self.out, o) for o in self.outputs]

    def run(self, inputs):
        """The rows from the initial state; one row of outputs per input row."""
        self.reset()
        return np.array([self.step_row(r) for r in inputs])

    def run_with_states(self, inputs, state_names, states=None):
        """``(outputs, after)``: the outputs and the state after each step (rows); with ``states``,
        each of its rows set before the step (NaN: keep)."""
        self.reset()
        outs, after = [], []
        for k, r in enumerate(inputs):
            if states is not None:
                preset(self.state, state_names, states[k])
            outs.append(self.step_row(r))
            after.append([getattr(self.state, n) for n in state_names])
        return np.array(outs), np.array(after).reshape(-1, len(state_names))

    def params_mismatch(self, ir: StepIR) -> list[str]:
        """The fields of ``<name>_params_default``'s struct that differ from the spec's values
        (the C's constants are part of what is verified)."""
        fresh = self.P()
        self._default(ctypes.byref(fresh))
        real = float if self.ir.dtype == "double" else (lambda v: float(np.float32(v)))
        return [p.name for p in ir.params if getattr(fresh, p.name) != real(p.value)]


def verify_host(gen: Generated) -> VerifyReport:
    """Compile the verified controller sources (in a private directory: nothing else in DIR can be
    picked up), load them, drive C, Python and the model with the same sequences, compare."""
    name = gen.spec.name
    seqs = verify_sequences(gen.model, gen.reference)
    lib = _controller_library(gen)
    isr = C.file("isr_source", name)
    if gen.has(isr):  # the fixed-rate entry builds cleanly too
        compile_object({n: gen.text(n) for n in (C.file("header", name), C.file("isr_header", name), isr)}, isr)
    cctl = CController(lib, gen.ir)
    snames = [st.name for st in gen.ir.states]
    runs = [cctl.run_with_states(seq.inputs, snames, seq.states) for seq in seqs]
    report = compare(gen.model, gen.ir, gen.reference, seqs, [o for o, _ in runs], "host", compiler_version(),
                     c_states=[st for _, st in runs], cctl=cctl)  # fmt: skip
    report.params_mismatch = cctl.params_mismatch(gen.ir)
    if gen.spec.precision != "float32":
        helpers = helper_sources(gen)
        if helpers is not None:
            hlib = compile_shared(helpers, f"the helper test of {C.file('source', name)}", libname=f"lib{name}_helpers",
                                  cache=False)  # fmt: skip
            report.helper_mismatch = compare_helpers(hlib, gen.reference, name, helpers)
    return report


def open_controller(out_dir) -> CController:
    """The controller of a generated directory, checked (:func:`~designer.verification.load_generated`),
    compiled with the strict flags and loaded: ``step_row``, ``run``, ``params``, ``state``."""
    gen = load_generated(out_dir)
    return CController(_controller_library(gen), gen.ir)


def _controller_library(gen: Generated):
    """The verified ``<name>.h``/``<name>.c`` compiled into a shared library (not cached)."""
    name = gen.spec.name
    header, source = C.file("header", name), C.file("source", name)
    return compile_shared({header: gen.text(header), source: gen.text(source)}, source, libname=f"lib{name}",
                          cache=False)  # fmt: skip


def load_reference(out_dir):
    """The Python reference module of a generated directory, from its checked text."""
    return load_generated(out_dir).reference
