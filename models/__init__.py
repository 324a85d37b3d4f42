"""Built-in plant models, by the name used on the command line and in scenarios.

Each entry says where the model's FMU sources live (``None``: Python only), which Python
class twins it, and its default signals; ``testbench.assembly.plants.load_plant`` and
``testbench.fmi.build`` look models up here.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any

_HERE = Path(__file__).resolve().parent

FMI_COMMON_DIR = _HERE / "fmi_common"
"""The FMI layer every model's FMU shares (fmi2_api.c, fmi3_api.c, model_api.c/.h)."""


def _load(where: str) -> Any:
    """The object ``module:name`` names, its module imported now."""
    module, _, name = where.partition(":")
    return getattr(importlib.import_module(module), name)


@dataclass(frozen=True)
class ModelSpec:
    """A built-in model. The registry names its twin and defaults by module and name and
    imports them when first asked for (``twin``, ``inputs``, ``outputs``, ``parameters``):
    a run loads only the model it runs, not every twin of the registry."""

    name: str
    """Registry name (``kinematic-bicycle``)."""
    description: str
    """One line for ``testbench list``."""
    twin_at: str
    """``module:Class`` of the Python Plant class with ``from_parameters(parameters, period,
    name)``."""
    defaults_at: str | None = None
    """``module:name`` of the parameter defaults: a dataclass (its default instance's
    fields) or a function of the twin class; None: ``fixed_defaults``."""
    fixed_defaults: tuple[tuple[str, float], ...] = ()
    """Parameter defaults written here, when ``defaults_at`` is None."""
    source_dir: Path | None = None
    """Directory with the FMU sources and model descriptions; ``None`` for Python-only models."""
    model_identifier: str | None = None
    """FMI modelIdentifier (the shared library's name)."""
    fmi_versions: tuple[int, ...] = ()
    """FMI versions the sources can be built for."""
    ignored_parameters: tuple[str, ...] = ()
    """Scenario keys of ``[plant]`` that are not this model's parameters but that the run
    uses elsewhere (``l``: the controllers' model length and the car outline), so
    ``load_plant`` leaves them out instead of refusing them."""

    @property
    def has_fmu(self) -> bool:
        return self.source_dir is not None

    @cached_property
    def twin(self) -> Any:
        """The Python Plant class (imported on first use)."""
        return _load(self.twin_at)

    @property
    def inputs(self) -> tuple[str, ...]:
        """Default input signals (the FMU variables of the same names)."""
        return self.twin.inputs

    @property
    def outputs(self) -> tuple[str, ...]:
        """Default output signals."""
        return self.twin.outputs

    @cached_property
    def parameters(self) -> Mapping[str, float]:
        """Parameter defaults (for listings and role checks; the model itself holds the truth)."""
        if self.defaults_at is None:
            return dict(self.fixed_defaults)
        defaults = _load(self.defaults_at)
        if isinstance(defaults, type):  # a dataclass of parameters
            return {k: float(v) for k, v in vars(defaults()).items()}
        return defaults(self.twin)


_COMMONROAD = "commonroad-vehicle-models {}, vehicle sets {}, steering servo: delta -> x, y, " \
              "theta, ... (Python)"
"""(tests/test_models_registry.py checks the vehicle sets and outputs against the classes.)"""
_LEAD_DEFAULTS = (("x0", 50.0), ("y0", 2.5), ("v", 20.0))

BUILTIN_MODELS: dict[str, ModelSpec] = {
    "kinematic-bicycle": ModelSpec(
        name="kinematic-bicycle",
        description="kinematic single-track model, eq. (2a-c): delta -> x, y, theta (FMU or Python)",
        twin_at="models.kinematic_bicycle.twin:KinematicBicycle",
        defaults_at="models.kinematic_bicycle.twin:BicycleParameters",
        source_dir=_HERE / "kinematic_bicycle",
        model_identifier="kinematic_bicycle",
        fmi_versions=(2, 3),
    ),
    "dynamic-single-track": ModelSpec(
        name="dynamic-single-track",
        description="dynamic single-track, Pacejka tyres saturating with mu, constant v: "
                    "delta -> x, y, theta (yaw), beta, r, ay (FMU or Python)",
        twin_at="models.dynamic_single_track.twin:DynamicSingleTrack",
        defaults_at="models.dynamic_single_track.twin:DynamicSingleTrackParameters",
        source_dir=_HERE / "dynamic_single_track",
        model_identifier="dynamic_single_track",
        fmi_versions=(2, 3),
        ignored_parameters=("l",),
    ),
    **{name: ModelSpec(
        name=name,
        description=_COMMONROAD.format(what, sets),
        twin_at=f"models.commonroad:{cls}",
        defaults_at="models.commonroad:parameter_defaults",
        ignored_parameters=("l",),
    ) for name, cls, what, sets in (
        ("commonroad-ks", "CommonRoadKS", "kinematic single-track (rear axle)", "1-4"),
        ("commonroad-st", "CommonRoadST", "single-track, linear tyres", "1-3"),
        ("commonroad-mb", "CommonRoadMB", "multi-body, 29 states", "1-3"))},
    "lead-vehicle": ModelSpec(
        name="lead-vehicle",
        description="leading car at constant speed in a constant lane: lead_x, lead_y, lead_v (Python)",
        twin_at="models.lead_vehicle:LeadVehicle",
        fixed_defaults=_LEAD_DEFAULTS,
    ),
    "lead-vehicle-fmu": ModelSpec(
        name="lead-vehicle-fmu",
        description="leading car at constant speed in a constant lane as its own FMU: "
                    "lead_x, lead_y, lead_v (FMU or Python)",
        twin_at="models.lead_vehicle:LeadVehicle",
        fixed_defaults=_LEAD_DEFAULTS,
        source_dir=_HERE / "lead_vehicle_fmu",
        model_identifier="lead_vehicle",
        fmi_versions=(2, 3),
    ),
    "steering-actuator": ModelSpec(
        name="steering-actuator",
        description="steering actuator: saturation, rate limit, first-order lag: u -> y "
                    "(FMU or Python; a pure saturation has direct feedthrough)",
        twin_at="models.steering_actuator.twin:SteeringActuatorTwin",
        defaults_at="models.steering_actuator.twin:SteeringActuatorParameters",
        source_dir=_HERE / "steering_actuator",
        model_identifier="steering_actuator",
        fmi_versions=(2, 3),
    ),
}

__all__ = ["BUILTIN_MODELS", "ModelSpec"]
