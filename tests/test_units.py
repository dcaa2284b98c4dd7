"""[units]: labels only, never a guessed unit (issue 14, item 3)."""

import re

import pytest

from conftest import EXAMPLES, ROOT, make_spec, to_toml
from designer.errors import SpecError
from designer.model import build_model
from designer.sim.figures import labels
from designer.spec import load_spec, parse_spec


def test_labels_from_units_and_none_without():
    lab = labels({"x": "rad", "u": "N*m"})
    assert (lab["x"], lab["y"], lab["w"], lab["u"], lab["t"]) == ("x [rad]", "y [rad/s]", "w, w_hat [rad/s^2]",
                                                                  "u [N*m]", "time t [s]")  # fmt: skip
    bare = labels({})
    assert (bare["x"], bare["y"], bare["u"], bare["e1"]) == ("x", "y", "u", "e1")  # no "m" for a pendulum
    assert labels({"x": "m", "time": "ms"})["y"] == "y [m/ms]"


def test_units_reach_the_header_and_the_model():
    spec = load_spec(EXAMPLES / "pendulum.toml")
    assert spec.units["x"] == "rad" and spec.units["m"] == "kg"
    docs = {p.name: p.doc for p in build_model(spec).params}
    assert docs["m"].endswith("[kg]") and docs["u_max"].endswith("[N*m]") and docs["state_max"].endswith("state_max]")
    header = (ROOT / "generated" / "pendulum" / "pendulum.h").read_text()
    assert "nominal plant parameter [kg]" in header


@pytest.mark.parametrize("units, key", [
    ({"zz": "m"}, "units.zz"),          # not a quantity, parameter or gain of the design
    ({"x": 3}, "units.x"),              # not a string
    ({"x": ""}, "units.x"),
    ({"x": "m\"; system(1)"}, "units.x"),
    ({"u": "N" * 33}, "units.u"),
    ({"x": "kg*/s"}, "units.x"),       # would close the header's comment around it
    ({"x": "kg/*x"}, "units.x"),
    ({"x": "m//s"}, "units.x"),
])
def test_bad_units(units, key):
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(make_spec(units=units)).encode())
    assert exc.value.key == key
    if key == "units.x" and isinstance(units["x"], str) and units["x"]:
        assert "a unit is" in exc.value.message  # refused for its text, not its name


def test_parameter_and_gain_units_accepted():
    spec = parse_spec(to_toml(make_spec(units={"x": "m", "rho": "1/s", "time": "s"})).encode())
    assert spec.units == {"x": "m", "rho": "1/s", "time": "s"}
    spec = parse_spec(to_toml(make_spec(units={"x": "µm", "u": "N·m"})).encode())  # the usual typography
    assert spec.units == {"x": "µm", "u": "N·m"}
    with pytest.raises(SpecError) as exc:  # a structural setting is no quantity
        parse_spec(to_toml(make_spec(units={"order": "s"})).encode())
    assert exc.value.key == "units.order"


@pytest.mark.parametrize("units, key, words", [
    ({"x": "m", "time": "ms"}, "units.time", "in seconds"),  # Ts and every time of a spec are seconds
    ({"x": "m", "time": "m"}, "units.time", "must be a time"),
    ({"x": "furlongz"}, "units.x", "not a unit"),  # a label the units library cannot parse
    ({"u": "Nm/"}, "units.u", "not a unit"),
])  # fmt: skip
def test_a_unit_must_be_a_unit_and_time_the_second(units, key, words):
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(make_spec(units=units)).encode())
    assert exc.value.key == key and words in exc.value.message, exc.value.message


#: what the units of the loop's signals are, written out from x' = y, e2' = tau + w (x in rad, u in N*m)
DERIVED_RAD = {"x": "rad", "y": "rad/s", "xd": "rad", "xd_dot": "rad/s", "xd_ddot": "rad/s^2", "e1": "rad",
               "e2": "rad/s", "w_hat": "rad/s^2", "u_n": "rad/s^2", "u_eq": "rad/s^2", "tau": "rad/s^2",
               "u": "N*m", "u_raw": "N*m", "u_min": "N*m", "u_max": "N*m"}  # fmt: skip


LIMITS = {"actuator.u_min": -50.0, "actuator.u_max": 50.0}


def test_derived_units_reach_the_header():
    from designer.build import build

    spec = parse_spec(to_toml(make_spec(units={"x": "rad", "u": "N*m"}, **LIMITS)).encode())
    header = build(spec, run_check=False).files["t_ctl.h"]
    fields = {}
    for name, doc in re.findall(r"^\s+(?:double|int) (\w+); /\* (.*?) \*/", header, re.M):
        fields.setdefault(name, doc)  # the first: the params', inputs' or outputs' own field, not a state's copy
    for name, unit in DERIVED_RAD.items():
        assert f"[{unit}]" in fields[name], (name, fields[name])
    assert "[rad" not in fields["state_max"] and "[N*m" not in fields["state_max"]  # none follows: none guessed


@pytest.mark.slow
def test_derived_units_reach_the_fmu_and_the_metrics(tmp_path):
    import xml.etree.ElementTree as ET
    import zipfile

    import designer

    doc = make_spec(units={"x": "rad", "u": "N*m"}, **{"check.duration": 1.0}, **LIMITS)
    doc["simulation"] = {"duration": 1.0, "x0": 0.1, "reference": "0", "disturbance": "0"}
    design = designer.load(to_toml(doc))
    fmu = design.export_fmu(tmp_path / "c.fmu", fmi=2)
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    units = {v.get("name"): v.find("Real").get("unit") for v in root.iter("ScalarVariable") if v.find("Real") is not None}
    for name in ("x", "y", "xd", "xd_dot", "xd_ddot", "e1", "e2", "w_hat", "u_n", "u", "u_min", "u_max"):
        assert units.get(name) == DERIVED_RAD[name], (name, units.get(name))
    assert units.get("Ts") == "s"
    assert (units.get("T"), units.get("k"), units.get("rho")) == ("s", "1", None)  # the gains whose unit follows
    sim = design.simulate()
    got = sim.doc["units"]
    assert got["l2"] == "rad" and got["max_abs_u"] == "N*m" and got["energy"] == "(N*m)^2*s"
    assert got["tv_u_per_s"] == "(N*m)/s" and got["max_abs_w_error_steady"] == "rad/s^2" and got["settling_time"] == "s"
    bare = designer.load(to_toml({k: v for k, v in doc.items() if k != "units"})).simulate()
    assert bare.doc["units"] == {}


#: what each gain with a declared unit multiplies in its law's tau (an acceleration, [x]/s^2),
#: as a unit in x = metres: the product must be m/s^2 -- pint, not the laws' own strings, decides
GAIN_TERMS = {
    ("fosm", "rho"): "1", ("fosm", "beta"): "m/s",  # rho sign(sigma), beta e2
    ("pid", "kp"): "m", ("pid", "ki"): "m*s", ("pid", "kd"): "m/s",  # kp e1, ki int(e1) dt, kd e2
    ("ntsmc", "rho"): "1",  # rho sign(sigma)
}  # fmt: skip


@pytest.mark.parametrize("law,gain", sorted(GAIN_TERMS))
def test_a_gain_unit_times_its_term_is_an_acceleration(law, gain):
    import pint

    from designer.laws import LAWS
    from designer.spec.units import gain_unit

    ureg = pint.UnitRegistry()
    unit = gain_unit(LAWS[law].gain_units[gain], {"x": "m", "u": "N"})
    product = ureg.parse_units(unit.replace("^", "**")) * ureg.parse_units(GAIN_TERMS[law, gain].replace("^", "**"))
    assert (1 * product).to("m/s**2").magnitude == pytest.approx(1.0), (law, gain, unit)


def test_only_the_gains_whose_unit_follows_get_one():
    """T and k of the filter have units whatever the plant's (s, 1); rho and beta of NTSM+UDE act
    on e2^(p/q), a mix of a position and a velocity: no unit is claimed for them. The header says so."""
    from designer.build import build
    from designer.laws import LAWS

    assert LAWS["ntsm_ude"].gain_units == {"T": "s", "k": "1"}
    spec = parse_spec(to_toml(make_spec(units={"x": "rad", "u": "N*m"}, **LIMITS)).encode())
    header = build(spec, run_check=False).files["t_ctl.h"]
    fields = dict(re.findall(r"^\s+double (\w+); /\* (.*?) \*/", header, re.M)[::-1])  # the first of each name
    assert fields["T"].startswith("filter time constant T of G_f, s;") and "[1];" in fields["k"], (fields["T"], fields["k"])
    assert "[" not in fields["rho"], fields["rho"]
    bare = build(parse_spec(to_toml(make_spec(**LIMITS)).encode()), run_check=False).files["t_ctl.h"]
    assert "[1]" not in dict(re.findall(r"^\s+double (\w+); /\* (.*?) \*/", bare, re.M)[::-1])["k"]  # without [units]: none
