"""A unicycle plant of your own: constant speed v, yaw rate v / l * tan(delta), each step
integrated exactly (with delta held over the step the car drives an arc).

The kinematic bicycle of the paper has the same equations (it integrates them with RK4),
so under the same controller the two trajectories agree to integration error:

    testbench run examples/unicycle.py:Unicycle --ctrl pid --duration 15
"""

from __future__ import annotations

import math

import numpy as np


class Unicycle:
    """Input delta (rad); outputs x, y, theta. [plant] keys are the constructor's keywords."""

    inputs = ("delta",)
    outputs = ("x", "y", "theta")

    def __init__(self, v: float = 30.0, l: float = 4.7, x0: float = 0.0, y0: float = 2.5,
                 theta0: float = 0.0, period: float = 0.01, name: str = "plant") -> None:
        self.v, self.l, self.start = v, l, (x0, y0, theta0)
        self.period, self.name = period, name
        self.reset()

    def reset(self) -> None:
        self.x, self.y, self.theta = self.start
        self.delta = 0.0

    def set_inputs(self, values: np.ndarray) -> None:
        self.delta = float(values[0])

    def do_step(self, t: float, dt: float) -> None:
        rate = self.v / self.l * math.tan(self.delta)
        theta = self.theta + rate * dt
        if abs(rate) > 1e-12:  # an arc of radius v / rate
            self.x += self.v / rate * (math.sin(theta) - math.sin(self.theta))
            self.y -= self.v / rate * (math.cos(theta) - math.cos(self.theta))
        else:
            self.x += self.v * dt * math.cos(self.theta)
            self.y += self.v * dt * math.sin(self.theta)
        self.theta = theta

    def get_outputs(self) -> np.ndarray:
        return np.array([self.x, self.y, self.theta])

    def close(self) -> None:
        pass
