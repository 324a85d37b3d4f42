"""A steering actuator as its own FMU (C, FMI 2.0 and 3.0 Co-Simulation): saturation, rate
limit and an exact first-order lag between a controller and a vehicle.

The layout is the kinematic bicycle's: ``model.c`` holds the equations (documented in
``model.h``, including when the actuator has direct feedthrough); the shared FMI
layer of ``models/fmi_common`` wraps it; ``modelDescription.fmi2.xml`` /
``modelDescription.fmi3.xml`` and ``buildDescription.xml`` describe them;
``twin.SteeringActuatorTwin`` is the same model in Python.
"""

from pathlib import Path

from models.steering_actuator.twin import SteeringActuatorParameters, SteeringActuatorTwin

SOURCE_DIR = Path(__file__).resolve().parent

__all__ = ["SOURCE_DIR", "SteeringActuatorParameters", "SteeringActuatorTwin"]
