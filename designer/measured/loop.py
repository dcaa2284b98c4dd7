"""One controller and its world as one compiled closed loop, run as often as the battery needs.

The loop is the generated controller (``<name>.c``, printed from the lowered step exactly as
``designer generate`` prints it) and the generated world (``<name>_sim.c``: reference, plant,
sensing path, the run-time knobs of :mod:`designer.sim.scenario`), compiled once into a shared
library (cached on disk, :mod:`designer.cc`).  Every gain, plant parameter and knob is a field of
a parameter struct, so a run with other numbers needs no new build; runs keep their state on
the C stack, so several threads may run one library at once (ctypes releases the GIL).
"""

from __future__ import annotations

import ctypes
import math
import threading

import numpy as np

from .. import __version__
from ..codegen import c as cgen
from ..codegen.view import world_params
from ..lower import lower
from ..model import build_model, discrete_system
from ..sim.scenario import build_scenario

__all__ = ["Loop", "BASE_COLUMNS"]

BASE_COLUMNS = ("t", "x", "y", "xd", "xd_dot", "xd_ddot", "w", "ude_enable", "x_meas", "u_plant", "w_ext")
_LOADED: dict = {}
_LOCK = threading.Lock()


class Loop:
    """The compiled closed loop of ``spec`` (its ``[simulation]`` is the world).

    Parameters
    ----------
    spec : designer.spec.Spec
        A spec with a ``[simulation]`` section (see :func:`designer.measured.world.nominal_world`).
    model, ir : optional
        The controller's model and lowered step, when the caller has them already.
    """

    def __init__(self, spec, model=None, ir=None):
        from ..cc import compile_shared

        self.spec = spec
        self.model = model or build_model(spec)
        self.ir = ir or lower(self.model)
        self.scenario = build_scenario(spec)
        ds = discrete_system(self.model)
        self.columns = BASE_COLUMNS + tuple(o for o, _, _ in ds.outputs)
        self.col = {c: i for i, c in enumerate(self.columns)}
        meta = {"version": __version__, "name": spec.name, "spec_sha256": spec.sha256}
        files = dict(cgen.generate(self.ir, meta))
        files.update(cgen.generate_sim(self.scenario, self.ir, self.columns, meta))
        if self.scenario.valve:
            files.update(cgen.generate_isr(spec, self.ir, meta))
        self.sources = files
        self.lib_path = compile_shared(files, f"the closed loop of {spec.name}", libname=f"lib{spec.name}_loop")
        self.param_names = [n for n, _, _ in self.ir.params]
        self.param_defaults = {n: float(v) for n, v, _ in self.ir.params}
        self.world_names = [n for n, _, _ in world_params(self.scenario)]
        self.world_defaults = {n: float(v) for n, v, _ in world_params(self.scenario)}
        self._fn = None

    # ---- the library, loaded once per process and path
    def _function(self):
        if self._fn is None:
            with _LOCK:
                lib = _LOADED.get(str(self.lib_path))
                if lib is None:
                    lib = _LOADED[str(self.lib_path)] = ctypes.CDLL(str(self.lib_path))
            fn = getattr(lib, f"{self.spec.name}_sim_run_cols")
            fn.restype = ctypes.c_long
            fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_double, ctypes.c_ulonglong,
                           ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]  # fmt: skip
            self._fn = fn
        return self._fn

    def __getstate__(self):  # a Loop travels to a worker as its sources; the library is rebuilt there
        state = dict(self.__dict__)
        state["_fn"] = None
        return state

    def __setstate__(self, state):
        from ..cc import compile_shared

        self.__dict__.update(state)
        if not self.lib_path.is_file():
            self.lib_path = compile_shared(self.sources, f"the closed loop of {self.spec.name}",
                                           libname=f"lib{self.spec.name}_loop")  # fmt: skip

    def samples(self, duration: float) -> int:
        return max(1, int(round(duration / self.spec.sample_time)))

    def run(self, n: int, cols=("t", "e1"), params=None, world=None, ude_off_at=math.inf, seed=None) -> np.ndarray:
        """``n`` samples; returns the log of the columns ``cols``, one row per sample (fewer when
        the run stopped: a non-finite plant state or ``|e1|`` above the ``abort_e1`` knob).

        ``params`` overrides controller parameters (gains, limits, plant parameters of the
        compensation), ``world`` the world's (plant parameters, knobs, initial state)."""
        real = ctypes.c_float if self.spec.precision == "float32" else ctypes.c_double
        P = (real * len(self.param_names))()
        for i, n_ in enumerate(self.param_names):
            P[i] = self.param_defaults[n_]
        for k, v in (params or {}).items():
            P[self.param_names.index(k)] = float(v)
        W = (ctypes.c_double * len(self.world_names))()
        for i, n_ in enumerate(self.world_names):
            W[i] = self.world_defaults[n_]
        for k, v in (world or {}).items():
            W[self.world_names.index(k)] = float(v)
        idx = np.array([self.col[c] for c in cols], dtype=np.int64)
        log = np.empty((n, len(cols)))
        rows = self._function()(ctypes.addressof(P), ctypes.addressof(W), n, float(ude_off_at),
                                int(self.spec.simulation.seed if seed is None else seed), len(cols),
                                idx.ctypes.data, log.ctypes.data)  # fmt: skip
        return log[:rows]
