"""Closed-loop simulation speed: designer's C engine against python-control.

The same loop -- the paper example's NTSM+UDE controller on the double integrator (27), with the
paper scenario's reference and disturbance, the plant integrated between samples with u held by
the engine's own solver (``[simulation] plant_solver``: ``plant_substeps`` classical RK4 steps a
sample, the disturbance at the stage times) -- is run

* through python-control, the way a python-control user would: one discrete-time ``nlsys``
  whose update function steps the generated Python reference controller and the RK4 plant,
  simulated by ``control.input_output_response``;
* through ``designer simulate``'s engine: generated C controller and generated C plant, the loop
  in C, called once through ctypes.

Both must agree to the last bit (same arithmetic: the reference is the oracle the C is verified
against, and the RK4 stages are the same operations).  Then the six-law comparison (7 loops with
both estimators, 20 s each at 1e-4 s) is timed on the engine.  Prints steps/s for both and a last
line ``ratio: N`` (engine / python-control).  ``--quick`` (what the test suite runs): 0.1 s of
python-control and the comparison over 2 s, once.

    python benchmarks/sim_speed.py [--seconds 2.0] [--quick]
"""

from __future__ import annotations

import argparse
import math
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import control as ct
import numpy as np

from designer.engine import Loop
from designer.sim import variants
from designer.spec import load_spec

ROOT = Path(__file__).resolve().parent.parent


def disturbance(t):
    """The scenario's w(t), as the engine prints it: 1/2 + (1/2) sin 2t + (3/10) sin 5t."""
    return (1.0 / 2.0) + (1.0 / 2.0) * math.sin(2.0 * t) + (3.0 / 10.0) * math.sin(5.0 * t)


def rk4_plant(x, y, t, u, ts, substeps):
    """The double integrator x' = y, y' = u + w(t) over one sample with u held: ``substeps``
    classical RK4 steps, the same operations in the same order as the engine's plant_substep."""
    h = ts / float(substeps)
    for i in range(substeps):
        ti = t + float(i) * h
        k1x, k1y = y, u + disturbance(ti)
        zy = y + 0.5 * h * k1y
        k2x, k2y = zy, u + disturbance(ti + 0.5 * h)
        zy = y + 0.5 * h * k2y
        k3x, k3y = zy, u + disturbance(ti + 0.5 * h)
        zy = y + h * k3y
        k4x, k4y = zy, u + disturbance(ti + h)
        x = x + (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
        y = y + (h / 6.0) * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
    return x, y


def python_control_loop(loop, n):
    spec = loop.spec
    ts = spec.sample_time
    assert loop.world_defaults["plant_rk4"] == 1.0, "the benchmark's plant is the engine's RK4"
    substeps = int(loop.world_defaults["plant_substeps"])
    ref, _ = loop.python_modules()  # the generated Python reference, executed from its printed text
    ctrl = ref.Controller()
    names = ref.STATES

    def updfcn(t, x, u, params):
        # x = [plant x, plant y, controller states...]; reference and disturbance of the scenario
        xd, xdd, xddd = math.sin(t), math.cos(t), -math.sin(t)
        for i, nm in enumerate(names):
            setattr(ctrl.state, nm, x[2 + i])
        out = ctrl.step(x[0], x[1], xd, xdd, xddd, ude_enable=1)
        nxt = list(rk4_plant(x[0], x[1], t, out.u, ts, substeps))
        return np.array(nxt + [getattr(ctrl.state, nm) for nm in names])

    sys = ct.nlsys(updfcn, lambda t, x, u, params: x, inputs=0, states=2 + len(names), outputs=2 + len(names), dt=ts)
    T = np.arange(n) * ts
    x0 = [spec.simulation.x0, spec.simulation.y0] + [0.0] * len(names)
    t0 = time.perf_counter()
    resp = ct.input_output_response(sys, T, 0, x0)
    return resp.states, time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=2.0, help="simulated time for the python-control run")
    ap.add_argument("--quick", action="store_true", help="0.1 s of python-control, the comparison over 2 s once")
    args = ap.parse_args()
    seconds, repeats = (0.1, 1) if args.quick else (args.seconds, 5)
    spec = load_spec(ROOT / "examples" / "paper_sim.toml")
    assert spec.simulation.reference_text == "sin(t)" and "0.3*sin(5*t)" in spec.simulation.disturbance_text
    if spec.simulation is not None:
        loops = [Loop(s) for _, s in variants(spec, True)]  # compiled once each (from the cache if built)
        main_loop = loops[0]
        n = round(seconds / spec.sample_time)
        states, pc_seconds = python_control_loop(main_loop, n)
        log = main_loop.run(n, cols=None)
        col = main_loop.col
        # python-control reports the state at each sample; the engine logs the state at sample k
        dx = float(np.max(np.abs(states[0] - log[:, col["x"]])))
        dy = float(np.max(np.abs(states[1] - log[:, col["y"]])))
        print(f"agreement over {n} steps: max |dx| = {dx:.3g}, max |dy| = {dy:.3g}")
        assert dx == 0.0 and dy == 0.0, "python-control and the engine disagree"
        pc_rate = n / pc_seconds
        print(f"python-control input_output_response (discrete nlsys): {n} steps in {pc_seconds:.2f} s "
              f"= {pc_rate:.3g} steps/s")  # fmt: skip

        full = main_loop.samples(2.0 if args.quick else spec.simulation.duration)
        best = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            with ThreadPoolExecutor(max_workers=2) as pool:
                list(pool.map(lambda lp: lp.run(full, cols=None), loops))
            best = min(best, time.perf_counter() - t0)
        steps = full * len(loops)
        rate = steps / best
        print(f"designer engine, six-law comparison ({len(loops)} loops x {full} steps): {steps} steps in "
              f"{best:.3f} s = {rate:.3g} steps/s (best of {repeats}, 2 threads)")  # fmt: skip
        print(f"ratio: {rate / pc_rate:.0f}")


if __name__ == "__main__":
    main()
