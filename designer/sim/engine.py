"""The simulation engine: generated C controller and generated C plant, the loop itself in C.

For each law the engine generates the controller exactly as ``designer generate`` does, plus
``<name>_sim.c`` (reference, true plant and the loop, printed from their symbolic definitions)
and its Python twin ``<name>_sim.py``; compiles the two C files into one shared library; and
runs the whole closed loop with a single ctypes call that fills a numpy log in place -- no
Python per sample.  The Python loop exists to cross-check the C one.
"""

from __future__ import annotations

import ctypes
import importlib.util
import math
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..codegen import c as cgen
from ..codegen.view import world_params
from ..codegen import python as pygen
from ..errors import DesignerError
from ..generate import build
from ..verify import compiler, output_names, struct_types
from .scenario import build_scenario

BASE_COLUMNS = ("t", "x", "y", "xd", "xd_dot", "xd_ddot", "w", "ude_enable", "x_meas", "u_plant", "w_ext")
SIM_CFLAGS = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off", "-fPIC", "-shared"]


@dataclass
class LawBuild:
    key: str
    spec: object
    model: object
    checks: list
    scenario: object
    columns: tuple
    dir: Path
    lib: Path | None = None


def prepare(key, spec, work_dir: Path, checks=True) -> LawBuild:
    """Generate and compile one law's controller and loop into ``work_dir/<key>/``."""
    b = build(spec, run_check=False)
    results = []
    if checks:
        from ..checks import run_checks

        results = run_checks(b.model)
    from ..generate import manifest
    from ..lower import lower

    ir = lower(b.model)
    scenario = build_scenario(spec)
    columns = BASE_COLUMNS + tuple(output_names(b.model))
    meta = {"version": __version__, "name": spec.name, "spec_sha256": spec.sha256}
    files = dict(cgen.generate(ir, meta))
    files.update(pygen.generate(ir, meta))
    if spec.io is not None:
        files.update(cgen.generate_isr(spec, ir, meta))
    files.update(cgen.generate_sim(scenario, ir, columns, meta))
    files.update(pygen.generate_sim(scenario, ir, columns, meta))
    files["manifest.json"] = manifest(spec, b.model, results, {k: v for k, v in files.items() if "_sim" not in k})
    d = Path(work_dir) / key
    d.mkdir(parents=True, exist_ok=True)
    for name, text in files.items():
        (d / name).write_text(text, encoding="utf-8")
    lb = LawBuild(key, spec, b.model, results, scenario, columns, d)
    lb.lib = _compile(lb)
    return lb


def _compile(lb: LawBuild) -> Path:
    name = lb.spec.name
    lib = lb.dir / f"lib{name}_sim.so"
    sources = [f"{name}.c", f"{name}_sim.c"] + ([f"{name}_isr.c"] if lb.scenario.valve else [])
    cmd = [compiler(), *SIM_CFLAGS, "-o", str(lib), *[str(lb.dir / f) for f in sources], "-lm"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        first = (res.stderr.strip().splitlines() or ["(no output)"])[0]
        raise DesignerError(f"compiling the simulation of {lb.key} failed: {first}")
    return lib


def _world_struct(lb: LawBuild):
    fields = [(n, ctypes.c_double) for n, _, _ in world_params(lb.scenario)]
    return type("WorldParams", (ctypes.Structure,), {"_fields_": fields})


class CLoop:
    """A compiled loop, loaded, with its parameter structs and its log allocated and paged in,
    so that :meth:`run` times nothing but the C loop."""

    def __init__(self, lb: LawBuild, n: int, ude_off_at=math.inf, params=None, entry="sim_run"):
        self.lb, self.n, self.off = lb, n, float(ude_off_at)
        self.seed = int(lb.spec.simulation.seed)
        self.lib = ctypes.CDLL(str(lb.lib))
        name = lb.spec.name
        P, _, _, _ = struct_types(lb.model)
        self.cp = P()
        getattr(self.lib, f"{name}_params_default")(ctypes.byref(self.cp))
        for k, v in (params or {}).items():
            setattr(self.cp, k, v)
        self.pp = _world_struct(lb)()
        getattr(self.lib, f"{name}_world_params_default")(ctypes.byref(self.pp))
        ncols = getattr(self.lib, f"{name}_sim_ncols")()
        if ncols != len(lb.columns):
            raise DesignerError(f"simulation of {lb.key}: {ncols} log columns, expected {len(lb.columns)}")
        self.log = np.empty((n, ncols))
        self.log.fill(0.0)  # fault the pages in now, not inside the timed loop
        self.fn = getattr(self.lib, f"{name}_{entry}")
        self.fn.restype = ctypes.c_long
        self.fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_long, ctypes.c_double, ctypes.c_ulonglong,
                            ctypes.c_void_p]  # fmt: skip

    def run(self):
        """Returns (log rows, seconds in the loop); ctypes releases the GIL for the call."""
        t0 = time.perf_counter()
        rows = self.fn(ctypes.addressof(self.cp), ctypes.addressof(self.pp), self.n, self.off, self.seed,
                       self.log.ctypes.data)  # fmt: skip
        return self.log[:rows], time.perf_counter() - t0


def run_c(lb: LawBuild, n: int, ude_off_at=math.inf, params=None):
    """The closed loop in C: returns (log of shape (rows, ncols), seconds spent in the loop)."""
    return CLoop(lb, n, ude_off_at, params).run()


def run_sil(lb: LawBuild, n: int, ude_off_at=math.inf):
    """Software in the loop: the generated ``<name>_isr()`` against the simulated rig ([io] only)."""
    if lb.spec.io is None:
        raise DesignerError("software in the loop needs an [io] section (the ISR is generated from it)")
    return CLoop(lb, n, ude_off_at, entry="sil_run").run()


def _load(path: Path, modname: str):
    spec = importlib.util.spec_from_file_location(modname, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def run_python(lb: LawBuild, n: int, ude_off_at=math.inf):
    """The same loop around the Python reference (slow; for cross-checking the C engine)."""
    name = lb.spec.name
    ref = _load(lb.dir / f"{name}_ref.py", f"_dsim_ref_{lb.key}_{id(lb)}")
    sim = _load(lb.dir / f"{name}_sim.py", f"_dsim_sim_{lb.key}_{id(lb)}")
    rows = sim.run(ref.Controller(), n, ude_off_at, seed=int(lb.spec.simulation.seed))
    return np.array(rows, dtype=float)


def samples(spec) -> int:
    return int(round(spec.simulation.duration / spec.sample_time))
