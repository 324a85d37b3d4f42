"""Reference blocks: they tell a controller which lane to aim for.

PID only follows a reference it is given (the paper's point against it); in the overtake
scenario this block is the whole "planner": it switches to the passing lane when the gap to
the lead car falls below the safety distance x_s and back once the ego car is x_s ahead.
"""

from __future__ import annotations

import numpy as np

from testbench.core.blocks import Diagnostics


class LaneReference:
    """A constant lateral reference y_ref."""

    inputs: tuple[str, ...] = ()
    outputs = ("y_ref",)

    def __init__(self, y_ref: float, period: float, name: str = "reference") -> None:
        self.name = name
        self.period = period
        self.y_ref = y_ref
        self.diagnostics: Diagnostics | None = None

    def reset(self) -> None:
        pass

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        return np.array([self.y_ref])


class OvertakeReference:
    """Right lane until the lead car is closer than x_s ahead, left lane until it is x_s behind."""

    inputs = ("x", "lead_x")
    outputs = ("y_ref",)

    def __init__(
        self, travel_y: float, passing_y: float, x_s: float, period: float,
        name: str = "reference",
    ) -> None:
        self.name = name
        self.period = period
        self.travel_y = travel_y
        self.passing_y = passing_y
        self.x_s = x_s
        self.diagnostics: Diagnostics | None = None
        self.reset()

    def reset(self) -> None:
        self._passing = False

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        gap = float(inputs[1] - inputs[0])  # lead ahead of ego: positive
        if not self._passing and 0 <= gap < self.x_s:
            self._passing = True
        elif self._passing and gap < -self.x_s:
            self._passing = False
        self.diagnostics = Diagnostics("passing" if self._passing else "travelling", {"gap": gap})
        return np.array([self.passing_y if self._passing else self.travel_y])
