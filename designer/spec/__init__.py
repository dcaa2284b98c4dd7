"""The only TOML reader: a design spec, validated completely before anything else runs.

Sections, expressions over the function catalogue, the [analysis], [requirements] and [uncertainty] tables and
the reserved names; every failure is a :class:`~designer.errors.SpecError` naming the key.
"""

from .analysis import AnalysisSpec, RequirementsSpec
from .expressions import parse_expression
from .load import (
    MAX_SPEC_BYTES,
    ActuatorSpec,
    CheckSpec,
    DifferentiatorSpec,
    IoSpec,
    LimitsSpec,
    PlantSpec,
    SimulationSpec,
    Spec,
    load_spec,
    parse_spec,
)
from .tune import TuneSpec
from .uncertainty import UncertaintySpec

__all__ = ["load_spec", "parse_spec", "parse_expression", "Spec", "PlantSpec", "ActuatorSpec", "LimitsSpec",
           "CheckSpec", "DifferentiatorSpec", "IoSpec", "SimulationSpec", "AnalysisSpec", "RequirementsSpec",
           "UncertaintySpec", "TuneSpec", "MAX_SPEC_BYTES"]  # fmt: skip
