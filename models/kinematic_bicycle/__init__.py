"""The kinematic bicycle of eq. (2a-c): FMU sources (C, FMI 2.0 and 3.0) and the Python twin.

``model.c`` holds the equations and the integrator; the shared FMI layer of
``models/fmi_common`` wraps it (with Model Exchange: ``MODEL_HAS_ME`` in ``model.h``);
``modelDescription.fmi2.xml`` / ``modelDescription.fmi3.xml`` and ``buildDescription.xml``
describe them. ``testbench.fmi.build`` compiles them into an .fmu;
``twin.KinematicBicycle`` is the same model in Python, used when no C compiler is present.
"""

from pathlib import Path

from models.kinematic_bicycle.twin import BicycleParameters, KinematicBicycle

SOURCE_DIR = Path(__file__).resolve().parent

__all__ = ["SOURCE_DIR", "BicycleParameters", "KinematicBicycle"]
