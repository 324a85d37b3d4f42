"""The vehicle of the reference study, in one place: every default of its size comes from here.

The paper's cars are 4.7 m long and 1.8 m wide (section II), and its kinematic model takes
the car's length as the wheelbase l of eq. (2). The testbench keeps the three apart, since a
foreign plant or a mismatch study gives them different values, but they share these defaults.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VehicleGeometry:
    """Wheelbase of the model and the outline of the car (m)."""

    wheelbase: float = 4.7
    """l of eq. (2): the paper takes the car's length."""
    length: float = 4.7
    """Length of the car's rectangle, for clearances and pictures."""
    width: float = 1.8
    """Width of the car's rectangle."""


STUDY_VEHICLE = VehicleGeometry()
"""The car of the paper (both the ego car and the lead car)."""

STUDY_SPEED = 30.0
"""The ego car's speed in the paper, m/s (v of eq. 2)."""
