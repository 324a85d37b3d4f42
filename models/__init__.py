"""Built-in plant models, by the name used on the command line and in scenarios.

Each entry says where the model's FMU sources live (``None``: Python only), which Python
class twins it, and its default signals; ``testbench.plants.load_plant`` and
``testbench.fmu_build`` look models up here.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from models.kinematic_bicycle import SOURCE_DIR as _BICYCLE_DIR
from models.kinematic_bicycle import BicycleParameters, KinematicBicycle
from models.lead_vehicle import LeadVehicle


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
    "lead-vehicle": ModelSpec(
        name="lead-vehicle",
        description="leading car at constant speed in a constant lane: lead_x, lead_y, lead_v (Python)",
        twin=LeadVehicle,
        inputs=LeadVehicle.inputs,
        outputs=LeadVehicle.outputs,
        parameters={"x0": 50.0, "y0": 2.5, "v": 20.0},
    ),
}

__all__ = ["BUILTIN_MODELS", "ModelSpec"]
