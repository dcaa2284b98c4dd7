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

import dataclasses
import math
import types
from pathlib import Path

import numpy as np

from ..codegen import Target
from ..codegen.c import BACKEND as C
from ..codegen.python import BACKEND as PY
from ..errors import DesignerError
from ..ir import Scenario, StepIR
from ..lowering import build_scenario, lower
from ..model import Model, build_model, discrete_system
from ..spec import Spec
from ..symbolic.names import LOG_COLUMNS
from .compiled import CompiledLoop

__all__ = ["Loop", "BASE_COLUMNS"]

#: the world's columns of a log, before the controller's outputs
BASE_COLUMNS = LOG_COLUMNS


class Loop(CompiledLoop):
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
            raise DesignerError("the spec has no [simulation] section (docs/spec.md lists its keys)")
        self.spec = spec
        self.model = model or build_model(spec)
        self.ir = ir or lower(self.model)
        self.scenario: Scenario = build_scenario(spec)
        ds = discrete_system(self.model)
        self.columns = BASE_COLUMNS + tuple(o.name for o in ds.outputs)
        self.meta = spec.meta
        # compiled from a print without the numbers (every run passes its parameters), so one library
        # serves every retune of a structure -- the cache key is the structure
        sources, units = self.library_sources()
        super().__init__(
            name=spec.name, sources=sources, real=self.ir.dtype,
            param_defaults={p.name: float(p.value) for p in self.ir.params},
            world_defaults={p.name: float(p.value) for p in self.scenario.world_params},
            columns=self.columns, sample_time=spec.sample_time, seed=int(self.scenario.seed), valve=self.scenario.valve,
            units=units,
        )  # fmt: skip
        if compile:
            self.compile()

    def portable(self) -> CompiledLoop:
        """The library and the run-time interface alone (no sympy objects): what a sweep ships
        to its workers."""
        return CompiledLoop(self.name, self.sources, self.real, self.param_defaults, self.world_defaults, self.columns,
                            self.sample_time, self.seed, self.valve, self.lib_path, self.units)  # fmt: skip

    def target(self, structural: bool = False) -> Target:
        """What the loop's files are printed from: the controller's step, the world and the log's
        columns (with the fixed-rate entry when the plant takes the valve volts); ``structural``:
        with every parameter default 0, as :meth:`print_sources` compiles it."""
        ir, sc = self.ir, self.scenario
        meta = self.meta
        if structural:
            ir = dataclasses.replace(ir, params=[dataclasses.replace(p, value=0.0) for p in ir.params])
            sc = dataclasses.replace(sc, world_params=[dataclasses.replace(p, value=0.0) for p in sc.world_params])
            meta = dict(meta, spec_sha256="(the structure of " + meta["name"] + ": every number is passed at run time)")
        return Target(ir, meta, sc.io if sc.valve else None, world=sc, columns=self.columns)

    def print_sources(self, structural: bool = False) -> dict[str, str]:
        """The loop's C: as ``designer generate`` prints it, or (``structural``) with every parameter
        default printed as 0 -- what is compiled, since every run passes its parameters."""
        target = self.target(structural)
        return {**C.artefacts(target), **C.tool("sim", target)}

    def library_sources(self) -> tuple[dict[str, str], tuple[str, ...]]:
        """``(sources, units)``: what the engine's library is built from -- the structural print
        and the batch entry ``<name>_sim_batch.c``, which includes ``<name>.c`` and
        ``<name>_sim.c`` (so those two are not units of their own; the fixed-rate entry is)."""
        files = self.print_sources(structural=True)
        files.update(C.tool("batch", self.target(structural=True)))
        included = {C.file("source", self.spec.name), C.file("sim", self.spec.name)}
        return files, tuple(n for n in files if n.endswith(".c") and n not in included)

    # ---- the Python twin
    def python_sources(self) -> dict[str, str]:
        """``<name>_ref.py`` and ``<name>_sim.py``: the same loop around the Python reference."""
        target = self.target()
        return {**PY.artefacts(target), **PY.tool("sim", target)}

    def python_modules(self):
        """``(reference, world)``: ``<name>_ref.py`` and ``<name>_sim.py`` as modules, executed from
        the text just printed (nothing is imported from a path)."""
        files = self.python_sources()
        name = self.spec.name
        ref = _module(files[PY.file("reference", name)], f"{name}_ref")
        sim = _module(files[PY.file("sim", name)], f"{name}_sim")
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
