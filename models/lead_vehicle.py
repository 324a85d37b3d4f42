"""The leading car of the study: constant speed in a constant lane (section II)."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from testbench.core.errors import ScenarioError
from testbench.core.suggest import unknown_parameters

_EMPTY = np.zeros(0)


class LeadVehicle:
    """A Plant with no inputs and outputs ``lead_x``, ``lead_y``, ``lead_v``.

    Its motion is prescribed: constant speed and lane, optionally one braking manoeuvre
    (from ``brake_at`` at ``decel`` m/s^2 down to ``min_speed``) and one lane change (from
    ``lane_change_at`` to ``lane_change_y`` over ``lane_change_duration`` s, a half-cosine
    blend). The state after a step is computed in closed form from the step's end time
    rather than accumulated, so it carries no rounding drift however long the run.
    """

    inputs: tuple[str, ...] = ()
    outputs: tuple[str, ...] = ("lead_x", "lead_y", "lead_v")
    PARAMETERS = ("x0", "y0", "v")

    def __init__(self, x0: float = 50.0, y0: float = 2.5, v: float = 20.0, period: float = 0.01,
                 name: str = "lead", *, brake_at: float | None = None, decel: float = 0.0,
                 min_speed: float = 0.0, lane_change_at: float | None = None,
                 lane_change_y: float = 2.5, lane_change_duration: float = 1.0) -> None:
        for key, value in (("x0", x0), ("y0", y0), ("v", v)):
            if not math.isfinite(value):
                raise ScenarioError(f"{name} (lead-vehicle): parameter {key} must be finite, "
                                    f"got {value}")
        self.name = name
        self.period = period
        self.x0, self.y0, self.v = float(x0), float(y0), float(v)
        self.brake_at, self.decel, self.min_speed = brake_at, float(decel), float(min_speed)
        self.lane_change_at, self.lane_change_y = lane_change_at, float(lane_change_y)
        self.lane_change_duration = float(lane_change_duration)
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
        self.state = self._at(0.0)

    def set_inputs(self, values: np.ndarray) -> None:
        """No inputs."""

    def do_step(self, t: float, dt: float) -> None:
        self.state = self._at(t + dt)

    def get_outputs(self) -> np.ndarray:
        return np.array(self.state)

    def outputs_after_steps(self, starts: np.ndarray, dt: float) -> np.ndarray | None:
        """The outputs ``do_step(t, dt)`` would leave, for every t in ``starts`` at once (rows):
        the same arithmetic as ``_at``, in the same order, so the same bits; the master's
        compiled loop reads them instead of stepping this plant. None where ``_at`` would
        raise (a zero duration or deceleration)."""
        t = starts + dt
        x = self.x0 + self.v * t
        speed = np.full(t.shape, self.v)
        if self.brake_at is not None and self.v > self.min_speed:
            braked = t > self.brake_at
            if braked.any():
                if self.decel == 0.0:
                    return None
                tau = t[braked] - self.brake_at
                t_slow = (self.v - self.min_speed) / self.decel
                braking = np.where(t_slow < tau, t_slow, tau)  # min(tau, t_slow)
                x[braked] = (self.x0 + self.v * self.brake_at + self.v * braking
                             - 0.5 * self.decel * braking * braking
                             + self.min_speed * (tau - braking))
                speed[braked] = self.v - self.decel * braking
        y = np.full(t.shape, self.y0)
        if self.lane_change_at is not None:
            changing = t > self.lane_change_at
            if changing.any():
                if self.lane_change_duration == 0.0:
                    return None
                s = (t[changing] - self.lane_change_at) / self.lane_change_duration
                s = np.where(1.0 < s, 1.0, s)  # min(s, 1.0)
                # math.cos, as _at: numpy's cos may round differently
                cos = np.array([math.cos(math.pi * v) for v in s.tolist()])
                y[changing] = self.y0 + (self.lane_change_y - self.y0) * 0.5 * (1.0 - cos)
        return np.stack([x, y, speed], axis=1)

    def _at(self, t: float) -> tuple[float, float, float]:
        """Position and speed at time t, in closed form."""
        x, speed = self.x0 + self.v * t, self.v
        if self.brake_at is not None and t > self.brake_at and self.v > self.min_speed:
            tau = t - self.brake_at
            t_slow = (self.v - self.min_speed) / self.decel
            braking = min(tau, t_slow)
            x = (self.x0 + self.v * self.brake_at + self.v * braking
                 - 0.5 * self.decel * braking * braking + self.min_speed * (tau - braking))
            speed = self.v - self.decel * braking
        y = self.y0
        if self.lane_change_at is not None and t > self.lane_change_at:
            s = min((t - self.lane_change_at) / self.lane_change_duration, 1.0)
            y = self.y0 + (self.lane_change_y - self.y0) * 0.5 * (1.0 - math.cos(math.pi * s))
        return x, y, speed

    def close(self) -> None:
        """Nothing to release."""
