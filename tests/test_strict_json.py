"""Every JSON file the tool writes is strict JSON: a value that is not finite is null, with its
reason in the document's null_reasons (docs/contract.md, section 8)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from designer.util import strict_json

from conftest import make_spec, run_cli, to_toml


def _strict_load(text: str):
    def refuse(constant):
        raise ValueError(f"not JSON: {constant}")

    return json.loads(text, parse_constant=refuse)


def _at(doc, pointer: str):
    """The value at a JSON Pointer, resolved by hand (RFC 6901: ~1 is /, ~0 is ~)."""
    node = doc
    for part in pointer.split("/")[1:]:
        part = part.replace("~1", "/").replace("~0", "~")
        node = node[int(part)] if isinstance(node, list) else node[part]
    return node


def test_non_finite_values_become_null_with_their_reason():
    doc = {"a": 1.5, "laws": {"pid": {"l2": math.nan, "u": [1.0, math.inf, -math.inf]}},
           "odd/key~": np.float64("nan"), "n": np.int64(3), "arr": np.array([0.5, np.nan]), "ok": None, "t": (1, 2)}
    text = strict_json.dumps(doc)
    out = _strict_load(text)
    assert out["a"] == 1.5 and out["n"] == 3 and out["t"] == [1, 2] and out["ok"] is None
    assert out["laws"]["pid"]["l2"] is None and out["laws"]["pid"]["u"] == [1.0, None, None]
    assert out["arr"] == [0.5, None]
    assert out["null_reasons"] == {
        "/laws/pid/l2": "NaN (not a number)",
        "/laws/pid/u/1": "+Infinity",
        "/laws/pid/u/2": "-Infinity",
        "/odd~1key~0": "NaN (not a number)",
        "/arr/1": "NaN (not a number)",
    }
    for pointer in out["null_reasons"]:
        assert _at(out, pointer) is None
    assert "ok" not in "".join(out["null_reasons"])  # a null the producer wrote has no reason


def test_a_producers_reason_wins_and_a_finite_document_is_unchanged():
    out = _strict_load(strict_json.dumps({"x": math.nan}, reasons={"/x": "the disturbance is undefined after t = 2"}))
    assert out == {"x": None, "null_reasons": {"/x": "the disturbance is undefined after t = 2"}}
    doc = {"x": [1, 2.5, {"y": "s"}], "b": True}
    assert _strict_load(strict_json.dumps(doc)) == doc
    assert strict_json.dumps(doc, indent=None, ensure_ascii=True) == json.dumps(doc)


def test_sanitising_twice_keeps_the_reasons():
    once = strict_json.sanitised({"x": math.inf, "y": 1.0})
    twice = strict_json.sanitised({**once, "y": math.nan})
    assert twice["null_reasons"] == {"/x": "+Infinity", "/y": "NaN (not a number)"}


def test_what_json_cannot_hold_is_a_type_error():
    with pytest.raises(TypeError, match="/a/0"):
        strict_json.dumps({"a": [object()]})


@pytest.mark.slow
def test_metrics_json_of_a_run_with_an_undefined_disturbance_is_strict(tmp_path):
    """sqrt(2 - t) is NaN after t = 2 s: the run's l2 and the error metrics are not finite; the file
    parses with a reader that refuses NaN and Infinity, and each null says why."""
    doc = make_spec(simulation={"duration": 3.0, "disturbance": "sqrt(2 - t)", "x0": 0.1},
                    actuator={"u_min": -100.0, "u_max": 100.0})  # fmt: skip
    spec = tmp_path / "nan.toml"
    spec.write_text(to_toml(doc))
    res = run_cli("simulate", spec, "--out", tmp_path / "sim")
    assert res.returncode == 0, res.stderr
    text = (tmp_path / "sim" / "metrics.json").read_text()
    out = _strict_load(text)
    reasons = out["null_reasons"]
    law = next(iter(out["laws"]))
    assert reasons[f"/laws/{law}/l2"] == "NaN (not a number)"
    for pointer in reasons:
        assert _at(out, pointer) is None, pointer
