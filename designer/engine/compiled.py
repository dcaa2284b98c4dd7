"""A compiled closed loop as a library and its run-time interface, without the symbolic model.

What :class:`designer.engine.Loop` compiles and runs, in a form that pickles small (the C
sources, the parameter and world names with their defaults, the log's columns): a sweep ships
it to Dask workers, which load the library from the shared compile cache or rebuild it from the
sources.  Every run keeps its state on the C stack, so threads may share one library.
"""

from __future__ import annotations

import ctypes
import math
import threading
import time
from pathlib import Path

import numpy as np

from ..errors import DesignerError
from ..util.cc import compile_shared

__all__ = ["CompiledLoop", "STATS"]

#: the entries of the statistics a stats run returns (``<name>_SIM_NSTATS`` in the C)
STATS = 10
_LOADED: dict = {}
_LOCK = threading.Lock()


class CompiledLoop:
    """The loop's library and run-time interface (see the module docstring).

    Parameters
    ----------
    name : str
        The spec's name, the prefix of the C symbols.
    sources : dict
        File name -> C text of the loop (the structural print: every number is passed at run time).
    real : str
        ``"double"`` or ``"float"``: the controller's reals.
    param_defaults, world_defaults : dict
        The controller's and the world's parameters, in struct order, with the spec's values.
    columns : tuple
        The columns of a full log.
    sample_time : float
    seed : int
        The sensor noise seed of the scenario.
    valve : bool
        The world is the rig's (``run_sil`` is available).
    lib_path : Path, optional
        An already built library.
    """

    def __init__(self, name, sources, real, param_defaults, world_defaults, columns, sample_time, seed, valve=False,
                 lib_path=None):  # fmt: skip
        self.name, self.sources, self.real = name, dict(sources), real
        self.param_defaults, self.world_defaults = dict(param_defaults), dict(world_defaults)
        self.param_names, self.world_names = list(self.param_defaults), list(self.world_defaults)
        self.columns = tuple(columns)
        self.col = {c: i for i, c in enumerate(self.columns)}
        self.sample_time, self.seed, self.valve = float(sample_time), int(seed), bool(valve)
        self.lib_path = Path(lib_path) if lib_path is not None else None
        self._fns = {}

    def compile(self) -> "CompiledLoop":
        """Build (or take from the cache) the shared library; the compiler runs outside the GIL, so
        several loops compile at once from a thread pool."""
        if self.lib_path is None:
            self.lib_path = compile_shared(self.sources, f"the closed loop of {self.name}",
                                           libname=f"lib{self.name}_loop")  # fmt: skip
        return self

    # ---- the library, loaded once per process and path
    def _function(self, entry="sim_run_cols"):
        fn = self._fns.get(entry)
        if fn is None:
            with _LOCK:
                lib = _LOADED.get(str(self.lib_path))
                if lib is None:
                    lib = _LOADED[str(self.lib_path)] = ctypes.CDLL(str(self.lib_path))
            fn = getattr(lib, f"{self.name}_{entry}")
            fn.restype = ctypes.c_long
            args = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_double, ctypes.c_ulonglong]
            fn.argtypes = args + {"sim_run_cols": [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p],
                                  "sim_run_stats": [ctypes.c_double, ctypes.c_void_p]}.get(entry, [ctypes.c_void_p])
            self._fns[entry] = fn
        return fn

    def __getstate__(self):  # a loop travels to a worker as its sources; the library is rebuilt there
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
        return max(1, int(round(duration / self.sample_time)))

    def _structs(self, params, world):
        real = ctypes.c_float if self.real == "float" else ctypes.c_double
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
        seed = int(self.seed if seed is None else seed)
        t0 = time.perf_counter()
        rows = self._function()(ctypes.addressof(P), ctypes.addressof(W), n, float(ude_off_at), seed, len(cols),
                                idx.ctypes.data, log.ctypes.data)  # fmt: skip
        dt = time.perf_counter() - t0
        return (log[:rows], dt) if timed else log[:rows]

    def run_stats(self, n: int, band: float, params=None, world=None, ude_off_at=math.inf, seed=None) -> dict:
        """``n`` samples without a log: the metrics of :func:`designer.sim.metrics.compute` (l2,
        energy, max |u|, TV(u)/s, settling time in ``band``, finiteness), computed in the C loop at
        the full sample rate, plus the faulted samples, max |e1| and max |w - w_hat|."""
        P, W = self._structs(params, world)
        stats = (ctypes.c_double * STATS)()
        seed = int(self.seed if seed is None else seed)
        rows = self._function("sim_run_stats")(ctypes.addressof(P), ctypes.addressof(W), n, float(ude_off_at), seed,
                                               float(band), ctypes.addressof(stats))  # fmt: skip
        ts = self.sample_time
        tf = rows * ts
        last_out = int(stats[5])
        settling = 0.0 if last_out == 0 else (float(last_out) * ts if last_out <= int(0.95 * rows) else None)
        return {
            "l2": math.sqrt(stats[1] * ts / tf), "energy": stats[2] * ts, "max_abs_u": stats[3],
            "tv_u_per_s": stats[4] / tf, "settling_time": settling, "settling_band": float(band),
            "finite": bool(stats[7]) and rows == n, "samples": int(rows), "fault_samples": int(stats[6]),
            "max_abs_e1": stats[8], "max_abs_w_error": stats[9],
        }  # fmt: skip

    def run_plant(self, u, world=None):
        """The plant alone, its input ``u[k]`` (a log's ``u_plant`` column) held over sample k:
        the true position (controller frame) at each sample, one per entry of ``u`` (fewer when
        it stopped being finite).  ``world`` overrides world parameters (``plant_substeps``,
        ``plant_rk4``, the plant's)."""
        _, W = self._structs(None, world)
        u = np.ascontiguousarray(u, dtype=float)
        x = np.zeros(len(u))
        fn = self._fns.get("plant_run")
        if fn is None:
            fn = self._function("sim_run")  # loads the library
            lib = _LOADED[str(self.lib_path)]
            fn = getattr(lib, f"{self.name}_plant_run")
            fn.restype = ctypes.c_long
            fn.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]
            self._fns["plant_run"] = fn
        rows = fn(ctypes.addressof(W), len(u), u.ctypes.data, x.ctypes.data)
        return x[:rows]

    def run_sil(self, n: int, ude_off_at=math.inf):
        """Software in the loop: the generated ``<name>_isr()`` against the simulated rig (every
        column; the rig's world only)."""
        if not self.valve:
            raise DesignerError("software in the loop needs the rig's world (plant_model = \"pneumatic\" and [io])")
        P, W = self._structs(None, None)
        log = np.zeros((n, len(self.columns)))
        rows = self._function("sil_run")(ctypes.addressof(P), ctypes.addressof(W), n, float(ude_off_at),
                                         int(self.seed), log.ctypes.data)  # fmt: skip
        return log[:rows]
