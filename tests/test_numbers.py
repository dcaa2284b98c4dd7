"""One rule for the numbers the tool prints (designer/util/numbers.py), and every table and message
uses it: a NaN never reads as inf, a negative infinity never as a positive one."""

from __future__ import annotations

import ast
import math
from pathlib import Path

import pytest

from designer.util.numbers import number

PACKAGE = Path(__file__).resolve().parent.parent / "designer"


@pytest.mark.parametrize("x, spec, missing, text", [
    (0.123456, ".4g", "-", "0.1235"), (1234567.0, ".3g", "-", "1.23e+06"), (None, ".4g", "n/a", "n/a"),
    (math.inf, ".4g", "-", "inf"), (-math.inf, ".4g", "-", "-inf"), (math.nan, ".4g", "-", "nan"),
    (-math.inf, ".2f", "-", "-inf"), (3, "d", "-", "3"), (0.5, ".2f", "—", "0.50"),
])  # fmt: skip
def test_number(x, spec, missing, text):
    assert number(x, spec, missing) == text


def test_the_formatters_of_the_package_all_call_number():
    """A module's small number formatter (``_f``, ``_g``, ``_fmt``, ``_num``) is a call of
    :func:`number`, not a rule of its own for None and the non-finite values."""
    own = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef) and node.name in ("_f", "_g", "_fmt", "_num"):
                calls = {n.func.id for n in ast.walk(node) if isinstance(n, ast.Call) and isinstance(n.func, ast.Name)}
                if "number" not in calls:
                    own.append(f"{path.relative_to(PACKAGE)}:{node.lineno} {node.name}")
    assert not own, own
