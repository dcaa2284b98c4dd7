"""[units]: labels only, never a guessed unit (issue 14, item 3)."""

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
