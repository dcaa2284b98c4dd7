"""The plant FMU: the world of the spec's ``[simulation]`` -- the true plant (the nominal form or the
pneumatic rig), the reference x_d(t), the sensing path and the estimator switch -- so that a
controller FMU and this one close the loop ``designer simulate`` runs.

Its expressions are printed from the same lowered systems (:func:`designer.lowering.build_scenario`),
by the same C printer, as the engine's ``<name>_sim.c``, and the sample is the engine's: at
sample k the outputs are the reference at t_k = k Ts, the measured position (sensor, noise, ADC
and the [io] map where the spec has them) and velocity; doStep(t_k, Ts) applies the held input u
(delay, input gain and, on the rig, the valve map), advances the plant as the engine does (plant_solver,
plant_substeps) and computes the outputs of sample k + 1.  The noise generator starts from the spec's seed.
"""

from __future__ import annotations

import sympy as sp

from ..codegen.c import CPrinter
from ..codegen.view import parts_context, sim_parts, step_view
from ..errors import DesignerError
from ..ir import ParamField
from ..lowering import build_scenario
from ..verification import Generated
from .variables import FmuModel, Variable, number_variables, spec_units, unit_of

__all__ = ["plant_model", "PLANT_TEMPLATE", "NEVER"]

PLANT_TEMPLATE = "fmu/plant.c.jinja"
#: estimator_off_at when the spec never switches the estimator off, s
NEVER = 1e300
#: helpers the plant's printed expressions may call (the template defines these)
_HELPERS = {"sig", "sign", "clamp"}
#: world parameters that do not reach the plant FMU: the engine's early stop
_ENGINE_ONLY = {"abort_e1"}


def _views(scenario):
    """The world's parts printed as the engine prints them: parameters ``pp->``, plant states
    ``ps->``, inputs by name, locals suffixed (the out-parameters carry the plain names)."""

    def printer(names):
        return CPrinter(names, "world_", "double")

    def view(ir):
        return step_view(ir, printer, "double", lambda n: n, lambda n: f"pp->{n}", lambda n: f"ps->{n}",
                         local_ref=lambda n: f"{n}_v")  # fmt: skip

    return parts_context(sim_parts(scenario), view)


def _params(scenario) -> list[ParamField]:
    """The world parameters the printed parts and the sample read: the engine's world minus what
    only its lumped-w column and early stop use."""
    others = {p.name for ir in (scenario.plant_ir, scenario.plant_rates_ir, scenario.observe_ir, scenario.sensor_ir)
              if ir is not None for p in ir.params} | {"plant_substeps", "plant_rk4"}  # fmt: skip
    lumped_only = {p.name for p in scenario.lumped_ir.params} - others
    drop = _ENGINE_ONLY | lumped_only | (set() if scenario.io is not None else {"sensing"})
    return [ParamField(p.name, float(p.value), p.doc) for p in scenario.world_params if p.name not in drop]


def plant_model(gen: Generated, units: dict[str, str] | None = None) -> FmuModel:
    """The plant FMU's model of the checked directory ``gen`` (its spec's ``[simulation]``).

    Parameters
    ----------
    gen : designer.verification.Generated
        From :func:`designer.verification.load_generated`.
    units : dict, optional
        Variable name -> unit; by default the spec's ``[units]``, when it has them.
    """
    spec = gen.spec
    if spec.simulation is None:
        raise DesignerError(f"{spec.name}: the spec has no [simulation] section, so there is no plant to export "
                            "(--closed-loop needs one)")  # fmt: skip
    units = spec_units(spec) if units is None else dict(units)
    sc = build_scenario(spec)
    ctx = _views(sc)
    unknown = set(ctx["helpers"]) - _HELPERS
    if unknown:
        raise DesignerError(f"the plant of {spec.name} needs helpers the plant FMU lacks: {', '.join(sorted(unknown))}")
    params = _params(sc)
    # initial-state parameters and the step and delay line are read once: fixed, not tunable
    initial = {s.name for st in sc.plant_ir.states for s in sp.sympify(st.init).free_symbols}
    fixed = {"Ts", "delay_samples", "plant_substeps", "plant_rk4"} | initial
    ident = f"{spec.name}_plant"
    out = [Variable(p.name, "Real", "parameter", "fixed" if p.name in fixed else "tunable", p.value, p.doc,
                    f"m->pp.{p.name}", unit=unit_of(p.name, units), initial="exact", retune=True)
           for p in params]  # fmt: skip
    off = spec.simulation.estimator_off_at
    out.append(Variable("estimator_off_at", "Real", "parameter", "tunable", NEVER if off is None else float(off),
                        "ude_enable is true while t < estimator_off_at", "m->estimator_off_at",
                        unit=unit_of("time", units), initial="exact"))  # fmt: skip
    out.append(Variable("u", "Real", "input", "continuous", 0.0,
                        "the controller's command, held over each step (delay, input_gain"
                        + (" and the valve map" if sc.valve else "") + " applied here)", "m->u",
                        unit=unit_of("u", units)))  # fmt: skip
    outputs = (("x", "measured position: the controller's x" + (" (sensor, noise, ADC, [io] map)" if sc.io else "")),
               ("y", "velocity: the controller's y"), ("xd", "reference x_d(t)"), ("xd_dot", "dx_d/dt"),
               ("xd_ddot", "d2x_d/dt2"))  # fmt: skip
    for n, d in outputs:
        out.append(Variable(n, "Real", "output", "discrete", None, d, f"m->{n}", unit=unit_of(n, units),
                            initial="calculated"))  # fmt: skip
    out.append(Variable("ude_enable", "Boolean", "output", "discrete", None, "the estimator switch of the scenario",
                        "m->ude_enable", "int", initial="calculated"))  # fmt: skip
    out.append(Variable("x_true", "Real", "output", "discrete", None, "true position, controller frame", "m->x_true",
                        unit=unit_of("x", units), initial="calculated"))  # fmt: skip
    context = dict(
        ctx,
        params=[(p.name, p.value, p.doc) for p in params],
        state_fields=[(st.name, st.doc) for st in sc.plant_ir.states],
        io=sc.io is not None,
        valve=sc.valve,
        max_delay=sc.max_delay,
        seed=int(sc.seed),
        plant_used=set(sc.plant_ir.used("input")),
        rates_used=set(sc.plant_rates_ir.used("input")),
    )
    true = spec.simulation.plant
    plant = "the pneumatic rig" if sc.valve else f"x' = y, y' = {true.f_text} + ({true.g_text}) u + w"
    return FmuModel(
        identifier=ident,
        model_name=ident,
        description=f"the [simulation] world of {spec.name}: {plant}, x_d(t) and the sensing path, the plant integrated between samples as designer simulate does",
        kind="plant",
        variables=number_variables(out),
        sources={},
        model_template=PLANT_TEMPLATE,
        context=context,
        sample_time=float(spec.sample_time),
        stop_time=float(spec.simulation.duration),
        spec_sha256=spec.sha256,
        meta=spec.meta,
        units=units,
    )
