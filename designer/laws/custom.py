"""``law = "custom"``: a law written in the spec.

The spec's ``[controller.gains]``, ``[controller.states]`` and ``[controller.signals]`` (parsed
by :mod:`designer.spec.custom` with the spec's safe expression parser) become a
:class:`CustomDefinition`: sympy expressions over the inputs, the errors ``e1``, ``e2``, the
applied command ``u``, the nominal plant parameters, the gains, the states and the other
signals.  :class:`CustomLaw` builds the law's parts from it exactly as a built-in law builds
its own, so the model adds the compensation (2), the saturation and the fault guard, and the
lowering, both printers, verify, the battery, the sweep and the FMU take it as any law.

A gain's symbol carries the sign of its value (positive, negative): the proofs of a custom law
(its Lyapunov candidate) may rely on it, and the check says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import sympy as sp

from .base import Law, LawParts, LawRecord, Param, State, signal

__all__ = ["LAW", "CustomDefinition", "CustomLaw", "CustomRecord", "gain_symbol"]


def gain_symbol(name: str, value: float) -> sp.Symbol:
    """A custom gain's symbol: positive, negative or (for 0) real, as its value is."""
    if value > 0:
        return sp.Symbol(name, positive=True)
    if value < 0:
        return sp.Symbol(name, negative=True)
    return sp.Symbol(name, real=True)


@dataclass(frozen=True)
class CustomDefinition:
    """The structure of a custom law: its gains' names and signs, its states (name, rate, init)
    and signals (name, expression), in the spec's order, and an optional Lyapunov candidate.

    ``texts`` keeps each expression as the spec wrote it, ``((key path under [controller], text),
    ...)`` -- ``("signals", name)``, ``("states", name, "rate")``, ``("lyapunov", "V")`` -- so that
    :meth:`CustomLaw.to_table` gives the spec's own text back; it is not part of the structure."""

    gains: tuple  # (name, sign) with sign in (-1, 0, 1)
    states: tuple  # (name, rate: sp.Expr, init: float)
    signals: tuple  # (name, expr: sp.Expr)
    lyapunov: sp.Expr | None = None
    texts: tuple = field(default=(), compare=False)

    def __repr__(self):  # the structure key of the proof cache: exact, assumptions included
        return "CustomDefinition(" + repr((self.gains, [(n, sp.srepr(r), i) for n, r, i in self.states],
                                           [(n, sp.srepr(e)) for n, e in self.signals],
                                           sp.srepr(self.lyapunov) if self.lyapunov is not None else None)) + ")"

    @property
    def names(self) -> tuple:
        """Every name the definition introduces: gains, states, signals."""
        return tuple(n for n, _ in self.gains) + tuple(n for n, _, _ in self.states) + tuple(n for n, _ in self.signals)


@dataclass(frozen=True)
class CustomRecord(LawRecord):
    """What the custom law's checks read (:attr:`LawParts.record`): the definition and its Lyapunov
    candidate over the context's symbols (None when the spec gives none)."""

    definition: CustomDefinition
    lyapunov: sp.Expr | None


class CustomLaw(Law):
    """A law whose gains, states and signals the spec writes (module docstring)."""

    key = "custom"
    title = "custom law"
    gains = ()
    defaults = {}
    #: the gains' values are numbers; the definition is the structure
    structural = ("definition",)
    gain_tables = (("controller", "gains"),)

    def parse(self, table):  # pragma: no cover - the spec layer parses a custom law (designer.spec.custom)
        """A custom law is parsed by :func:`designer.spec.custom.parse_custom`, with the expression parser."""
        raise TypeError("law = 'custom' is parsed by designer.spec.custom.parse_custom")

    def configurations(self) -> list[dict]:
        """None: a custom law's names are the spec's own (checked against the interface there)."""
        return []

    def to_table(self, values: dict) -> dict:
        """The ``[controller]`` tables (without ``law``) that :func:`designer.spec.custom.parse_custom`
        reads back to ``values``: the gains at ``values``' numbers, the states, signals and Lyapunov
        candidate as the spec wrote them.

        Raises
        ------
        ValueError
            The definition was not read from a spec (it has no texts to write).
        """
        d: CustomDefinition = values["definition"]
        texts = dict(d.texts)
        wanted = [("signals", n) for n, _ in d.signals] + [("states", n, "rate") for n, _, _ in d.states]
        wanted += [("lyapunov", "V")] if d.lyapunov is not None else []
        missing = [".".join(k) for k in wanted if k not in texts]
        if missing:
            raise ValueError(f"the custom law's definition has no spec text for {', '.join(missing)}")
        table = {}
        if d.gains:
            table["gains"] = {n: values[n] for n, _ in d.gains}
        if d.states:
            table["states"] = {n: {"rate": texts[("states", n, "rate")], "init": init} for n, _, init in d.states}
        table["signals"] = {n: texts[("signals", n)] for n, _ in d.signals}
        if d.lyapunov is not None:
            table["lyapunov"] = {"V": texts[("lyapunov", "V")]}
        return table

    def symbols(self, values: dict) -> dict:
        """``{gain name: symbol}`` with the sign of each value."""
        d = values["definition"]
        return {n: gain_symbol(n, values[n]) for n, _ in d.gains}

    def params(self, values: dict) -> list[Param]:
        """The gains as run-time parameters, in the spec's order."""
        sym = self.symbols(values)
        return [Param(n, sym[n], values[n], "custom gain (sign fixed by the spec)") for n, _ in values["definition"].gains]

    def describe(self, values: dict) -> str:
        """``"custom law, rho = 50, beta = 1"``."""
        return ", ".join([self.title] + [f"{n} = {values[n]:g}" for n, _ in values["definition"].gains])

    def build(self, ctx, values):
        """The law's parts in ``ctx``: the spec's expressions with the context's symbols."""
        d: CustomDefinition = values["definition"]
        r = lambda n: sp.Symbol(n, real=True)  # noqa: E731
        # the parser wrote the measurements and errors as plain real symbols; the context may differ
        # (with a [differentiator] y is the estimate y_hat)
        rename = {r("x"): ctx.x, r("y"): ctx.y, r("xd_ddot"): ctx.xd_ddot, r("ude_enable"): ctx.ude_enable,
                  r("e1"): ctx.e1, r("e2"): ctx.e2, r("u"): ctx.u}  # fmt: skip
        signals = [signal(n, e.xreplace(rename), f"custom signal {n}") for n, e in d.signals]
        states = [State(n, r(n), sp.Float(init), f"custom state {n}", rate=rate.xreplace(rename))
                  for n, rate, init in d.states]  # fmt: skip
        outputs = [n for n, _ in d.signals if n not in ("sigma", "w_hat")]
        lyapunov = None if d.lyapunov is None else d.lyapunov.xreplace(rename)
        return LawParts(title=self.describe(values), params=self.params(values), signals=signals, states=states,
                        outputs=outputs, record=CustomRecord(d, lyapunov))  # fmt: skip


LAW = CustomLaw()
