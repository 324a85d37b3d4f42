"""The dynamic single-track model: FMU sources (C, FMI 2.0 and 3.0) and the Python twin.

Lateral and yaw dynamics at constant speed with simplified Pacejka tyre forces that
saturate at mu * Fz, for model-mismatch studies against controllers that predict with the
kinematic bicycle. The layout is the kinematic bicycle's: ``model.c`` holds the equations
and the integrator (documented in ``model.h``); the shared FMI layer of
``models/fmi_common`` wraps it; ``modelDescription.fmi2.xml`` / ``modelDescription.fmi3.xml`` and
``buildDescription.xml`` describe them; ``twin.DynamicSingleTrack`` is the same model in
Python.
"""

from pathlib import Path

from models.dynamic_single_track.twin import DynamicSingleTrack, DynamicSingleTrackParameters

SOURCE_DIR = Path(__file__).resolve().parent

__all__ = ["SOURCE_DIR", "DynamicSingleTrack", "DynamicSingleTrackParameters"]
