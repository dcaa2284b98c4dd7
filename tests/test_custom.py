"""law = "custom": laws written in the spec, their equivalence with the built-in ones, their checks,
and the bad inputs refused with exit 2 naming the key."""

import json
import re

import numpy as np
import pytest

from conftest import EXAMPLES, make_spec, need_tool, to_toml
from designer.build import build
from designer.checks import run_checks
from designer.cli import main
from designer.errors import SpecError
from designer.model import build_model
from designer.spec import load_spec, parse_spec
from designer.util.files import write_files
from designer.verification import load_reference, open_controller, verify
from designer.verification.reference import run_python
from designer.verification.sequences import verify_sequences

#: the outputs a restated law and its built-in original share
COMMON = ("u", "sigma", "w_hat", "e1", "e2", "u_raw", "tau", "fault")


def builtin_twin(custom_path, law, **gains):
    """The spec of ``custom_path`` with its [controller] replaced by the built-in ``law``."""
    text = custom_path.read_text()
    head, _, rest = text.partition("[controller]")
    tail = rest[rest.index("[actuator]"):]
    lines = [f"law = \"{law}\""] + [f"{k} = {v!r}" if not isinstance(v, dict) else "" for k, v in gains.items()]
    ctl = "[controller]\n" + "\n".join(x for x in lines if x) + "\n"
    for k, v in gains.items():
        if isinstance(v, dict):
            ctl += f"[controller.{k}]\n" + "".join(f"{a} = {b!r}\n" for a, b in v.items())
    doc = head.replace("name = \"custom_", "name = \"builtin_") + ctl + "\n" + tail
    return parse_spec(doc.encode())


def outputs_on_sequences(spec, out):
    """C and Python outputs of ``spec`` over the verify sequences of ``seq_model``."""
    write_files(build(spec, run_check=False).files, out)
    ctrl = open_controller(out)
    ref = load_reference(out)
    return ctrl, ref


@pytest.mark.parametrize("example, law, gains", [
    ("custom_fosm", "fosm", {"rho": 2.0, "beta": 1.0}),
    ("custom_ntsm_ude", "ntsm_ude", {"p": 5, "q": 3, "rho": 150.0, "filter": {"order": 2, "T": 0.02, "k": 2.0}}),
])  # fmt: skip
@pytest.mark.slow
def test_restated_law_equals_the_builtin(tmp_path, example, law, gains):
    """The custom spec's C and Python equal the built-in law's, output by output, on the
    verification sequences of the built-in design (relative 1e-12, NaN where NaN)."""
    custom = load_spec(EXAMPLES / f"{example}.toml")
    builtin = builtin_twin(EXAMPLES / f"{example}.toml", law, **gains)
    assert builtin.law == law
    c_ctrl, c_ref = outputs_on_sequences(custom, tmp_path / "c")
    b_ctrl, b_ref = outputs_on_sequences(builtin, tmp_path / "b")
    seqs = verify_sequences(build_model(builtin), b_ref)
    shared = [o for o in COMMON + ("u_eq", "u_n") if o in c_ctrl.outputs and o in b_ctrl.outputs]
    assert set(COMMON) <= set(shared)
    for seq in seqs:
        outs = {}
        for who, ctrl, ref in (("custom", c_ctrl, c_ref), ("builtin", b_ctrl, b_ref)):
            cols = {o: i for i, o in enumerate(ctrl.outputs)}
            c, py = ctrl.run(seq.inputs), run_python(ref, seq.inputs)
            outs[who] = {o: (c[:, cols[o]], py[:, cols[o]]) for o in shared}
        for o in shared:
            for k in (0, 1):  # the C, then the Python reference
                a, b = outs["custom"][o][k], outs["builtin"][o][k]
                assert np.array_equal(np.isnan(a), np.isnan(b)), (seq.name, o)
                ok = ~np.isnan(a)
                scale = np.maximum(np.abs(b[ok]), 1.0)
                rel = np.max(np.abs(a[ok] - b[ok]) / scale) if ok.any() else 0.0
                assert rel <= 1e-12, (seq.name, o, "C" if k == 0 else "Python", rel)


@pytest.mark.slow
@pytest.mark.parametrize("example", ["custom_fosm", "custom_ntsm_ude", "super_twisting"])
@pytest.mark.parametrize("target", ["host", "ppc", "armhf"])
def test_custom_examples_generate_and_verify(tmp_path, example, target, capsys):
    if target != "host":
        need_tool({"ppc": "powerpc-linux-gnu-gcc", "armhf": "arm-linux-gnueabihf-gcc"}[target])
        need_tool({"ppc": "qemu-ppc", "armhf": "qemu-arm"}[target])
    spec = EXAMPLES / f"{example}.toml"
    assert main(["generate", str(spec), "--out", str(tmp_path / "g")]) == 0
    report = verify(tmp_path / "g", target=target)
    assert report.ok, report.format()


@pytest.mark.slow
def test_super_twisting_checks_and_simulates(tmp_path, capsys):
    spec = load_spec(EXAMPLES / "super_twisting.toml")
    res = {r.id: r for r in run_checks(build_model(spec))}
    assert res["c.sigma"].status == "proven" and "sigma' =" in res["c.sigma"].message
    assert res["l.sim"].status == "measured" and res["l.sim"].severity == "pass"
    assert all(r.status in ("proven", "measured") for r in res.values() if r.severity == "pass")
    assert main(["simulate", str(EXAMPLES / "super_twisting.toml"), "--compare", "all", "--out", str(tmp_path / "s"),
                 "--json"]) == 0  # fmt: skip
    doc = json.loads(capsys.readouterr().out)
    assert list(doc["laws"])[0] == "custom" and len(doc["laws"]) == 8


@pytest.mark.slow
def test_sigma_dot_is_derived_and_the_lyapunov_candidate_proven():
    """FOSM restated: sigma' = (1 - beta) e2 - rho sign(sigma) + w, and V = sigma^2/2 has
    V' = -rho |sigma| <= 0 at beta = 1 (the spec's gains)."""
    res = {r.id: r for r in run_checks(build_model(load_spec(EXAMPLES / "custom_fosm.toml")))}
    assert "-beta*e2 + e2 - rho*sign(e1 + e2) + w" in res["c.sigma"].message
    assert res["c.V"].status == "proven" and "at the spec's gains" in res["c.V"].message


def _custom(signals, states=None, gains=None, lyapunov=None, **extra):
    ctl = {"law": "custom", "gains": gains if gains is not None else {"rho": 5.0}, "signals": signals}
    if states is not None:
        ctl["states"] = states
    if lyapunov is not None:
        ctl["lyapunov"] = lyapunov
    doc = make_spec(**{"controller": ctl, **extra})
    return parse_spec(to_toml(doc).encode())


@pytest.mark.slow
def test_a_wrong_lyapunov_candidate_is_not_proven():
    """V = e1^2 for tau = -rho e2: V' = 2 e1 e2 changes sign -- never pass."""
    spec = _custom({"tau": "-rho*e2"}, lyapunov={"V": "e1**2"})
    res = {r.id: r for r in run_checks(build_model(spec))}
    assert res["c.V"].severity == "warning" and res["c.V"].status in ("unproven", "violated")


@pytest.mark.parametrize("signals, states, gains, key", [
    ({"tau": "-rho*zz"}, None, None, "controller.signals.tau"),                    # an undefined name
    ({"sigma": "tau + e1", "tau": "-rho*sigma"}, None, None, "controller.signals.tau"),  # a cycle
    ({"a1": "a2", "a2": "a3", "a3": "a1", "tau": "a1"}, None, None, "controller.signals.a3"),  # a longer one
    ({"tau": "-rho*u"}, None, None, "controller.signals.tau"),                     # tau reads the command it makes
    ({"sigma": "e1 + e2"}, None, None, "controller.signals"),                      # no tau
    ({"tau": "-rho*z"}, {"z": {"init": 0.0}}, None, "controller.states.z.rate"),   # a state without rate
    ({"tau": "-rho*z"}, {"z": "e1"}, None, "controller.states.z"),                 # a state that is not a table
    ({"tau": "-rho*e2", "x": "e1"}, None, None, "controller.signals.x"),          # shadows an input
    ({"tau": "-rho*e2", "e1": "x"}, None, None, "controller.signals.e1"),         # shadows an error
    ({"tau": "-rho*e2", "rho": "1"}, None, None, "controller.signals.rho"),       # shadows a gain
    ({"tau": "-rho*e2"}, {"rho": {"rate": "0"}}, None, "controller.states.rho"),  # a state shadows a gain
    ({"tau": "-rho*e2"}, None, {"rho": 5.0, "m": 1.0}, "controller.gains.m"),     # shadows a plant parameter
    ({"tau": "-rho*e2", "u_raw": "e1"}, None, None, "controller.signals.u_raw"),  # an output of the interface
    ({"tau": "-rho*e2", "cse0": "e1"}, None, None, "controller.signals.cse0"),    # a generated name
    ({"tau": "-rho*e2", "sin": "e1"}, None, None, "controller.signals.sin"),      # a function
    ({"tau": "-rho*e2", "int": "e1"}, None, None, "controller.signals.int"),      # a C keyword
    ({"tau": "-rho*sig(e2, x)"}, None, None, "controller.signals.tau"),           # sig needs a constant exponent
    ({"tau": "-rho*sig(e2, 1/1000)"}, None, None, "controller.signals.tau"),      # too fine an exponent
    ({"tau": "-rho*sat(e2, 1, -1)"}, None, None, "controller.signals.tau"),       # sat's bounds reversed
    ({"tau": "-rho*e2"}, None, {"rho": "a"}, "controller.gains.rho"),             # a gain that is no number
    ({"tau": 3.0}, None, None, "controller.signals.tau"),                          # not an expression string
])  # fmt: skip
def test_bad_custom_law_names_the_key(signals, states, gains, key):
    doc = make_spec(**{"plant.params": {"m": 1.0}, "plant.g": "1/m",
                       "controller": {"law": "custom", "gains": gains if gains is not None else {"rho": 5.0},
                                      "signals": signals, **({"states": states} if states is not None else {})}})  # fmt: skip
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(doc).encode())
    assert exc.value.key == key, (exc.value.key, exc.value.message)


def test_bad_custom_law_is_exit_2_one_line(tmp_path, capsys):
    doc = make_spec(**{"controller": {"law": "custom", "gains": {"rho": 5.0}, "signals": {"tau": "-rho*nope"}}})
    p = tmp_path / "bad.toml"
    p.write_text(to_toml(doc))
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("designer: invalid spec: controller.signals.tau:") and "nope" in err[0]


def test_custom_law_is_not_a_comparison_law():
    doc = make_spec(**{"simulation": {"duration": 1.0, "compare": {"custom": {"rho": 1.0}}}})
    with pytest.raises(SpecError) as exc:
        parse_spec(to_toml(doc).encode())
    assert exc.value.key == "simulation.compare.custom"


def test_extra_signals_are_outputs_and_retune_at_run_time(tmp_path):
    """Signals besides sigma and w_hat are output fields; a gain is a run-time parameter."""
    spec = _custom({"s_mine": "e1 + 2*e2", "tau": "-rho*s_mine"})
    out = write_files(build(spec, run_check=False).files, tmp_path / "g")
    ctrl = open_controller(out)
    assert "s_mine" in ctrl.outputs and "tau" in ctrl.outputs
    row = [0.3, -0.1, 0.0, 0.0, 0.0, 1]
    tau = ctrl.step_row(row)[ctrl.outputs.index("tau")]
    assert tau == pytest.approx(-5.0 * (0.3 - 0.2), rel=1e-15)
    ctrl.params.rho = 7.0
    ctrl.retune()
    ctrl.reset()
    assert ctrl.step_row(row)[ctrl.outputs.index("tau")] == pytest.approx(-7.0 * (0.3 - 0.2), rel=1e-15)
    text = (out / f"{spec.name}.h").read_text()
    assert re.search(r"\bdouble s_mine;", text) and re.search(r"\bdouble rho;", text)
