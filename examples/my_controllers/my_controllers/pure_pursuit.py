"""Pure pursuit on the lane reference: steer towards a point ``lookahead`` m ahead on y_ref.

Written against the bare block protocol (``testbench.core.blocks.DiscreteBlock``), without
the optional base class: it needs nothing from the testbench but its settings base.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from testbench.core.settings import PeriodicSettings


@dataclass
class PurePursuitSettings(PeriodicSettings):
    """The [pure_pursuit] table of a scenario."""

    lookahead: float = 30.0    # m ahead of the car, on the reference lane
    l: float = 4.7             # wheelbase the controller assumes (m)
    delta_max: float = 0.3927  # wheel-angle limit (rad)
    period: float = 0.1        # s


class PurePursuit:
    """Pure pursuit lateral control towards the lane reference y_ref."""

    inputs = ("y", "theta", "y_ref")
    outputs = ("delta",)
    settings_type = PurePursuitSettings
    settings_table = "pure_pursuit"

    def __init__(self, settings: PurePursuitSettings) -> None:
        self.settings = settings
        self.name = "pure-pursuit"
        self.period = settings.period

    def reset(self) -> None:
        pass

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        y, theta, y_ref = inputs
        s = self.settings
        alpha = math.atan2(y_ref - y, s.lookahead) - theta
        delta = math.atan(2.0 * s.l * math.sin(alpha) / s.lookahead)
        return np.array([min(max(delta, -s.delta_max), s.delta_max)])
