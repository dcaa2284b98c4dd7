"""The backend protocol: what a target language provides, and what it is handed.

A backend is a package under ``designer/codegen/<name>/`` with its printer (the shared
:class:`~designer.codegen.printer.StepPrinter` in that language's spelling), its templates under
``templates/<name>/`` and one :class:`Backend` object, registered in
:data:`designer.codegen.BACKENDS`.  It knows nothing of the spec, the model or the simulation: it
prints the lowered step of a :class:`Target`.

A backend declares its files, as a config declares its templates: ``files`` maps each role to
its file name over the design's ``{name}`` (``io_roles`` are written only when the spec has
[io]); from the declaration follow the files a design has (:meth:`Backend.file_names`), every
file some design of that name could have (:meth:`Backend.family`: what a regeneration removes and
``verify`` refuses as stale) and the file of one role (:meth:`Backend.file`, for the code that
compiles or loads a generated file).  ``tools`` declares, the same way, the files it prints on
request for the tools that run the code (:meth:`Backend.tool`); they are never part of a design.
"""

from __future__ import annotations

import abc
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

from ..ir import ExampleRun, IoSystems, Scenario, StepIR

__all__ = ["Backend", "Target"]


@dataclass(frozen=True)
class Target:
    """What a design's artefacts (and a tool's files) are printed from."""

    ir: StepIR  # the controller's lowered step
    meta: dict  # version, name, spec_sha256: the do-not-edit preamble (designer.spec.Spec.meta)
    io: IoSystems | None = None  # the [io] maps of the fixed-rate entry, when the spec has them
    world: Scenario | None = None  # the simulated world, for the closed-loop tools (sim, soak)
    columns: tuple = ()  # the closed loop's log columns, for the closed-loop tools
    #: what a run-time value of each parameter must satisfy (designer.symbolic.rules records, from
    #: designer.model.rules.param_rules): printed into <name>_params_check; none: finite only
    rules: tuple = ()
    #: the run of the design's example program and build files (a design's Target has it; a
    #: tool's loop does not, and gets no example files: :attr:`Backend.example_roles`)
    example: ExampleRun | None = None


class Backend(abc.ABC):
    """One target language (module docstring)."""

    #: the key in :data:`designer.codegen.BACKENDS`
    name: str
    #: its folder under templates/
    templates: str
    #: role -> file name over ``{name}``: every file :meth:`artefacts` may write
    files: Mapping[str, str]
    #: the roles of :attr:`files` written only for a spec with [io]
    io_roles: tuple[str, ...] = ()
    #: the roles of :attr:`files` written only for a target with an example run (a design's)
    example_roles: tuple[str, ...] = ()
    #: role -> file name over ``{name}`` of the files :meth:`tool` prints (none by default)
    tools: Mapping[str, str] = MappingProxyType({})

    def file(self, role: str, name: str) -> str:
        """The file name of ``role`` (of :attr:`files` or :attr:`tools`) for the design ``name``."""
        pattern = self.files.get(role) or self.tools.get(role)
        if pattern is None:
            raise ValueError(f"the {self.name} backend writes no {role!r} file (its roles: "
                           f"{', '.join([*self.files, *self.tools])})")  # fmt: skip
        return pattern.format(name=name)

    def file_names(self, name: str, io: bool, example: bool = True) -> tuple[str, ...]:
        """The files :meth:`artefacts` writes for the design ``name``, with or without [io], with
        or without the example program and build files (``example``: a design has them)."""
        return tuple(p.format(name=name) for role, p in self.files.items()
                     if (io or role not in self.io_roles) and (example or role not in self.example_roles))  # fmt: skip

    def family(self, name: str) -> tuple[str, ...]:
        """Every file some design named ``name`` has from this backend, whatever its [io]."""
        return tuple(p.format(name=name) for p in self.files.values())

    @abc.abstractmethod
    def printer(self, names: dict, dtype: str = "double"):
        """The expression printer for a symbol -> spelling map."""

    @abc.abstractmethod
    def artefacts(self, target: Target) -> dict[str, str]:
        """Every file this backend writes for a design: file name -> text (the names of
        :meth:`file_names`)."""

    def tool(self, role: str, target: Target, **options) -> dict[str, str]:
        """The file of the tool ``role`` (a key of :attr:`tools`) for ``target``: file name -> text.

        A backend without tools prints none; one with tools overrides this.
        """
        raise ValueError(f"the {self.name} backend prints no {role!r} tool file"
                       + (f" (its tools: {', '.join(self.tools)})" if self.tools else ""))  # fmt: skip
