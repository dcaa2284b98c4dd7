"""The closed loop of one controller and its world, compiled once and run as often as needed.

The loop is the generated controller (``<name>.c``, printed from the lowered step exactly as
``designer generate`` prints it) and the generated world (``<name>_sim.c``: reference, plant,
sensing path, the run-time knobs of :mod:`designer.symbolic.names`), compiled into one shared
library (cached on disk, :mod:`designer.util.cc`).  Every gain, plant parameter and knob is a
field of a parameter struct, so a run with other numbers needs no new build; a run keeps its
state on the C stack, so several threads may run one library at once (ctypes releases the GIL).
``designer simulate``, the measured battery, the claims and the sweeps all run loops through
this class; the Python twin ``<name>_sim.py`` (around the Python reference) cross-checks it.
"""

from __future__ import annotations

import ctypes
import dataclasses
import math
import threading
import time
import types
from pathlib import Path

import numpy as np

from .._version import __version__
from ..codegen import c as cgen
from ..codegen import python as pygen
from ..errors import DesignerError
from ..ir import Scenario, StepIR, build_scenario, lower
from ..model import Model, build_model, discrete_system
from ..spec import Spec
from ..util.cc import compile_shared

__all__ = ["Loop", "BASE_COLUMNS"]

#: the world's columns of a log, before the controller's outputs
BASE_COLUMNS = ("t", "x", "y", "xd", "xd_dot", "xd_ddot", "w", "ude_enable", "x_meas", "u_plant", "w_ext")
_LOADED: dict = {}
_LOCK = threading.Lock()


class Loop:
    """The compiled closed loop of ``spec`` (its ``[simulation]`` is the world).

    Parameters
    ----------
    spec : designer.spec.Spec
        A spec with a ``[simulation]`` section (see :func:`designer.model.nominal_world`).
    model, ir : optional
        The controller's model and lowered step, when the caller has them already.
    """

    def __init__(self, spec: Spec, model: Model | None = None, ir: StepIR | None = None, compile: bool = True):
        if spec.simulation is None:
            raise DesignerError("the spec has no [simulation] section (see the README for its keys)")
        self.spec = spec
        self.model = model or build_model(spec)
        self.ir = ir or lower(self.model)
        self.scenario: Scenario = build_scenario(spec)
        ds = discrete_system(self.model)
        self.columns = BASE_COLUMNS + tuple(o for o, _, _ in ds.outputs)
        self.col = {c: i for i, c in enumerate(self.columns)}
        self.meta = {"version": __version__, "name": spec.name, "spec_sha256": spec.sha256}
        # compiled from a print without the numbers (every run passes its parameters), so one library
        # serves every retune of a structure -- the cache key is the structure
        self.sources = self.print_sources(structural=True)
        self.lib_path = None
        if compile:
            self.compile()
        self.param_names = [n for n, _, _ in self.ir.params]
        self.param_defaults = {n: float(v) for n, v, _ in self.ir.params}
        self.world_names = [n for n, _, _ in self.scenario.world_params]
        self.world_defaults = {n: float(v) for n, v, _ in self.scenario.world_params}
        self._fns = {}

    def print_sources(self, structural: bool = False) -> dict[str, str]:
        """The loop's C: as ``designer generate`` prints it, or (``structural``) with every parameter
        default printed as 0 -- what is compiled, since every run passes its parameters."""
        ir, sc = self.ir, self.scenario
        meta = self.meta
        if structural:
            ir = dataclasses.replace(ir, params=[(n, 0.0, d) for n, _, d in ir.params])
            sc = dataclasses.replace(sc, world_params=[(n, 0.0, d) for n, _, d in sc.world_params])
            meta = dict(meta, spec_sha256="(the structure of " + meta["name"] + ": every number is passed at run time)")
        files = dict(cgen.generate(ir, meta))
        files.update(cgen.generate_sim(sc, ir, self.columns, meta))
        if sc.valve:
            files.update(cgen.generate_isr(ir, meta, sc.io))
        return files

    def compile(self) -> "Loop":
        """Build (or take from the cache) the shared library; the compiler runs outside the GIL, so
        several loops compile at once from a thread pool."""
        if self.lib_path is None:
            self.lib_path = compile_shared(self.sources, f"the closed loop of {self.spec.name}",
                                           libname=f"lib{self.spec.name}_loop")  # fmt: skip
        return self

    # ---- the library, loaded once per process and path
    def _function(self, entry="sim_run_cols"):
        fn = self._fns.get(entry)
        if fn is None:
            with _LOCK:
                lib = _LOADED.get(str(self.lib_path))
                if lib is None:
                    lib = _LOADED[str(self.lib_path)] = ctypes.CDLL(str(self.lib_path))
            fn = getattr(lib, f"{self.spec.name}_{entry}")
            fn.restype = ctypes.c_long
            args = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_double, ctypes.c_ulonglong]
            fn.argtypes = args + ([ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p] if entry == "sim_run_cols"
                                  else [ctypes.c_void_p])  # fmt: skip
            self._fns[entry] = fn
        return fn

    def __getstate__(self):  # a Loop travels to a worker as its sources; the library is rebuilt there
        state = dict(self.__dict__)
        state["_fns"] = {}
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self.lib_path is not None and not self.lib_path.is_file():
            self.lib_path = None
            self.compile()

    def samples(self, duration: float) -> int:
        """The number of samples of a run of ``duration`` seconds at the spec's Ts."""
        return max(1, int(round(duration / self.spec.sample_time)))

    def _structs(self, params, world):
        real = cgen.real_ctype(self.ir)
        P = (real * len(self.param_names))()
        for i, n in enumerate(self.param_names):
            P[i] = self.param_defaults[n]
        for k, v in (params or {}).items():
            P[self.param_names.index(k)] = float(v)
        W = (ctypes.c_double * len(self.world_names))()
        for i, n in enumerate(self.world_names):
            W[i] = self.world_defaults[n]
        for k, v in (world or {}).items():
            W[self.world_names.index(k)] = float(v)
        return P, W

    def run(self, n: int, cols=("t", "e1"), params=None, world=None, ude_off_at=math.inf, seed=None,
            timed=False):  # fmt: skip
        """``n`` samples; returns the log of the columns ``cols`` (all columns for ``None``), one row
        per sample (fewer when the run stopped: a non-finite plant state or ``|e1|`` above the
        ``abort_e1`` knob); with ``timed`` also the seconds spent in the C loop.

        ``params`` overrides controller parameters (gains, limits, plant parameters of the
        compensation), ``world`` the world's (plant parameters, knobs, initial state)."""
        P, W = self._structs(params, world)
        cols = self.columns if cols is None else tuple(cols)
        idx = np.array([self.col[c] for c in cols], dtype=np.int64)
        log = np.zeros((n, len(cols)))  # zeroed now: the pages are faulted in outside the timed loop
        seed = int(self.scenario.seed if seed is None else seed)
        t0 = time.perf_counter()
        rows = self._function()(ctypes.addressof(P), ctypes.addressof(W), n, float(ude_off_at), seed, len(cols),
                                idx.ctypes.data, log.ctypes.data)  # fmt: skip
        dt = time.perf_counter() - t0
        return (log[:rows], dt) if timed else log[:rows]

    def run_sil(self, n: int, ude_off_at=math.inf):
        """Software in the loop: the generated ``<name>_isr()`` against the simulated rig (every
        column; the rig's world only)."""
        if not self.scenario.valve:
            raise DesignerError("software in the loop needs the rig's world (plant_model = \"pneumatic\" and [io])")
        P, W = self._structs(None, None)
        log = np.zeros((n, len(self.columns)))
        rows = self._function("sil_run")(ctypes.addressof(P), ctypes.addressof(W), n, float(ude_off_at),
                                         int(self.scenario.seed), log.ctypes.data)  # fmt: skip
        return log[:rows]

    # ---- the Python twin
    def python_sources(self) -> dict[str, str]:
        """``<name>_ref.py`` and ``<name>_sim.py``: the same loop around the Python reference."""
        files = dict(pygen.generate(self.ir, self.meta))
        files.update(pygen.generate_sim(self.scenario, self.ir, self.columns, self.meta))
        return files

    def python_modules(self):
        """``(reference, world)``: ``<name>_ref.py`` and ``<name>_sim.py`` as modules, executed from
        the text just printed (nothing is imported from a path)."""
        files = self.python_sources()
        ref = _module(files[f"{self.spec.name}_ref.py"], f"{self.spec.name}_ref")
        sim = _module(files[f"{self.spec.name}_sim.py"], f"{self.spec.name}_sim")
        return ref, sim

    def run_python(self, n: int, ude_off_at=math.inf, world=None):
        """The loop around the Python reference (slow: for cross-checking the C engine); every
        column, as :meth:`run` with ``cols=None``."""
        ref, sim = self.python_modules()
        rows = sim.run(ref.Controller(), n, ude_off_at, seed=int(self.scenario.seed), **(world or {}))
        return np.array(rows, dtype=float)

    def write(self, out_dir) -> Path:
        """The loop's C and Python sources into ``out_dir`` (for a reader; nothing runs from there)."""
        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        for name, text in {**self.print_sources(structural=False), **self.python_sources()}.items():
            (d / name).write_text(text, encoding="utf-8")
        return d


def _module(text: str, name: str):
    mod = types.ModuleType(f"_designer_{name}")
    exec(compile(text, f"{name}.py", "exec"), mod.__dict__)  # noqa: S102 - code we just generated
    return mod
