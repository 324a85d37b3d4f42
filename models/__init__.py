"""Built-in plant models, by the name used on the command line and in scenarios.

Each entry says where the model's FMU sources live (``None``: Python only), which Python
class twins it, and its default signals; ``testbench.assembly.plants.load_plant`` and
``testbench.fmi.build`` look models up here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from models.commonroad import CommonRoadKS, CommonRoadMB, CommonRoadST, parameter_defaults
from models.dynamic_single_track import SOURCE_DIR as _DYNAMIC_DIR
from models.dynamic_single_track import DynamicSingleTrack, DynamicSingleTrackParameters
from models.kinematic_bicycle import SOURCE_DIR as _BICYCLE_DIR
from models.kinematic_bicycle import BicycleParameters, KinematicBicycle
from models.lead_vehicle import LeadVehicle
from models.lead_vehicle_fmu import SOURCE_DIR as _LEAD_DIR
from models.steering_actuator import SOURCE_DIR as _ACTUATOR_DIR
from models.steering_actuator import SteeringActuatorParameters, SteeringActuatorTwin

FMI_COMMON_DIR = Path(__file__).resolve().parent / "fmi_common"
"""The FMI layer every model's FMU shares (fmi2_api.c, fmi3_api.c, model_api.c/.h)."""


@dataclass(frozen=True)
class ModelSpec:
    """A built-in model."""

    name: str
    """Registry name (``kinematic-bicycle``)."""
    description: str
    """One line for ``testbench list``."""
    twin: Any
    """Python Plant class with ``from_parameters(parameters, period, name)``."""
    inputs: tuple[str, ...]
    """Default input signals (the FMU variables of the same names)."""
    outputs: tuple[str, ...]
    """Default output signals."""
    parameters: Mapping[str, float] = field(default_factory=dict)
    """Parameter defaults (for listings; the model itself holds the truth)."""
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


BUILTIN_MODELS: dict[str, ModelSpec] = {
    "kinematic-bicycle": ModelSpec(
        name="kinematic-bicycle",
        description="kinematic single-track model, eq. (2a-c): delta -> x, y, theta (FMU or Python)",
        twin=KinematicBicycle,
        inputs=KinematicBicycle.inputs,
        outputs=KinematicBicycle.outputs,
        parameters={k: float(v) for k, v in vars(BicycleParameters()).items()},
        source_dir=_BICYCLE_DIR,
        model_identifier="kinematic_bicycle",
        fmi_versions=(2, 3),
    ),
    "dynamic-single-track": ModelSpec(
        name="dynamic-single-track",
        description="dynamic single-track, Pacejka tyres saturating with mu, constant v: "
                    "delta -> x, y, theta (yaw), beta, r, ay (FMU or Python)",
        twin=DynamicSingleTrack,
        inputs=DynamicSingleTrack.inputs,
        outputs=DynamicSingleTrack.outputs,
        parameters={k: float(v) for k, v in vars(DynamicSingleTrackParameters()).items()},
        source_dir=_DYNAMIC_DIR,
        model_identifier="dynamic_single_track",
        fmi_versions=(2, 3),
        ignored_parameters=("l",),
    ),
    **{cls.MODEL: ModelSpec(
        name=cls.MODEL,
        description=f"commonroad-vehicle-models {what}, vehicle sets "
                    f"{cls.VEHICLES[0]}-{cls.VEHICLES[-1]}, steering servo: delta -> "
                    f"{', '.join(cls.outputs[:3])}, ... (Python)",
        twin=cls,
        inputs=cls.inputs,
        outputs=cls.outputs,
        parameters=parameter_defaults(cls),
        ignored_parameters=("l",),
    ) for cls, what in ((CommonRoadKS, "kinematic single-track (rear axle)"),
                        (CommonRoadST, "single-track, linear tyres"),
                        (CommonRoadMB, "multi-body, 29 states"))},
    "lead-vehicle": ModelSpec(
        name="lead-vehicle",
        description="leading car at constant speed in a constant lane: lead_x, lead_y, lead_v (Python)",
        twin=LeadVehicle,
        inputs=LeadVehicle.inputs,
        outputs=LeadVehicle.outputs,
        parameters={"x0": 50.0, "y0": 2.5, "v": 20.0},
    ),
    "lead-vehicle-fmu": ModelSpec(
        name="lead-vehicle-fmu",
        description="leading car at constant speed in a constant lane as its own FMU: "
                    "lead_x, lead_y, lead_v (FMU or Python)",
        twin=LeadVehicle,
        inputs=LeadVehicle.inputs,
        outputs=LeadVehicle.outputs,
        parameters={"x0": 50.0, "y0": 2.5, "v": 20.0},
        source_dir=_LEAD_DIR,
        model_identifier="lead_vehicle",
        fmi_versions=(2, 3),
    ),
    "steering-actuator": ModelSpec(
        name="steering-actuator",
        description="steering actuator: saturation, rate limit, first-order lag: u -> y "
                    "(FMU or Python; a pure saturation has direct feedthrough)",
        twin=SteeringActuatorTwin,
        inputs=SteeringActuatorTwin.inputs,
        outputs=SteeringActuatorTwin.outputs,
        parameters={k: float(v) for k, v in vars(SteeringActuatorParameters()).items()},
        source_dir=_ACTUATOR_DIR,
        model_identifier="steering_actuator",
        fmi_versions=(2, 3),
    ),
}

__all__ = ["BUILTIN_MODELS", "ModelSpec"]
