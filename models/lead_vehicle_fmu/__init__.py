"""The lead vehicle as its own FMU (C, FMI 2.0 and 3.0 Co-Simulation), for multi-FMU systems.

The layout is the kinematic bicycle's: ``model.c`` holds the closed-form motion (documented
in ``model.h``); the shared FMI layer of ``models/fmi_common`` wraps it;
``modelDescription.fmi2.xml`` / ``modelDescription.fmi3.xml`` and ``buildDescription.xml``
describe them. Its Python twin is ``models.lead_vehicle.LeadVehicle`` (the same equations
without manoeuvres), so FMU and twin agree bit for bit.
"""

from pathlib import Path

from models.lead_vehicle_fmu.twin import LeadVehicle

SOURCE_DIR = Path(__file__).resolve().parent

__all__ = ["SOURCE_DIR", "LeadVehicle"]
