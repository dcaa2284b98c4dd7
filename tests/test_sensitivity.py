"""designer sweep --sensitivity: Ishigami's Sobol indices against their closed form, Morris's mu*
of a linear function against its slopes, the log-uniform [uncertainty] entries, the refusals."""

import json
import math
import sys

import numpy as np
import pytest
from conftest import EXAMPLES, ROOT, make_spec, to_toml

from designer.cli import main
from designer.errors import SpecError
from designer.spec import load_spec, parse_spec
from designer.spec.edit import edited_text
from designer.sweep import sweep

ISHIGAMI = EXAMPLES / "sensitivity" / "ishigami.toml"


def ishigami_indices(a=7.0, b=0.1):
    """Ishigami's Sobol indices in closed form (x_i uniform on [-pi, pi]): (S1, ST) per factor."""
    pi4, pi8 = math.pi**4, math.pi**8
    v1 = 0.5 * (1 + b * pi4 / 5) ** 2
    v2 = a * a / 8
    v13 = 8 * b * b * pi8 / 225
    v = v1 + v2 + v13
    return {"a1": (v1 / v, (v1 + v13) / v), "a2": (v2 / v, v2 / v), "a3": (0.0, v13 / v)}


def l2_per_unit_acceleration(ts: float, duration: float) -> float:
    """l2 of x(t) = F t^2/2 sampled at k ts (x_d = 0), per unit F: sqrt(mean_k (t_k^2/2)^2)."""
    n = round(duration / ts)
    t = np.arange(n) * ts
    return float(np.sqrt(np.mean((t * t / 2) ** 2)))


@pytest.mark.slow
def test_the_docs_state_the_closed_form():
    """docs/fit.md quotes the closed-form indices to four decimals (tools/docs_numbers.py's re-measured numbers)."""
    sys.path.insert(0, str(ROOT / "tools"))
    from docs_numbers import docs_value

    exact = ishigami_indices()
    (s1_1, st_1), (s1_2, st_2), (_, st_3) = exact["a1"], exact["a2"], exact["a3"]
    stated = [(docs_value("ishigami.S1.x1"), s1_1), (docs_value("ishigami.S1.x2"), s1_2), (docs_value("ishigami.ST.x1"), st_1),
              (docs_value("ishigami.ST.x2"), st_2), (docs_value("ishigami.ST.x3"), st_3)]  # fmt: skip
    for said, value in stated:
        assert abs(said - value) <= 5e-5, (said, value)


@pytest.mark.slow
def test_ishigami_sobol_through_the_cli(tmp_path, capsys):
    out = tmp_path / "sw"
    rc = main(["sweep", str(ISHIGAMI), "--sensitivity", "sobol", "--samples", "1024", "--seed", "7", "--workers", "1",
               "--out", str(out), "--json"])  # fmt: skip
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["sensitivity_design"]["runs"] == 1024 * (2 * 3 + 2)
    assert next(iter(doc["sensitivity"])) == "l2"
    for name, (s1, st) in ishigami_indices().items():
        got = doc["sensitivity"]["l2"][name]
        assert abs(got["S1"] - s1) <= got["S1_conf"], (name, got, s1)
        assert abs(got["ST"] - st) <= got["ST_conf"], (name, got, st)
    on_disk = json.loads((out / "sweep.json").read_text())
    assert on_disk["sensitivity"] == doc["sensitivity"]
    assert (out / "sensitivity_l2.png").stat().st_size > 1000
    assert "Sensitivity (designer sweep --sensitivity)" in (out / "report.html").read_text()


@pytest.mark.slow
def test_morris_of_a_linear_function():
    """F = 20 + 3 a1 - 2 a2 + 0.5 a3: every elementary effect of l2 is c coef_i range_i (c the l2 of
    a unit acceleration), so mu* is that and sigma is 0."""
    base = load_spec(ISHIGAMI)
    text = edited_text(base.source, {"simulation.plant.f": "20 + 3*a1 - 2*a2 + 0.5*a3"}, "linear")
    spec = parse_spec(text.encode())
    doc = sweep(spec, 6, seed=3, workers=1, progress=False, sensitivity_method="morris")
    c = l2_per_unit_acceleration(spec.sample_time, spec.simulation.duration)
    width = 2 * math.pi
    for name, coef in (("a1", 3.0), ("a2", -2.0), ("a3", 0.5)):
        got = doc["sensitivity"]["l2"][name]
        assert math.isclose(got["mu_star"], c * abs(coef) * width, rel_tol=1e-6), (name, got)
        assert got["sigma"] <= 1e-6 * got["mu_star"], (name, got)
    assert doc["sensitivity_design"]["runs"] == 6 * 4


def _doc(**uncertainty):
    return make_spec(**{"plant.f": "-c*y", "plant.params": {"c": 1.0}, "simulation": {"duration": 0.5},
                        "uncertainty": uncertainty})  # fmt: skip


def test_log_uniform_entries():
    spec = parse_spec(to_toml(_doc(c={"min": 1e-3, "max": 10.0, "log": True})).encode())
    (e,) = spec.uncertainty.entries
    assert e.law.log and e.law.describe().startswith("log-uniform")
    assert math.isclose(e.law.quantile(1.0, 0.5), math.sqrt(1e-3 * 10.0))
    draws = np.array([spec.uncertainty.draw(1, i)["c"] for i in range(800)])
    assert draws.min() >= 1e-3 and draws.max() <= 10.0
    # a quarter of the decades below 1e-2: uniform in ln c, not in c
    assert 0.2 < np.mean(draws < 1e-2) < 0.3


@pytest.mark.parametrize("entry, key", [
    ({"min": 0.0, "max": 1.0, "log": True}, "uncertainty.c.min"),
    ({"min": 1.0, "max": 2.0, "log": "yes"}, "uncertainty.c.log"),
    ({"rel": 0.1, "log": True}, "uncertainty.c.log"),
])  # fmt: skip
def test_log_uniform_refusals(entry, key):
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(_doc(c=entry)).encode())
    assert exc.value.key == key


@pytest.mark.parametrize("extra, key", [
    (["--sensitivity", "sobol", "--samples", "1000"], "--samples"),
    (["--sensitivity", "morris", "--samples", "1"], "--samples"),
    pytest.param(["--sensitivity", "sobol", "--samples", "8", "--compare", "all"], "--sensitivity",
                 marks=pytest.mark.slow),  # every law's loop is built before the refusal
])  # fmt: skip
def test_sensitivity_refusals(tmp_path, capsys, extra, key):
    rc = main(["sweep", str(ISHIGAMI), *extra, "--workers", "1", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and key in err[0], err
    assert not (tmp_path / "o").exists()


def test_sensitivity_needs_factors(tmp_path, capsys):
    spec = tmp_path / "s.toml"
    spec.write_text(to_toml(make_spec(simulation={"duration": 0.5})))
    rc = main(["sweep", str(spec), "--sensitivity", "sobol", "--samples", "8", "--workers", "1", "--out",
               str(tmp_path / "o")])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and "--sensitivity" in err[0], err
