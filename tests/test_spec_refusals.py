"""Classes of specs the reader refuses (exit 2, one line naming the key), each with variants the
fixes were not written against: a TOML integer beyond a double's range in any numeric key, a name
that is a macro of the generated C, and [uncertainty] ranges that can make the true plant's input
gain vanish or change sign."""

from __future__ import annotations

import re

import pytest

from designer.cli import main
from designer.errors import SpecError
from designer.spec import parse_spec

from conftest import EXAMPLES, ROOT, make_spec, run_cli, to_toml

HUGE = 10**400
SIM = {"duration": 1.0}


def _refused(capsys, text: str, tmp_path, key: str) -> str:
    spec = tmp_path / "spec.toml"
    spec.write_text(text)
    assert main(["check", str(spec)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"designer: invalid spec: {key}: "), err[0]
    return err[0]


def _loads(text: str):
    return parse_spec(text.encode())


# --------------------------------------------------------------------------- numbers beyond a double
@pytest.mark.parametrize("changes, key", [
    ({"controller.rho": HUGE}, "controller.rho"),
    ({"sample_time": HUGE}, "sample_time"),
    ({"plant.params": {"m": -HUGE}, "plant.g": "1/m"}, "plant.params.m"),  # a huge negative integer
    ({"simulation": dict(SIM, x0=-HUGE)}, "simulation.x0"),
    ({"actuator": {"u_min": -HUGE, "u_max": 1.0}}, "actuator.u_min"),
    ({"limits": {"input_max": HUGE}}, "limits.input_max"),
    ({"check.initial_errors": [[1.0, 0.0], [HUGE, 0.0]]}, "check.initial_errors[1]"),
    ({"simulation": dict(SIM, settling_band=HUGE)}, "simulation.settling_band"),
])  # fmt: skip
def test_an_integer_beyond_a_double_is_the_keys_error(tmp_path, capsys, changes, key):
    line = _refused(capsys, to_toml(make_spec(**changes)), tmp_path, key)
    assert "double's range" in line and len(line) < 300  # the number is shown by its size, not its 400 digits


@pytest.mark.parametrize("table, key", [
    (f"[uncertainty]\ninput_gain = {{ min = 0.5, max = {HUGE} }}\n", "uncertainty.input_gain.max"),
    (f"[uncertainty]\ndisturbance_scale = {{ min = -{HUGE}, max = 1.0 }}\n", "uncertainty.disturbance_scale.min"),
    (f"[differentiator]\nL = {HUGE}\n", "differentiator.L"),
])  # fmt: skip
def test_inside_an_inline_table_and_optional_tables(tmp_path, capsys, table, key):
    text = to_toml(make_spec(simulation=dict(SIM))) + "\n" + table
    _refused(capsys, text, tmp_path, key)


def test_a_filter_key_of_an_inline_table(tmp_path, capsys):
    text = to_toml(make_spec(**{"controller.filter": None})).replace(
        "[controller]\n", f"[controller]\nfilter = {{ order = 2, T = {HUGE}, k = 2.0 }}\n")
    _refused(capsys, text, tmp_path, "controller.filter.T")


def test_an_integer_beyond_a_double_in_a_real_process(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(to_toml(make_spec(**{"controller.rho": -HUGE})))
    res = run_cli("check", spec)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("designer: invalid spec: controller.rho: "), res.stderr
    assert "Traceback" not in res.stderr and "about -1e400" in lines[0]


# --------------------------------------------------------------------------- macros of the generated C
def _generated_macros() -> list[str]:
    """Every macro the checked-in generated headers define: an independent list of what the
    header template produces for real specs."""
    names = set()
    for header in sorted((ROOT / "generated").glob("*/*.h")):
        names |= set(re.findall(r"^#define\s+(\w+)", header.read_text(), re.MULTILINE))
    assert len(names) > 20
    return sorted(names)


def _with_param(name: str) -> str:
    return to_toml(make_spec(**{"plant.params": {name: 2.0}, "plant.g": f"{name}"}))


@pytest.mark.parametrize("name", _generated_macros())
def test_every_macro_of_the_generated_headers_is_refused(tmp_path, capsys, name):
    # the spec is named t_ctl: a macro of another controller's header is refused too (two headers
    # may be included in one file)
    line = _refused(capsys, _with_param(name), tmp_path, f"plant.params.{name}")
    assert "macro" in line


@pytest.mark.parametrize("name", ["T_CTL_H", "T_CTL_N_STATES", "ZZ_TOP_H", "Q7_INPUT_MAX", "ABC_P", "X_Q",
                                  "MY_CTL_FAULT_NUMERIC", "B_SIM_NCOLS", "C_ISR_MAX_GAP", "D_HARNESS_LINE",
                                  "E_ISR_H", "FMU_GUID", "WORLD_SEED", "PHASE_ANY", "fmi2True", "fmi3Version"])
def test_macro_shaped_names_of_any_prefix_are_refused(tmp_path, capsys, name):
    _refused(capsys, _with_param(name), tmp_path, f"plant.params.{name}")


def test_a_custom_laws_gain_named_like_a_macro_is_refused(tmp_path, capsys):
    text = (EXAMPLES / "custom_fosm.toml").read_text()
    text = text.replace("beta = 1.0", "beta = 1.0\nX_P = 1.0")
    _refused(capsys, text, tmp_path, "controller.gains.X_P")


@pytest.mark.parametrize("name", ["K_D", "M_CART", "x_h", "P", "H", "k_p", "N_STATES_X"])
def test_names_that_no_macro_takes_are_accepted(name):
    spec = _loads(_with_param(name))
    assert name in spec.plant.params


# --------------------------------------------------------------------------- [uncertainty] and g
def _uncertain(g: str, params: dict, table: str) -> str:
    return to_toml(make_spec(**{"plant.params": params, "plant.g": g, "simulation": dict(SIM)})) + \
        "\n[uncertainty]\n" + table  # fmt: skip


@pytest.mark.parametrize("g, params, table, key", [
    ("1/(m*l**2)", {"m": 1.0, "l": 1.0}, "m = { min = -0.5, max = 1.5 }\n", "uncertainty.m"),
    ("1/(m*l**2)", {"m": 1.0, "l": 1.0}, "m = { min = 0.0, max = 2.0 }\n", "uncertainty.m"),  # mass from 0
    ("m", {"m": 1.0}, "m = { min = 0.0, max = 2.0 }\n", "uncertainty.m"),
    ("1", {}, "input_gain = { min = -0.2, max = 1.5 }\n", "uncertainty.input_gain"),
    ("1/m", {"m": 2.0}, "input_gain = { min = 0.0, max = 1.0 }\n", "uncertainty.input_gain"),
    ("1/(m*cos(x))", {"m": 1.0}, "m = { min = -1.0, max = 2.0 }\n", "uncertainty.m"),
    ("b - 0.5", {"b": 1.0}, "b = { rel = 0.6 }\n", "uncertainty.b"),  # a relative spread that crosses 0.5
    ("b - 0.5", {"b": 1.0}, "b = { normal = 0.2 }\n", "uncertainty.b"),  # 4 sd of 0.2 reach 0.2
    ("m*l", {"m": 1.0, "l": 1.0}, "m = { rel = 0.3 }\nl = { min = -1.0, max = 1.0 }\n", "uncertainty.l"),
    ("1/(1 + a*sin(x))", {"a": 0.5}, "a = { min = 0.2, max = 1.2 }\n", "uncertainty.a"),
    # only together: a - b >= 0.2 with either at its nominal value, but a = 1.2, b = 1.5 gives -0.3
    ("a - b", {"a": 2.0, "b": 1.0}, "a = { min = 1.2, max = 2.5 }\nb = { min = 0.5, max = 1.5 }\n", "uncertainty.a"),
])  # fmt: skip
def test_ranges_that_can_make_g_vanish_or_flip_are_refused(tmp_path, capsys, g, params, table, key):
    line = _refused(capsys, _uncertain(g, params, table), tmp_path, key)
    assert "vanish or change sign" in line


@pytest.mark.parametrize("g, params, table", [
    ("1/(m*l**2)", {"m": 1.0, "l": 1.0}, "m = { min = 0.5, max = 2.0 }\nl = { rel = 0.5 }\ninput_gain = { rel = 0.9 }\n"),
    ("1/(m*cos(x))", {"m": 1.0}, "m = { min = 0.1, max = 3.0 }\n"),  # the nominal g's own zeros are check (g0)'s
    ("b - 0.5", {"b": 1.0}, "b = { rel = 0.45 }\n"),
    ("1/(1 + a*sin(x))", {"a": 0.5}, "a = { min = 0.0, max = 0.9 }\n"),
    ("a - b", {"a": 2.0, "b": 1.0}, "a = { min = 1.6, max = 2.5 }\nb = { min = 0.5, max = 1.5 }\n"),
    ("1", {"c": 1.0}, "c = { min = -1.0, max = 1.0 }\ninput_gain = { normal = 0.2 }\n"),  # c is not in g
])  # fmt: skip
def test_ranges_that_keep_gs_sign_are_accepted(g, params, table):
    spec = _loads(_uncertain(g, params, table))
    assert spec.uncertainty.entries


def test_a_rig_parameter_range_outside_its_domain_is_refused(tmp_path, capsys):
    text = (EXAMPLES / "pneumatic_rig.toml").read_text()
    assert "mass = { rel = 0.3 }" in text
    _refused(capsys, text.replace("mass = { rel = 0.3 }", "mass = { min = 0.0, max = 2.0 }"), tmp_path, "uncertainty.mass")
    _refused(capsys, text.replace("input_gain = { rel = 0.2 }", "input_gain = { min = -1.0, max = 1.0 }"), tmp_path,
             "uncertainty.input_gain")  # fmt: skip


def test_the_examples_uncertainty_is_accepted():
    for path in sorted(EXAMPLES.glob("*.toml")):
        try:
            parse_spec(path.read_bytes())
        except SpecError as exc:  # pragma: no cover - the assertion names it
            pytest.fail(f"{path.name}: {exc.key}: {exc.message}")
