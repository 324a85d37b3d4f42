"""The leading car of the study: constant speed in a constant lane (section II)."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from testbench.errors import ScenarioError
from testbench.suggest import unknown_parameters

_EMPTY = np.zeros(0)


class LeadVehicle:
    """A Plant with no inputs and outputs ``lead_x``, ``lead_y``, ``lead_v``.

    The position after a step is ``x0 + v * (t + dt)``, computed from the step's end time
    rather than accumulated, so it carries no rounding drift however long the run.
    """

    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ("lead_x", "lead_y", "lead_v")
    PARAMETERS = ("x0", "y0", "v")

    def __init__(self, x0: float = 50.0, y0: float = 2.5, v: float = 20.0, period: float = 0.01,
                 name: str = "lead") -> None:
        for key, value in (("x0", x0), ("y0", y0), ("v", v)):
            if not math.isfinite(value):
                raise ScenarioError(f"{name} (lead-vehicle): parameter {key} must be finite, "
                                    f"got {value}")
        self.name = name
        self.period = period
        self.x0, self.y0, self.v = float(x0), float(y0), float(v)
        self.reset()

    @classmethod
    def from_parameters(cls, parameters: Mapping[str, float] | None, period: float,
                        name: str = "lead") -> LeadVehicle:
        """The constructor the model registry calls."""
        values = dict(parameters or {})
        problem = unknown_parameters(values, cls.PARAMETERS, f"{name} (lead-vehicle)")
        if problem:
            raise ScenarioError(problem)
        return cls(**{k: float(v) for k, v in values.items()}, period=period, name=name)

    def reset(self) -> None:
        self.x = self.x0

    def set_inputs(self, values: np.ndarray) -> None:
        """No inputs."""

    def do_step(self, t: float, dt: float) -> None:
        self.x = self.x0 + self.v * (t + dt)

    def get_outputs(self) -> np.ndarray:
        return np.array((self.x, self.y0, self.v))

    def close(self) -> None:
        """Nothing to release."""
