"""The C99 backend: the controller's ``<name>.h``/``<name>.c``, with [io] its fixed-rate entry
``<name>_isr.h``/``.c``; and, for the tools that run the C, the closed-loop world
``<name>_sim.c``, the test harness, the EVA driver, the soak driver, the helper test and the
sensing driver (:data:`~designer.codegen.c.artefacts.TOOLS`).

Config: the element type (``double``, or ``float`` for ``precision = "float32"``), which also
selects the f-suffixed literals and the float math functions.  No heap, no recursion, no
globals: every value that persists lives in the caller's ``<name>_state_t``.
"""

from __future__ import annotations

from ..backend import Backend, Target
from .artefacts import (BATCH_LANES, EXAMPLE_ROLES, FILES, HELPERS, IO_ROLES, SIM_NSTATS, TOOLS, generate, generate_batch,
                        generate_eva_driver, generate_example,
                        generate_harness, generate_helper_test, generate_isr, generate_sensing, generate_sim,
                        generate_soak)  # fmt: skip
from .layout import real_ctype, struct_types
from .printer import CPrinter

__all__ = ["BACKEND", "BATCH_LANES", "HELPERS", "SIM_NSTATS", "CBackend", "CPrinter", "real_ctype", "struct_types"]


def _world(target: Target, role: str):
    if target.world is None or not target.columns:
        raise ValueError(f"the C {role} file needs the simulated world and the log's columns (Target.world, .columns)")
    return target.world


class CBackend(Backend):
    """The C99 backend (module docstring)."""

    name = "c"
    templates = "c"
    files = FILES
    io_roles = IO_ROLES
    example_roles = EXAMPLE_ROLES
    tools = TOOLS

    def printer(self, names, dtype="double"):
        """A C printer for a symbol -> spelling map, in ``dtype`` (``double`` or ``float``)."""
        return CPrinter(names, "", dtype)

    def artefacts(self, target: Target) -> dict[str, str]:
        """``<name>.h`` and ``<name>.c``, with [io] ``<name>_isr.h``/``.c``, and for a design's
        target (:attr:`Target.example`) ``<name>_example.c``, ``CMakeLists.txt`` and ``Makefile``."""
        files = generate(target.ir, target.meta, target.rules)
        if target.io is not None:
            files.update(generate_isr(target.ir, target.meta, target.io))
        if target.example is not None:
            files.update(generate_example(target.ir, target.meta, target.example, target.io is not None))
        return files

    def tool(self, role: str, target: Target, **options) -> dict[str, str]:
        """A tool's C file for ``target``.

        Parameters
        ----------
        role : {"sim", "batch", "harness", "eva", "soak", "helpers_test", "sensing"}
            ``sim``: the closed-loop world around ``<name>_step`` (needs ``target.world`` and
            ``.columns``); ``batch``: the closed loop's batch entry, blocks of :data:`BATCH_LANES`
            runs, including ``<name>.c`` and ``<name>_sim.c`` (the same); ``soak``: the long-run
            driver including ``<name>_sim.c`` (the same);
            ``harness``: the stdin/stdout test harness; ``eva``: the Frama-C EVA driver;
            ``helpers_test``: the static math helpers exported for a test, with the options
            ``helpers`` (a subset of :data:`HELPERS`) and ``source`` (the include name of the
            controller's source); ``sensing``: the open loop through the world's sensing path,
            with the option ``sim_source`` (the include name of ``<name>_sim.c``; needs
            ``target.world``).
        target : designer.codegen.Target
        **options
            As listed for ``role``.

        Returns
        -------
        dict
            File name (:meth:`file` of ``role``) -> text.
        """
        ir, meta = target.ir, target.meta
        if role == "sim":
            return generate_sim(_world(target, role), ir, target.columns, meta)
        if role == "batch":
            return generate_batch(_world(target, role), ir, target.columns, meta)
        if role == "soak":
            return generate_soak(_world(target, role), ir, meta, target.columns)
        if role == "harness":
            return generate_harness(ir, meta)
        if role == "eva":
            return generate_eva_driver(ir, meta)
        if role == "helpers_test":
            return generate_helper_test(ir.name, meta, options["helpers"], options["source"])
        if role == "sensing":
            if target.world is None:
                raise ValueError("the C sensing file needs the simulated world (Target.world)")
            return generate_sensing(ir, meta, options["sim_source"], target.world.io is not None)
        return super().tool(role, target, **options)


BACKEND = CBackend()
