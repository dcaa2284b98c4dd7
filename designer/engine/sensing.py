"""The generated controller open loop on the reference, through the simulation's sensing path.

:class:`SensingRun` compiles the loop's own C -- the controller ``<name>.c`` and the world
``<name>_sim.c`` exactly as :class:`~designer.engine.Loop` prints them -- with the driver
``<name>_sensing.c`` (``templates/c/sensing.c.jinja``), which steps the controller with the true
position x_d(t) measured through the world's ``<name>_measure`` (the noise generator and, with
[io], the sensor, ADC and position map).  Every gain and world knob is a run-time parameter, as
in the closed loop: the differentiator's L or eps, ``noise`` and ``sensing`` change per run.
"""

from __future__ import annotations

import ctypes
import dataclasses

import numpy as np

from ..codegen.c import BACKEND as C
from ..util.cc import compile_shared
from .loop import Loop

__all__ = ["SensingRun", "SENSING_COLUMNS"]

#: the columns of a sensing run's log
SENSING_COLUMNS = ("t", "xd", "xd_dot", "xd_ddot", "x_meas", "y_hat")


class SensingRun:
    """The sensing-path driver of ``loop`` (a :class:`Loop` whose controller has a differentiator)."""

    def __init__(self, loop: Loop):
        self.loop = loop
        name = loop.spec.name
        sources = dict(loop.print_sources(structural=True))
        sim = C.file("sim", name)
        inc = f"{sim}.inc"  # built only through the driver, which includes it
        sources[inc] = sources.pop(sim)
        target = dataclasses.replace(loop.target(), meta={**loop.meta, "spec_sha256": "(structural)"})
        sources.update(C.tool("sensing", target, sim_source=inc))
        self.lib_path = compile_shared(sources, f"the sensing driver of {name}", libname=f"lib{name}_sensing")
        lib = ctypes.CDLL(str(self.lib_path))
        self._fn = getattr(lib, f"{name}_sensing_run")
        self._fn.restype = ctypes.c_long
        self._fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_ulonglong, ctypes.c_void_p]

    def run(self, n: int, params=None, world=None, seed=None) -> np.ndarray:
        """``n`` samples: one row per sample of :data:`SENSING_COLUMNS`.  ``params`` overrides
        controller parameters (``dif_L``, ``dif_eps`` ...), ``world`` the world's knobs (``noise``,
        ``sensing``, ``ref_scale``)."""
        P, W = self.loop._structs(params, world)
        log = np.zeros((n, len(SENSING_COLUMNS)))
        seed = int(self.loop.seed if seed is None else seed)
        rows = self._fn(ctypes.addressof(P), ctypes.addressof(W), n, seed, log.ctypes.data)
        return log[:rows]
