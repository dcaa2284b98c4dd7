"""A derived error bound for the single-precision build: how far float32 C may be from the double
reference, sample by sample.

The lowered step (the very IR the C was printed from) is evaluated in double precision, and next
to every value a bound ``e`` on |float32 value - double value| is carried through the assignments
and across samples through the state -- a running error analysis in the style of interval
arithmetic centred on the double value:

* inputs, parameters and literals: rounding to float, ``u|v| + tiny`` (u = 2^-24, tiny = 2^-149
  covers underflow of subnormals);
* ``a + b + ...``: the operands' bounds plus one rounding per addition on the magnitudes;
* ``a * b``: ``|a| e_b + |b| e_a + e_a e_b`` (exact, not first order) plus one rounding;
* ``a / b``: ``(|a| e_b + |b| e_a) / (|b| (|b| - e_b))`` when ``e_b < |b|`` (else unbounded);
* the catalogue's functions by their rule (:mod:`designer.symbolic.catalogue`): monotone ones
  (signed and even powers, exp, log, sqrt, atan ...) by the image of the interval
  ``[v - e, v + e]`` -- no linearisation, so |e2|^(1/3) near e2 = 0 is bounded by its Hölder
  behaviour, not by an infinite derivative; cosh by the image of the interval's magnitudes; tan
  by its image between poles (unbounded across one); atan2 by the angle at the corners of the
  input rectangle (unbounded when it reaches the origin or the branch cut); sin, cos:
  Lipschitz 1; each plus 2 ulp for libm's float functions;
* ``sign``, ``Positive``, ``Select``: exact when the decision cannot change within the bound, else
  the full jump between the alternatives;
* ``Clamp``: 1-Lipschitz.

Carried across many samples through the state, such a bound grows geometrically (the triangle
inequality cannot use the stability of the recursion), so ``designer verify`` applies it one step
at a time: the float32 step starts from the double reference's state rounded to float, and every
output and next state must lie within the bound.  The free-running difference over a whole
sequence is measured and reported beside it.

It is rigorous under IEEE round-to-nearest float arithmetic, libm float functions within 2 ulp,
no overflow, and C evaluating each printed expression in float without contraction
(-ffp-contract=off) -- which the printers guarantee for the structure they emit.
"""

from __future__ import annotations

import math
from typing import ClassVar

import sympy as sp

from ..symbolic import Bounded, Cbrt, Clamp, Finite, Positive, Select, Sig
from ..symbolic.catalogue import BY_SYMPY

__all__ = ["ErrorBound", "U", "LIBM"]

U = 2.0**-24
TINY = 2.0**-149
LIBM = 2.0 * U  # float libm functions: within 2 ulp


def _round(mag):
    return U * mag + TINY


def _constant(e):
    """A number, pi or E as the C spells it: an integer below 2^24 exactly, any other value
    rounded once (a rational is printed as (p.0f/q.0f): one rounded division)."""
    v = float(e)
    if e.is_Rational and not e.is_Integer:
        return v, _round(abs(v))
    return v, (0.0 if v == int(v) and abs(v) < 2**24 else _round(abs(v)))


def _image(f, v, e):
    """Half-width bound of f over [v - e, v + e] around f(v), f monotone (either direction)."""
    try:
        fv = f(v)
        lo, hi = f(v - e), f(v + e)
    except (ValueError, OverflowError, ZeroDivisionError):
        return math.nan, math.inf
    return fv, max(abs(hi - fv), abs(fv - lo))


def _either(chosen, other):
    """``(value, bound)`` of ``chosen`` that also covers ``other``: where float may take either."""
    (a, ea), (b, eb) = chosen, other
    jump = abs(a - b) if math.isfinite(a) and math.isfinite(b) else math.inf
    return a, max(ea, eb) + jump


def _spow(v, a):
    return math.copysign(abs(v) ** a, v) if v != 0 else 0.0


def _libm(fv, img):
    """``(value, bound)`` of a float libm function: ``img``, the image of the argument's bound,
    plus the function's own 2 ulp."""
    return fv, img + LIBM * abs(fv) + TINY


def _atan2(args):
    """atan2 by the angle at the corners of the input rectangle (unbounded when it reaches the
    origin or the branch cut)."""
    (y, ey), (x, ex) = args
    v = math.atan2(y, x)
    if not (math.isfinite(v) and math.isfinite(ey) and math.isfinite(ex)):
        return math.nan, math.inf
    if (abs(x) <= ex and abs(y) <= ey) or (x - ex < 0 and abs(y) <= ey):
        return v, math.inf  # the rectangle reaches the origin or the branch cut
    corners = [math.atan2(y + a * ey, x + b * ex) for a in (-1, 1) for b in (-1, 1)]
    return v, max(abs(c - v) for c in corners) + LIBM * abs(v) + TINY


def _lipschitz1(impl, v, ev):
    return impl(v), ev + LIBM


def _monotone(impl, v, ev):
    return _libm(*_image(impl, v, ev))


def _even(impl, v, ev):
    """Decreasing, then increasing about 0: the magnitudes' image."""
    lo = 0.0 if abs(v) <= ev else abs(v) - ev
    try:
        fv = impl(v)
    except OverflowError:  # cosh beyond ~710: the double is inf, and so is the bound
        return math.inf, math.inf
    try:
        img = max(abs(impl(abs(v) + ev) - fv), abs(fv - impl(lo)))
    except OverflowError:
        img = math.inf
    return _libm(fv, img)


def _tan(impl, v, ev):
    """Monotone between poles (unbounded across one)."""
    k_lo, k_hi = math.floor((v - ev) / math.pi + 0.5), math.floor((v + ev) / math.pi + 0.5)
    if k_lo != k_hi:
        return impl(v), math.inf
    return _libm(*_image(impl, v, ev))


#: a one-argument catalogue function's ``bound`` -> its rule ``(impl, value, bound) -> (value, bound)``
_RULES = {"lipschitz1": _lipschitz1, "monotone": _monotone, "even": _even, "tan": _tan}


class ErrorBound:
    """Evaluate an IR step in double with error bounds; ``step(inputs) -> {output: (value, bound)}``."""

    def __init__(self, ir, params: dict):
        self.ir = ir
        self.params = {s: (float(params[s.name]), _round(abs(params[s.name])))
                       for s, kind in ir.kinds.items() if kind == "param"}  # fmt: skip
        self.state = {}
        self.reset()

    def reset(self):
        """Back to the initial state (and the derived values), each with its float rounding."""
        kinds = self.ir.kinds
        pmap = {s: self.params[s] for s in self.params}
        syms = {s.name: s for s in kinds}
        for st in self.ir.states:
            self.state[syms[st.name]] = self._ev(sp.sympify(st.init), pmap)
        # derived values: computed once in float by init/retune, each with its own rounding
        self.derived = {d.symbol: self._ev(d.expr, pmap) for d in self.ir.derived}

    def set_state(self, values: dict):
        """Start the next step from these (double) state values, each rounded to float once."""
        syms = {s.name: s for s in self.ir.kinds}
        for name, v in values.items():
            self.state[syms[name]] = (float(v), _round(abs(float(v))))

    def state_bound(self, name: str) -> float:
        """The bound on the state ``name`` after the last step, never below its own rounding."""
        v, err = self.state[next(s for s in self.ir.kinds if s.name == name)]
        return max(err, _round(abs(v))) if math.isfinite(v) else err

    def step(self, inputs: dict):
        """One step from ``inputs`` (name -> value): ``{output: (double value, bound on |float - double|)}``."""
        env = dict(self.params)
        syms = {s.name: s for s in self.ir.kinds}
        for name, value in inputs.items():
            v = float(value)
            env[syms[name]] = (v, 0.0 if name == "ude_enable" else _round(abs(v)))
        env.update(self.state)
        env.update(self.derived)
        for a in self.ir.body:
            env[a.symbol] = self._ev(a.expr, env)
        outs = {o.name: env[o.symbol] for o in self.ir.outputs}
        updates = {syms[u.state]: env[u.symbol] for u in self.ir.updates}
        if self.ir.guard is not None:
            fsym, hold = self.ir.guard.fault, self.ir.guard.hold
            held = {name: self._ev(sp.sympify(e), env) for name, e in hold.items()}
            fault, certain = env[fsym][0] != 0.0, env[fsym][1] == 0.0
            if not certain:  # float may take the other branch of the guard: either may come out
                pick = (lambda a, b: _either(b, a)) if fault else _either  # the double's branch first
                outs = {n: pick(v, held[n]) if n in held else v for n, v in outs.items()}
                updates = {s: pick(v, self.state[s]) for s, v in updates.items()}
            elif fault:  # a fault: held outputs, the state unchanged
                outs.update(held)
                updates = {}
        self.state.update(updates)
        # no bound is below the rounding of the value itself to float: the C holds a float
        return {n: (v, max(err, _round(abs(v)) if math.isfinite(v) else err)) for n, (v, err) in outs.items()}

    # ------------------------------------------------------------------ one node
    def _ev(self, e, env):
        if e.is_Symbol:
            return env[e]
        if e.is_Number or e in (sp.pi, sp.E):
            return _constant(e)
        if e.is_Add:
            return self._add(e, env)
        if e.is_Mul:
            return self._mul(e, env)
        if e.is_Pow:
            return self._pow(e, env)
        for cls, rule in self._NODES:
            if isinstance(e, cls):
                return rule(self, e, env)
        f = BY_SYMPY.get(e.func)
        if f is not None and f.printed == "call":
            return self._function(f, [self._ev(a, env) for a in e.args])
        raise ValueError(f"error bound: unsupported node {e.func.__name__}")

    def _add(self, e, env):
        vals = [self._ev(a, env) for a in e.args]
        v = sum(x for x, _ in vals)
        mag = sum(abs(x) + err for x, err in vals)
        return v, sum(err for _, err in vals) + (len(vals) - 1) * _round(mag)

    def _mul(self, e, env):
        v, err = self._ev(e.args[0], env)
        for a in e.args[1:]:
            if a.is_Pow and a.exp == -1:
                bv, be = self._ev(a.base, env)
                v, err = self._div(v, err, bv, be)
                continue
            bv, be = self._ev(a, env)
            nv = v * bv
            err = abs(v) * be + abs(bv) * err + err * be + _round((abs(v) + err) * (abs(bv) + be))
            v = nv
        return v, err

    def _sig(self, e, env):
        (v, ev), (a, ea) = self._ev(e.args[0], env), self._ev(e.args[1], env)
        fv, img = _image(lambda t: _spow(t, a), v, ev)
        da = abs(fv * math.log(abs(v))) * ea if v != 0 else 0.0  # the exponent's own rounding
        return fv, img + da + LIBM * abs(fv) + TINY

    def _abs(self, e, env):
        v, ev = self._ev(e.args[0], env)
        return abs(v), ev

    def _sign(self, e, env):
        v, ev = self._ev(e.args[0], env)
        s = float((v > 0) - (v < 0))
        return s, (0.0 if abs(v) > ev or ev == 0.0 else 2.0)

    def _clamp(self, e, env):
        (v, ev), (lo, elo), (hi, ehi) = (self._ev(a, env) for a in e.args)
        return min(max(v, lo), hi), max(ev, elo, ehi)

    def _select(self, e, env):
        c = e.args[0]
        flag, certain = self._decide(c, env)
        (a, ea), (b, eb) = self._ev(e.args[1], env), self._ev(e.args[2], env)
        chosen = (a, ea) if flag else (b, eb)
        if certain:
            return chosen
        return chosen[0], max(ea, eb) + abs(a - b)

    def _flag(self, e, env):
        """Finite, Bounded, Positive: 0 or 1, exact when float32 must decide the same."""
        flag, certain = self._decide(e, env)
        return float(flag), (0.0 if certain else 1.0)

    def _cbrt(self, e, env):  # cbrtf in single precision
        v, ev = self._ev(e.args[0], env)
        fv, img = _image(math.cbrt, v, ev)
        return fv, img + LIBM * abs(fv) + TINY

    #: node class -> its rule, tried in this order after the arithmetic (a catalogue call last)
    _NODES: ClassVar[tuple] = ((Sig, _sig), (sp.Abs, _abs), (sp.sign, _sign), (Clamp, _clamp), (Select, _select),
                               ((Finite, Bounded, Positive), _flag), (Cbrt, _cbrt))  # fmt: skip

    def _function(self, f, args):
        """A catalogue function by its float32 rule (module docstring); ``args``: (value, bound)."""
        impl = getattr(math, f.name)
        if f.bound == "atan2":
            return _atan2(args)
        ((v, ev),) = args
        if not (math.isfinite(v) and math.isfinite(ev)):
            return math.nan, math.inf
        rule = _RULES.get(f.bound)
        if rule is None:
            raise ValueError(f"error bound: no rule {f.bound!r} for {f.name}")
        return rule(impl, v, ev)

    def _decide(self, c, env):
        """(flag, certain): the double decision, and whether float32 must take the same one."""
        if isinstance(c, Finite):
            # the double decides on its values; an unbounded error means float may decide otherwise
            vals = [self._ev(a, env) for a in c.args]
            return all(math.isfinite(v) for v, _ in vals), all(math.isfinite(err) for _, err in vals)
        if isinstance(c, Bounded):
            (m, em), *vals = [self._ev(a, env) for a in c.args]
            flag = all(abs(v) <= m for v, _ in vals)
            return flag, all(abs(abs(v) - m) > err + em for v, err in vals)
        if isinstance(c, Positive):
            v, ev = self._ev(c.args[0], env)
            return v > 0, abs(v) > ev or ev == 0.0
        v, ev = self._ev(c, env)
        return v != 0, ev == 0.0 or abs(v) > ev

    def _div(self, a, ea, b, eb):
        if not eb < abs(b):
            return (a / b if b != 0 else math.nan), math.inf
        q = a / b
        return q, (abs(a) * eb + abs(b) * ea) / (abs(b) * (abs(b) - eb)) + _round(abs(q) + ea / (abs(b) - eb))

    def _pow(self, e, env):
        b, x = e.base, e.exp
        if x == -1:
            bv, be = self._ev(b, env)
            return self._div(1.0, 0.0, bv, be)
        if x.is_Integer and 2 <= int(x) <= 4:  # printed as a product: int(x) - 1 roundings
            v, err = self._ev(b, env)
            n = int(x)
            val = v**n
            _, img = _image(lambda t: t**n if n % 2 else abs(t) ** n, v, err)
            return val, img + (n - 1) * _round((abs(v) + err) ** n)
        if x == sp.S.Half:
            v, err = self._ev(b, env)
            fv, img = _image(math.sqrt, v, min(err, abs(v)))
            return fv, img + _round(abs(fv))
        if isinstance(b, sp.Abs):  # pow(fabs(v), a): even in v, monotone in |v|
            (v, ev), (a, ea) = self._ev(b.args[0], env), self._ev(x, env)
            fv, img = _image(lambda t: abs(t) ** a, abs(v), ev) if abs(v) >= ev else (abs(v) ** a, (abs(v) + ev) ** a)
            da = abs(fv * math.log(abs(v))) * ea if v != 0 else 0.0
            return fv, img + da + LIBM * abs(fv) + TINY
        (v, ev), (a, ea) = self._ev(b, env), self._ev(x, env)
        if v > 0 and ev < v:
            fv, img = _image(lambda t: t**a, v, ev)
            return fv, img + abs(fv * math.log(v)) * ea + LIBM * abs(fv) + TINY
        return math.nan, math.inf
