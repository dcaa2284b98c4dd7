"""Section VI: the rig plant, the differentiator, [io] scaling, the fixed-rate entry and SIL."""

import math
import subprocess

import numpy as np
import pytest

from conftest import EXAMPLES, need_tool, without_table
from designer.build import build
from designer.util.files import write_files
from designer.engine import Loop
from designer.sim import simulate
from designer.plants.pneumatic import PARAMETERS
from designer.spec import load_spec, parse_spec
from designer.verification import load_reference, verify
from designer.util.cc import flags as cc_flags


def rig_spec(duration=4.0, off=2.0, settle=0.5):
    text = (EXAMPLES / "pneumatic_rig.toml").read_text()
    text = text.replace("duration = 60.0", f"duration = {duration}").replace("estimator_off_at = 30.0",
                                                                             f"estimator_off_at = {off}")  # fmt: skip
    text = text.replace("settle_time = 10.0", f"settle_time = {settle}")
    # the experiment's keys and the rig's model, not its uncertainty: two worlds, not ten
    return parse_spec(without_table(text, "uncertainty").encode())


def test_every_rig_parameter_has_a_source():
    for name, (value, unit, source) in PARAMETERS.items():
        assert value > 0 and unit and source, name
        assert "assumed" in source or any(w in source for w in ("Section", "MPYE", "supply", "air", "standard",
                                                                "Richer", "Canudas")), name


def test_choked_flow_closed_form():
    """The choked orifice: C_d A p_u sqrt(k/(R T)) (2/(k+1))^((k+1)/(2(k-1))) (ISO 6358 /
    Saint-Venant), and the flow continuous at the critical ratio."""
    import sympy as sp

    from designer.plants.pneumatic import _flow
    from designer.symbolic.nodes import elementary

    k = 1.4
    S = {n: sp.Symbol(n, positive=True) for n in PARAMETERS}
    vals = {S[n]: v for n, (v, _, _) in PARAMETERS.items()}
    pu, pd = 7e5, 1e5  # far below the critical ratio: choked
    got = float(_flow(sp.Float(pu), sp.Float(pd), S["a_max"], {"kappa": k}, S).subs(vals))
    expected = 0.8 * 1.48e-5 * pu * math.sqrt(k / (287.0 * 293.15)) * (2 / (k + 1)) ** ((k + 1) / (2 * (k - 1)))
    assert got == pytest.approx(expected, rel=1e-12)
    back = float(_flow(sp.Float(pd), sp.Float(pu), S["a_max"], {"kappa": k}, S).subs(vals))
    assert back == pytest.approx(-expected, rel=1e-12)  # the sign of p_u - p_d
    r_cr = (2 / (k + 1)) ** (k / (k - 1))
    at = [float(elementary(_flow(sp.Float(pu), sp.Float(pu * r), S["a_max"], {"kappa": k}, S)).subs(vals))
          for r in (r_cr * (1 - 1e-9), r_cr * (1 + 1e-9))]
    assert at[0] == pytest.approx(expected, rel=1e-12) and at[1] == pytest.approx(expected, rel=1e-8)


@pytest.mark.slow
def test_isr_generated_and_strict(tmp_path):
    need_tool("gcc")
    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    # the code is the subject, not the verdicts: the rig as shipped fails (l.sim) on its own model
    out = write_files(build(spec, run_check=False).files, tmp_path / "g")
    assert (out / "pneumatic_rig_isr.h").is_file() and (out / "pneumatic_rig_isr.c").is_file()
    strict = [*cc_flags("std", "warnings", "warnings_extra", "exact"), f"-I{out}"]
    res = subprocess.run(["gcc", *strict, "-c", str(out / "pneumatic_rig_isr.c"), "-o", str(tmp_path / "i.o")],
                         capture_output=True, text=True)  # fmt: skip
    assert res.returncode == 0, res.stderr


HOOKS = r"""
#include "pneumatic_rig_isr.h"
#include <stdio.h>
static double clock_s, volts_in = 5.0, volts_out;
static int reenter;
double pneumatic_rig_io_read_position_volts(void) { if (reenter) { reenter = 0; pneumatic_rig_isr(); } return volts_in; }
void pneumatic_rig_io_write_valve_volts(double v) { volts_out = v; }
double pneumatic_rig_io_time(void) { return clock_s; }
int pneumatic_rig_io_ude_enable(void) { return 1; }
int main(void) {
    pneumatic_rig_isr_ctx_t *c;
    int k;
    pneumatic_rig_isr_init();
    c = pneumatic_rig_isr_context();
    for (k = 0; k < 10; ++k) { clock_s = k * 1e-4; pneumatic_rig_isr(); }
    printf("%lu %lu %.17g %.17g %.17g\n", c->ticks, c->overruns, c->in.x, volts_out, c->in.xd_dot);
    clock_s = 12e-4; pneumatic_rig_isr();            /* two periods late: two samples lost */
    printf("%lu %lu\n", c->ticks, c->overruns);
    reenter = 1; clock_s = 13e-4; pneumatic_rig_isr(); /* the hook re-enters the ISR: one overrun */
    printf("%lu %lu\n", c->ticks, c->overruns);
    return 0;
}
"""


@pytest.mark.slow
def test_isr_scaling_timing_and_overruns(tmp_path):
    need_tool("gcc")
    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    # the code is the subject, not the verdicts: the rig as shipped fails (l.sim) on its own model
    out = write_files(build(spec, run_check=False).files, tmp_path / "g")
    main = tmp_path / "main.c"
    main.write_text(HOOKS)
    exe = tmp_path / "a.out"
    subprocess.run(["gcc", "-std=c99", f"-I{out}", str(main), str(out / "pneumatic_rig_isr.c"),
                    str(out / "pneumatic_rig.c"), "-lm", "-o", str(exe)], check=True)  # fmt: skip
    lines = subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout.split("\n")
    ticks, overruns, x, vout, xd_dot = lines[0].split()
    assert (int(ticks), int(overruns)) == (10, 0)
    assert float(x) == 0.0  # 5 V at 0-10 V over 0.5 m, minus the 0.25 m offset: mid-stroke
    assert float(xd_dot) == pytest.approx(0.08 * 0.2 * math.cos(0.2 * 9e-4), rel=1e-15)  # at t = ticks*Ts
    assert 0.0 <= float(vout) <= 10.0
    assert lines[1].split() == ["11", "2"]
    assert lines[2].split() == ["12", "3"]


@pytest.mark.slow
def test_sil_matches_simulation(tmp_path):
    """The ISR run against the simulated rig (hooks) and the engine's loop give the same run."""
    need_tool("gcc")
    spec = rig_spec(duration=2.0, off=1.0)
    b = Loop(spec)
    n = int(round(spec.simulation.duration / spec.sample_time))
    sim, _ = b.run(n, cols=None, ude_off_at=1.0, timed=True)
    sil, _ = (b.run_sil(n, 1.0), 0.0)
    assert sim.shape == sil.shape == (n, len(b.columns))
    assert np.array_equal(sim, sil)
    col = {c: i for i, c in enumerate(b.columns)}
    assert np.all(sim[sim[:, 0] >= 1.0, col["u_n"]] == 0.0)  # the estimator is off after 1 s
    assert np.all((sim[:, col["u_plant"]] >= 0.0) & (sim[:, col["u_plant"]] <= 10.0))  # valve volts, saturated


@pytest.mark.slow
def test_python_loop_matches_c_loop_with_noise_and_adc(tmp_path):
    need_tool("gcc")
    spec = rig_spec(duration=0.5, off=0.25)
    b = Loop(spec)
    n = int(round(spec.simulation.duration / spec.sample_time))
    c_log, _ = b.run(n, cols=None, ude_off_at=0.25, timed=True)
    py_log = b.run_python(n, 0.25)
    col = {c: i for i, c in enumerate(b.columns)}
    q = 20.0 / 2**16 * 0.5 / 10.0  # one ADC step in metres
    dx = np.diff(np.unique(np.round(c_log[:, col["x_meas"]] / q, 6)))
    assert np.allclose(dx, np.round(dx))  # the measured position moves in whole ADC steps
    assert np.max(np.abs(c_log - py_log)) <= 1e-9 * max(1.0, np.max(np.abs(py_log)))


@pytest.mark.slow
def test_experiment_json_keys(tmp_path):
    need_tool("gcc")
    doc = simulate(rig_spec(), out_dir=tmp_path, python_check=False, progress=False)
    assert doc["e1_rms_with_estimator"] is not None and doc["e1_rms_without_estimator"] is not None
    assert doc["experiment"]["window_with_estimator"] == [0.5, 2.0]
    for f in ("fig12_x.png", "fig13_e1.png", "fig16_u_volts.png", "fig17_w_hat.png", "fig_velocity.png"):
        assert (tmp_path / f).is_file() and f in doc["figures"]


@pytest.mark.slow
def test_verify_covers_the_differentiator(tmp_path):
    need_tool("gcc")
    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    # the code is the subject, not the verdicts: the rig as shipped fails (l.sim) on its own model
    rep = verify(write_files(build(spec, run_check=False).files, tmp_path / "g"))
    assert rep.ok
    names = {r.output for r in rep.rows}
    assert {"y_hat", "zd0'", "zd1'"} <= names


def test_differentiator_ignores_measured_velocity(tmp_path):
    spec = load_spec(EXAMPLES / "pneumatic_rig.toml")
    ref = load_reference(write_files(build(spec, run_check=False).files, tmp_path / "g"))
    a, b = ref.Controller(), ref.Controller()
    for k in range(200):
        x = 0.01 * math.sin(k * 1e-3)
        oa, ob = a.step(x, 0.0, 0.0, 0.0, 0.0), b.step(x, 123.0, 0.0, 0.0, 0.0)
    assert oa == ob and oa.y_hat != 0.0


@pytest.mark.slow
@pytest.mark.parametrize("x0", [math.nan, math.inf, -math.inf])
def test_python_twin_stops_like_the_c_loop_on_a_non_finite_position(x0):
    """A non-finite position reaches the ADC: C's floor passes it through and the loop stops on
    that row; the Python twin's math.floor raised (ValueError on NaN: designer simulate exit 3)."""
    lp = Loop(rig_spec())
    c = lp.run(50, cols=None, world={"x0": x0})
    p = lp.run_python(50, world={"x0": x0})
    assert c.shape == p.shape == (1, len(lp.columns))
    assert np.array_equal(c, p, equal_nan=True)
