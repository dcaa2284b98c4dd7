"""A law owns its knowledge (issue 25, item 1): where its gains sit in the spec, how its table is
written back, its estimator filter and its typed records live in ``designer/laws/``, and the rest
of the package asks the law instead of spelling a gain's name or a list of laws.

Two source rules, checked on the syntax trees:

* **No gain read by a string key outside designer/laws/.**  Every module under ``designer/``
  except ``designer/laws/`` is walked; a node is refused when its key is a string constant equal
  to a gain name of a registered law (:func:`gain_names`: each law's ``gain_names``, its
  ``structural`` keys, the keys of its parsed configurations and the sub-tables of its
  ``to_table``) and it reads a gain mapping.  The forms: ``m[KEY]`` (read, write or delete),
  ``m.get(KEY, ...)``, ``m.pop(KEY, ...)``, ``m.setdefault(KEY, ...)``, ``KEY in m`` and
  ``KEY not in m``.  A *gain mapping* ``m`` is a variable called one of :data:`GAIN_VARIABLES`
  (``gains``, ``values``, ``params``, ``g``, ...), an attribute called one of
  :data:`GAIN_ATTRIBUTES` (``spec.gains``, ``parts.info``, ``law.defaults``, ...), or a
  ``dict(...)`` built on the spot (``dict((p.name, p.value) for p in model.params)["beta"]``).
  Result documents (``res["design"]["T"]``, a grid point ``p["T"]``, a document's ``info``), and
  the plant's parameters (``v["beta"]``) are other mappings and are not read.  The law's own accessors take their place:
  :meth:`~designer.laws.Law.gain_record` (``record.rho``), :meth:`~designer.laws.Law.estimator_filter`
  (``filt.T``, ``filt.time_constant``, ``filt.params(T=...)``), ``LawParts.record``.
* **No list of law names written by hand outside the registry.**  Every module under
  ``designer/`` (but ``designer/laws/``), ``tests/``, ``tools/`` and ``benchmarks/``: a list,
  tuple or set literal of two or more string constants that are all law or variant keys of
  :mod:`designer.laws` is refused -- such a list is derived from ``LAWS`` / ``VARIANTS``.
"""

import ast
import math
import tomllib
from functools import cache

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT, make_spec, to_toml

from designer.checks import LAW_CHECKS, law_checks, no_checks
from designer.laws import LAWS, VARIANTS, LawContext
from designer.spec import load_spec, parse_spec
from designer.spec.edit import SCOPES

#: variables that hold a law's gains (or its run-time parameters, keyed by the gains' names)
GAIN_VARIABLES = frozenset({"gains", "values", "vals", "params", "g", "gain_values"})
#: attributes that do: ``spec.gains``, ``parts.info`` (what LawParts.record replaced), ``law.defaults``,
#: ``variant.forced``, ``loop.param_defaults``
GAIN_ATTRIBUTES = frozenset({"gains", "info", "params", "defaults", "forced", "param_defaults"})
#: what the law-knowledge rule walks, and what it leaves to the laws
PACKAGE = ROOT / "designer"
LAWS_PACKAGE = PACKAGE / "laws"
#: where the no-hand-written-law-list rule looks
LIST_ROOTS = (PACKAGE, ROOT / "tests", ROOT / "tools", ROOT / "benchmarks")


@cache
def custom_examples() -> tuple:
    """The specs of the custom-law examples: their gains are the spec's own (a custom law has no
    defaults)."""
    specs = (load_spec(p) for p in sorted(EXAMPLES.glob("*.toml")) if 'law = "custom"' in p.read_text())
    return tuple(s for s in specs if s.law == "custom")


def _tables(table: dict) -> set:
    """The names of the sub-tables of a ``[controller]`` table (``filter``)."""
    return {k for k, v in table.items() if isinstance(v, dict)} | {n for v in table.values() if isinstance(v, dict)
                                                                    for n in _tables(v)}  # fmt: skip


def value_sets(law) -> list[dict]:
    """The parsed gain sets of a law: its compare defaults and configurations, or (a custom law,
    which has neither) the gains of every custom example."""
    if law.defaults:
        return [law.default_gains(), *law.configurations()]
    return [s.gains for s in custom_examples() if s.law == law.key]


def gain_names() -> frozenset:
    """Every gain name of every registered law (module docstring)."""
    out = set()
    for law in LAWS.values():
        out |= set(law.gain_names) | set(getattr(law, "structural", ()))
        for values in value_sets(law) if law.defaults else []:
            out |= set(values) | _tables(law.to_table(values))
    return frozenset(out)


def _is_gain_mapping(node) -> bool:
    if isinstance(node, ast.Call):
        return isinstance(node.func, ast.Name) and node.func.id == "dict"
    if isinstance(node, ast.Name):
        return node.id in GAIN_VARIABLES
    return isinstance(node, ast.Attribute) and node.attr in GAIN_ATTRIBUTES


def _keyed_reads(tree):
    """``(node, key, mapping)`` of every string-keyed access in ``tree`` of the forms the rule names."""
    for node in ast.walk(tree):
        if isinstance(node, ast.Subscript) and isinstance(node.slice, ast.Constant):
            yield node, node.slice.value, node.value
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr in ("get", "pop", "setdefault") and node.args and isinstance(node.args[0], ast.Constant)):
            yield node, node.args[0].value, node.func.value
        elif (isinstance(node, ast.Compare) and isinstance(node.left, ast.Constant) and len(node.ops) == 1
              and isinstance(node.ops[0], (ast.In, ast.NotIn))):
            yield node, node.left.value, node.comparators[0]


def gain_reads(source: str, names=None) -> list[str]:
    """The offending reads of ``source`` (module docstring), as ``"line: code"``."""
    names = gain_names() if names is None else names
    return [f"{node.lineno}: {ast.unparse(node)}" for node, key, mapping in _keyed_reads(ast.parse(source))
            if isinstance(key, str) and key in names and _is_gain_mapping(mapping)]


def law_lists(source: str) -> list[str]:
    """The hand-written lists of law names in ``source`` (module docstring), as ``"line: code"``."""
    keys = set(LAWS) | {v.key for v in VARIANTS}
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, (ast.List, ast.Tuple, ast.Set)) and len(node.elts) >= 2 and all(
                isinstance(e, ast.Constant) and isinstance(e.value, str) and e.value in keys for e in node.elts):
            out.append(f"{node.lineno}: {ast.unparse(node)}")
    return out


def _modules(roots, skip=None):
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            if skip is not None and skip in path.parents:
                continue
            yield path


# --------------------------------------------------------------------------- the source rules
def test_the_rules_see_what_they_are_for():
    """Each rule flags the forms it names and leaves other mappings alone."""
    bad = '''
T = spec.gains["T"]
k = values.get("k")
beta = dict((p.name, p.value) for p in model.params)["beta"]
params["k"] = 2.0
if "p" in model.parts.info:
    pass
'''
    assert len(gain_reads(bad)) == 5, gain_reads(bad)
    fine = '''
T = res["design"]["T"]
text = info["definition"]
rec = grid_point["k"]
damping = v["beta"]
rho = record.rho
out = {"T": 1.0}
name = spec.gains[key]
'''
    assert gain_reads(fine) == []
    assert len(law_lists('SIX = ("ntsm_ude", "fosm")\nfor law in ["pid", "cftc", "ftsmc"]: pass')) == 2
    assert law_lists('one = ["fosm"]\nmixed = ("fosm", "sigma")\nkeys = [v.key for v in VARIANTS]') == []


def test_the_gain_names_come_from_the_registry():
    names = gain_names()
    for law in LAWS.values():
        assert set(law.gain_names) <= names
    assert {"T", "k", "order", "estimator", "filter", "rho", "beta", "h"} <= names


def test_no_gain_is_read_by_a_string_key_outside_the_laws():
    found = {}
    for path in _modules([PACKAGE], skip=LAWS_PACKAGE):
        bad = gain_reads(path.read_text(encoding="utf-8"))
        if bad:
            found[str(path.relative_to(ROOT))] = bad
    assert not found, "gains read by string key outside designer/laws/ (ask the law: gain_record, " \
                      f"estimator_filter, LawParts.record): {found}"


def test_no_list_of_laws_is_written_by_hand():
    found = {}
    for path in _modules(LIST_ROOTS, skip=LAWS_PACKAGE):
        bad = law_lists(path.read_text(encoding="utf-8"))
        if bad:
            found[str(path.relative_to(ROOT))] = bad
    assert not found, f"lists of law names written by hand (derive them from LAWS / VARIANTS): {found}"


# --------------------------------------------------------------------------- the law's own accessors
def _spec_with(law_key: str, table: dict, base: dict | None = None):
    doc = base if base is not None else make_spec(name=f"rt_{law_key}")
    doc["controller"] = {"law": law_key, **table}
    return parse_spec(to_toml(doc).encode())


@pytest.mark.parametrize("key", list(LAWS))
def test_to_table_inverts_parse(key):
    """parse(to_table(v)) == v through the one spec reader, for the law's defaults and every
    configuration (a custom law: the gains of each custom example)."""
    law = LAWS[key]
    sets = value_sets(law)
    assert sets, f"no gain set to try for {key}"
    for values in sets:
        if key == "custom":  # in its own spec: the expressions read the spec's plant parameters
            base = next(s for s in custom_examples() if s.gains == values)
            spec = _spec_with(key, law.to_table(values), tomllib.loads(base.source))
        else:
            spec = _spec_with(key, law.to_table(values))
        assert spec.gains == values


@pytest.mark.parametrize("key", [k for k, law in LAWS.items() if law.defaults])
def test_key_path_places_each_gain_where_to_table_writes_it(key):
    """Law.key_path(name) and Law.to_table agree, and the spec editor looks in the law's tables."""
    law = LAWS[key]
    for values in value_sets(law):
        table = law.to_table(values)
        for name in law.gain_names:
            if values.get(name) is None:
                continue
            path = law.key_path(name)
            assert path[0] == "controller" and path[:-1] in law.gain_tables
            node = table
            for part in path[1:]:
                node = node[part]
            assert node == values[name]
    for scope in law.gain_tables:
        assert scope in SCOPES


@pytest.mark.parametrize("key", list(LAWS))
def test_gain_record_has_every_gain_as_an_attribute(key):
    law = LAWS[key]
    for values in value_sets(law):
        record = law.gain_record(values)
        assert {n: getattr(record, n) for n in values} == values


def _slowest_time_constant(order, T, k):
    """1/|slowest pole real part| of 1/(T s + 1) or 1/(T^2 s^2 + 2 k T s + 1), from numpy's roots."""
    den = [T, 1.0] if order == 1 else [T * T, 2.0 * k * T, 1.0]
    return 1.0 / min(abs(r.real) for r in np.roots(den))


@pytest.mark.parametrize("key", list(LAWS))
def test_estimator_filter_and_its_time_constant(key):
    """The filter's slowest time constant against the roots of its denominator; the run-time
    parameters it names are the law's own; a law without an estimator filter has none."""
    law = LAWS[key]
    for values in value_sets(law):
        filt = law.estimator_filter(values)
        params = {p.name for p in law.params(values)}
        estimates = "w_hat" in {s.name for s in law.build(LawContext.generic(), values).signals}
        if filt is None:  # a built-in law that estimates the disturbance says through which filter
            assert not estimates or key == "custom"
            continue
        assert filt.time_constant == pytest.approx(_slowest_time_constant(filt.order, filt.T, filt.k), rel=1e-9)
        assert set(filt.params(T=1.0, k=2.0)) <= params and filt.T_name in params
        assert filt.params(T=0.5)[filt.T_name] == 0.5
        if filt.order == 1:
            assert filt.k_name is None and filt.params(T=0.5, k=3.0) == {filt.T_name: 0.5}


def test_time_constant_closed_forms():
    """(24)'s slowest time constant: T/(k - sqrt(k^2 - 1)) for k >= 1 (even where k is large and
    the difference cancels), the envelope T/k below."""
    filt = LAWS["ntsm_ude"].estimator_filter
    base = LAWS["ntsm_ude"].default_gains()
    for k in (1.0, 2.0, 7.5):
        tc = filt(dict(base, k=k)).time_constant
        assert tc == pytest.approx(base["T"] / (k - math.sqrt(k * k - 1.0)), rel=1e-9)
    assert filt(dict(base, k=0.5)).time_constant == pytest.approx(base["T"] / 0.5, rel=1e-15)
    big = filt(dict(base, k=1e9)).time_constant
    assert big == pytest.approx(base["T"] * 2e9, rel=1e-9) and math.isfinite(big)
    assert filt(dict(base, order=1, k=None)).time_constant == base["T"]
    assert LAWS["ftsmc"].estimator_filter(LAWS["ftsmc"].default_gains()).time_constant == LAWS["ftsmc"].defaults["h"]


def test_a_law_without_checks_gets_none():
    """A law registered in LAWS without an entry in LAW_CHECKS runs no own checks (not a KeyError)."""
    assert law_checks("a_law_nobody_registered") is no_checks and no_checks(None) == []
    for key in LAW_CHECKS:
        assert law_checks(key) is LAW_CHECKS[key]
