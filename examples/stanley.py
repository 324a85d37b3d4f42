"""A Stanley lateral controller (Thrun et al. 2006) tracking the lane reference y_ref.

On a straight road the path's heading is 0, so the heading error is theta and the
cross-track error is y - y_ref: delta = -(theta + atan(k (y - y_ref) / v)), saturated.
Run it on the built-in overtake (it reads y_ref, so it gets the overtake reference):

    testbench run --ctrl examples/stanley.py:Stanley --duration 15 --set stanley.k=2
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from testbench.core.blocks import Diagnostics
from testbench.core.controller import Controller
from testbench.core.settings import PeriodicSettings


@dataclass
class StanleySettings(PeriodicSettings):
    """The [stanley] table of a scenario."""

    k: float = 2.0             # cross-track gain (1/s)
    v: float = 30.0            # the speed the controller assumes (m/s): the plant's v
    delta_max: float = 0.3927  # wheel-angle limit (rad)
    period: float = 0.05       # s, a whole multiple of the base step


class Stanley(Controller):
    inputs = ("y", "theta", "y_ref")
    outputs = ("delta",)
    settings_type = StanleySettings
    settings_table = "stanley"

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        y, theta, y_ref = inputs
        s = self.settings
        error = y - y_ref
        delta = -(theta + math.atan(s.k * error / s.v))
        delta = min(max(delta, -s.delta_max), s.delta_max)
        self.diagnostics = Diagnostics("ok", {"cross_track": error, "heading": theta})
        return np.array([delta])
