"""A compiled closed loop as a library and its run-time interface, without the symbolic model.

What :class:`designer.engine.Loop` compiles and runs, in a form that pickles small (the C
sources, the parameter and world names with their defaults, the log's columns): a sweep ships
it to Dask workers, which load the library from the shared compile cache or rebuild it from the
sources.  Every run keeps its state on the C stack, so threads may share one library.

:meth:`CompiledLoop.run_batch` runs many loops per call: the batch entry of
``templates/c/batch.c.jinja``, blocks of runs in vector lanes, each run bit for bit the run
:meth:`CompiledLoop.run_stats` makes alone (the same C functions, lane by lane; one definition of
the statistics and of the metrics made of them, :func:`run_metrics`).
"""

from __future__ import annotations

import ctypes
import math
import threading
import time
from pathlib import Path

import numpy as np

from ..codegen.c import BATCH_LANES, SIM_NSTATS
from ..errors import DesignerError
from ..util.cc import compile_shared, host_vector_flags

__all__ = ["BATCH_UNIFORM", "LANES", "PLANT_ERROR", "STATS", "CompiledLoop", "plant_error", "run_metrics"]

#: the entries of the statistics a stats run returns (``<name>_SIM_NSTATS`` in the C)
STATS = SIM_NSTATS
#: the narrowest block of the batch entry (:data:`designer.codegen.c.BATCH_LANES`): a batch of a
#: multiple of it fills every block
LANES = min(BATCH_LANES)
#: the derived column of a run's log: the plant's own position error x - x_d (the true position in
#: the controller's frame minus the reference), which every measured verdict judges -- never the
#: controller's output e1, which a faulting step reports as 0 and which carries the sensing path
PLANT_ERROR = "e1_plant"


def plant_error(log, columns) -> np.ndarray:
    """The plant's position error x - x_d of every row of ``log`` (columns named by ``columns``)."""
    col = {c: i for i, c in enumerate(columns)}
    return log[:, col["x"]] - log[:, col["xd"]]


#: the world parameters every run of one call of the batch entry shares (the time of a sample and
#: of its plant stages is the block's); :meth:`CompiledLoop.run_batch` groups other runs apart
BATCH_UNIFORM = ("Ts", "plant_substeps", "plant_rk4")


def run_metrics(stats, rows: int, n: int, band: float, ts: float) -> dict:
    """The metrics of one run from its C statistics ``stats`` (``<name>_stats_add``: STATS
    numbers) after ``rows`` of ``n`` samples at ``ts`` -- for :meth:`CompiledLoop.run_stats` and
    every run of :meth:`CompiledLoop.run_batch` alike."""
    tf = rows * ts
    last_out = int(stats[5])
    settling = 0.0 if last_out == 0 else (float(last_out) * ts if last_out <= int(0.95 * rows) else None)
    if stats[6] > 0:
        settling = None
    return {
        "l2": math.sqrt(stats[1] * ts / tf), "energy": stats[2] * ts, "max_abs_u": stats[3],
        "tv_u_per_s": stats[4] / tf, "settling_time": settling, "settling_band": float(band),
        "finite": bool(stats[7]) and rows == n, "samples": int(rows), "fault_samples": int(stats[6]),
        "max_abs_e1": stats[8], "max_abs_w_error": stats[9],
    }  # fmt: skip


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
    units : sequence of str, optional
        The translation units among ``sources`` (default every ``.c`` file; the batch entry
        includes the controller and the world).
    """

    def __init__(self, name, sources, real, param_defaults, world_defaults, columns, sample_time, seed, valve=False,
                 lib_path=None, units=None):  # fmt: skip
        self.name, self.sources, self.real = name, dict(sources), real
        self.units = tuple(units) if units is not None else None
        #: the host's flags the library was built with (a worker elsewhere rebuilds with its own)
        self.flags = host_vector_flags()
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
            self.flags = host_vector_flags()
            self.lib_path = compile_shared(self.sources, f"the closed loop of {self.name}", libname=f"lib{self.name}_loop",
                                           extra=self.flags, units=self.units)  # fmt: skip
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
            if entry == "sim_run_batch":  # (cp, pp, runs, n, ude_off_at, seeds, band, stats, rows)
                args = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_long, ctypes.c_double,
                        ctypes.c_void_p, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p]  # fmt: skip
            fn.argtypes = args + {"sim_run_cols": [ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p],
                                  "sim_run_stats": [ctypes.c_double, ctypes.c_void_p],
                                  "sim_run_batch": []}.get(entry, [ctypes.c_void_p])  # fmt: skip
            self._fns[entry] = fn
        return fn

    def __getstate__(self):  # a loop travels to a worker as its sources; the library is rebuilt there
        state = dict(self.__dict__)
        state["_fns"] = {}
        return state

    def __setstate__(self, state):
        self.__dict__.update(state)
        if self.lib_path is not None and (not self.lib_path.is_file() or self.flags != host_vector_flags()):
            self.lib_path = None  # not here, or built for another CPU: rebuilt for this one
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

    def run(self, n: int, cols=("t", PLANT_ERROR), params=None, world=None, ude_off_at=math.inf, seed=None,
            timed=False):  # fmt: skip
        """``n`` samples; returns the log of the columns ``cols`` (all columns for ``None``), one row
        per sample (fewer when the run stopped: a non-finite plant state or ``|x - x_d|`` above the
        ``abort_e1`` knob); with ``timed`` also the seconds spent in the C loop.  ``cols`` may name
        :data:`PLANT_ERROR`, the plant's x - x_d, derived from the ``x`` and ``xd`` columns.

        ``params`` overrides controller parameters (gains, limits, plant parameters of the
        compensation), ``world`` the world's (plant parameters, knobs, initial state)."""
        cols = self.columns if cols is None else tuple(cols)
        if PLANT_ERROR in cols:
            base = [c for c in cols if c != PLANT_ERROR]
            fetch = base + [c for c in ("x", "xd") if c not in base]
            raw, dt = self.run(n, fetch, params, world, ude_off_at, seed, timed=True)
            pos = {c: i for i, c in enumerate(fetch)}
            err = raw[:, pos["x"]] - raw[:, pos["xd"]]
            log = np.empty((len(raw), len(cols)))
            for j, c in enumerate(cols):
                log[:, j] = err if c == PLANT_ERROR else raw[:, pos[c]]
            return (log, dt) if timed else log
        P, W = self._structs(params, world)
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
        the full sample rate, plus the faulted samples, max |e1| and max |w - w_hat|.  Every figure
        of e1 is the plant's x - x_d (:data:`PLANT_ERROR`); a run with a faulted sample has not
        settled (the controller computed no u there)."""
        P, W = self._structs(params, world)
        stats = (ctypes.c_double * STATS)()
        seed = int(self.seed if seed is None else seed)
        rows = self._function("sim_run_stats")(ctypes.addressof(P), ctypes.addressof(W), n, float(ude_off_at), seed,
                                               float(band), ctypes.addressof(stats))  # fmt: skip
        return run_metrics(stats, rows, n, band, self.sample_time)

    def run_batch(self, n: int, band: float, params=None, worlds=None, seeds=None, ude_off_at=math.inf,
                  timed=False):  # fmt: skip
        """Many runs of ``n`` samples in one call: for each, the metrics :meth:`run_stats` returns
        for the same run alone -- bit for bit (the batch entry runs the same C, lane by lane).

        Parameters
        ----------
        n : int
            Samples of every run.
        band : float
            The settling band.
        params, worlds : sequence of dict, optional
            Run i's controller and world overrides (as ``params`` and ``world`` of :meth:`run_stats`);
            ``None`` entries, or no sequence, for the defaults.
        seeds : sequence of int, optional
            Run i's sensor-noise seed (default: the scenario's).
        ude_off_at : float
            As in :meth:`run_stats`, for every run.
        timed : bool
            Also return the seconds spent in the C batch entry.

        Returns
        -------
        list of dict
            One per run, in order; with ``timed``, ``(list, seconds)``.

        The number of runs is the length of the sequences given (equal lengths; one run when none
        is given).  Runs that differ in :data:`BATCH_UNIFORM` go to the C in separate calls.
        """
        lengths = {len(v) for v in (params, worlds, seeds) if v is not None}
        if len(lengths) > 1:
            raise ValueError(f"params, worlds and seeds of a batch must have one length, got {sorted(lengths)}")
        runs = lengths.pop() if lengths else 1
        P, W = self._batch_structs(runs, params, worlds)
        seed_array = np.array([self.seed if s is None else int(s) for s in (seeds or [None] * runs)], dtype=np.uint64)
        stats = np.zeros((runs, STATS))
        rows = np.zeros(runs, dtype=ctypes.c_long)
        uniform = W[:, [self.world_names.index(u) for u in BATCH_UNIFORM]]
        fn = self._function("sim_run_batch")
        seconds = 0.0
        for key in np.unique(uniform, axis=0):
            idx = np.flatnonzero((uniform == key).all(axis=1))
            Pg, Wg, Sg = (np.ascontiguousarray(a[idx]) for a in (P, W, seed_array))
            st, rw = np.zeros((len(idx), STATS)), np.zeros(len(idx), dtype=ctypes.c_long)
            t0 = time.perf_counter()
            done = fn(Pg.ctypes.data, Wg.ctypes.data, len(idx), n, float(ude_off_at), Sg.ctypes.data, float(band),
                      st.ctypes.data, rw.ctypes.data)  # fmt: skip
            seconds += time.perf_counter() - t0
            if done != len(idx):
                raise DesignerError(f"the batch entry of {self.name} refused {len(idx)} runs (code {done})")
            stats[idx], rows[idx] = st, rw
        out = [run_metrics(stats[i].tolist(), int(rows[i]), n, band, self.sample_time) for i in range(runs)]
        return (out, seconds) if timed else out

    def _batch_structs(self, runs, params, worlds):
        """``(P, W)``: the runs' parameter and world structs as rows of two arrays."""
        real = np.float32 if self.real == "float" else np.float64
        P = np.tile(np.array([self.param_defaults[k] for k in self.param_names], dtype=real), (runs, 1))
        W = np.tile(np.array([self.world_defaults[k] for k in self.world_names], dtype=np.float64), (runs, 1))
        for array, names, overrides in ((P, self.param_names, params), (W, self.world_names, worlds)):
            col = {k: j for j, k in enumerate(names)}
            for i, over in enumerate(overrides or ()):
                for k, v in (over or {}).items():
                    array[i, col[k]] = float(v)
        return P, W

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
