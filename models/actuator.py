"""A steering actuator in front of any plant: dead time, rate limit, first-order lag.

Real steering does not reach the commanded wheel angle at once. ``SteeringActuator``
wraps a Plant and filters its input ``delta`` before the plant sees it, once per plant
step of dt, in this order:

1. **dead time** ``dead_time`` (a whole number n of plant steps, a FIFO): the command that
   acts now is the one set n steps ago (0 before the first n steps: the wheel starts
   straight);
2. **rate limit** ``rate_max`` (rad/s): the held value moves towards that command by at most
   rate_max * dt per step;
3. **first-order lag** ``tau`` (s), discretised exactly for an input held over the step:
   s(t + dt) = u + (s(t) - u) exp(-dt / tau).

Dead time first, because it models transport (the bus, the steering controller's cycle),
which delays whatever is sent; the rate limit is the motor's speed; the lag is the
mechanical response, which smooths the rate-limited ramp. The wrapped plant gets the mean
of the lag's output over the step (exact for the lag, so a plant linear in delta sees the
right impulse); the output ``delta_actual`` is the wheel angle at the end of the step.
With the defaults (all zero, no rate limit) the actuator is ideal: the plant gets the
command itself and ``delta_actual == delta``.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from testbench.core.blocks import Plant
from testbench.core.errors import ScenarioError
from testbench.core.suggest import unknown_parameters


@dataclass(frozen=True)
class ActuatorSettings:
    """The steering actuator; zeros (and no rate limit) make it ideal."""

    tau: float = 0.0
    """Time constant of the first-order lag (s); 0: no lag."""
    rate_max: float | None = None
    """Largest wheel-angle rate (rad/s); None: unlimited."""
    dead_time: float = 0.0
    """Transport delay (s), a whole multiple of the plant's period; 0: none."""

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any] | None, where: str = "plant.actuator"
                     ) -> ActuatorSettings:
        """Settings from a scenario table (``[plant.actuator]``); ScenarioError on bad values.

        ``rate_max`` may be the string ``"none"`` (as the [mpc] limits) for no limit.
        """
        values = dict(values or {})
        problem = unknown_parameters(values, [f.name for f in fields(cls)], where)
        if problem:
            raise ScenarioError(problem)
        checked: dict[str, float | None] = {}
        for key, value in values.items():
            if key == "rate_max" and (value is None or (isinstance(value, str)
                                                        and value.lower() == "none")):
                checked[key] = None
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ScenarioError(f"{where}.{key} = {value!r}: expected a number"
                                    + (' (or "none")' if key == "rate_max" else ""))
            checked[key] = float(value)
        settings = cls(**checked)
        settings.check(where)
        return settings

    def check(self, where: str = "plant.actuator") -> None:
        if not (math.isfinite(self.tau) and self.tau >= 0.0):
            raise ScenarioError(f"{where}.tau = {self.tau!r}: must be a finite time >= 0 s")
        if self.rate_max is not None and not (math.isfinite(self.rate_max)
                                              and self.rate_max > 0.0):
            raise ScenarioError(f"{where}.rate_max = {self.rate_max!r}: must be a finite rate "
                                f"> 0 rad/s, or \"none\" for no limit")
        if not (math.isfinite(self.dead_time) and self.dead_time >= 0.0):
            raise ScenarioError(f"{where}.dead_time = {self.dead_time!r}: must be a finite "
                                f"time >= 0 s")

    @property
    def ideal(self) -> bool:
        return self.tau == 0.0 and self.rate_max is None and self.dead_time == 0.0

    def dead_steps(self, period: float, where: str = "plant.actuator") -> int:
        """The dead time in whole plant steps; refuses a dead time between two steps."""
        steps = round(self.dead_time / period)
        if abs(steps * period - self.dead_time) > 1e-9 * max(1.0, self.dead_time):
            raise ScenarioError(f"{where}.dead_time = {self.dead_time!r} s: must be a whole "
                                f"multiple of the plant period {period:g} s, e.g. "
                                f"{max(steps, 1) * period:g}")
        return steps


class SteeringActuator:
    """A Plant: ``plant`` behind a steering actuator on its input ``signal`` (delta).

    Inputs are the wrapped plant's; outputs are its outputs plus ``delta_actual``.
    """

    def __init__(self, plant: Plant, settings: ActuatorSettings = ActuatorSettings(),
                 signal: str = "delta", where: str = "plant.actuator") -> None:
        settings.check(where)
        if signal not in plant.inputs:
            raise ScenarioError(f"{where}: plant {plant.name!r} has no input {signal!r} to "
                                f"put a steering actuator on (its inputs: "
                                f"{', '.join(plant.inputs) or 'none'})")
        if "delta_actual" in plant.outputs:
            raise ScenarioError(f"{where}: plant {plant.name!r} already has an output "
                                f"'delta_actual'; it cannot take a second actuator")
        self.plant = plant
        self.settings = settings
        self.name = plant.name
        self.period = plant.period
        self.inputs = tuple(plant.inputs)
        self.outputs = (*plant.outputs, "delta_actual")
        self._index = self.inputs.index(signal)
        self._n_dead = settings.dead_steps(plant.period, where)
        self._commands = np.zeros(len(self.inputs))
        self.reset_actuator()

    @property
    def info(self) -> Any:
        """The wrapped FmuPlant's model description (None for a Python plant)."""
        return getattr(self.plant, "info", None)

    def reset_actuator(self) -> None:
        """The actuator's own state: the wheel straight, nothing in the dead-time queue."""
        self._queue: collections.deque[float] = collections.deque(
            [0.0] * self._n_dead, maxlen=self._n_dead + 1)
        self._limited = 0.0
        self._wheel = 0.0

    def reset(self) -> None:
        self.plant.reset()
        self.reset_actuator()

    def set_inputs(self, values: np.ndarray) -> None:
        self._commands = np.array(values, dtype=float)

    def do_step(self, t: float, dt: float) -> None:
        applied = self._commands.copy()
        applied[self._index] = self._filter(float(self._commands[self._index]), dt)
        self.plant.set_inputs(applied)
        self.plant.do_step(t, dt)

    def _filter(self, command: float, dt: float) -> float:
        """Advance dead time, rate limit and lag by dt; the plant's input over the step."""
        s = self.settings
        if self._n_dead:
            self._queue.append(command)
            command = self._queue.popleft()
        if s.rate_max is None:
            limited = command
        else:
            step = s.rate_max * dt
            limited = self._limited + min(max(command - self._limited, -step), step)
        self._limited = limited
        if s.tau == 0.0:
            self._wheel = limited
            return limited
        decay = math.exp(-dt / s.tau)
        start = self._wheel
        self._wheel = limited + (start - limited) * decay
        # Mean of the lag's output over the step: u + (s0 - u) tau / dt (1 - exp(-dt/tau)).
        return limited + (start - limited) * (s.tau / dt) * (1.0 - decay)

    def get_outputs(self) -> np.ndarray:
        return np.append(self.plant.get_outputs(), self._wheel)

    def close(self) -> None:
        self.plant.close()

    def __repr__(self) -> str:
        return f"SteeringActuator({self.plant!r}, {self.settings})"


def wrap_with_actuator(plant: Plant, settings: ActuatorSettings | Mapping[str, Any],
                       where: str = "plant.actuator") -> Plant:
    """``plant`` behind a steering actuator; ``settings`` may be a ``[plant.actuator]`` table.

    Always wraps (an ideal actuator too), so a run with the table has ``delta_actual``.
    """
    if not isinstance(settings, ActuatorSettings):
        settings = ActuatorSettings.from_mapping(settings, where)
    return SteeringActuator(plant, settings, where=where)


__all__ = ["ActuatorSettings", "SteeringActuator", "wrap_with_actuator"]
