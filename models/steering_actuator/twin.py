"""Pure-Python twin of the steering actuator FMU (model.c), for runs without a C compiler.

It must stay identical to ``model_do_step`` in model.c, operation by operation (IEEE
doubles, libm's exp through ``math``), so FMU and twin agree to rounding. Unlike the FMU's
fixed ModelStructure, the twin declares its direct feedthrough exactly from its parameters
(``feedthrough``): only a pure saturation (tau = 0, no rate limit) passes u through at once.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields

import numpy as np

from testbench.core.errors import RunError, ScenarioError
from testbench.core.suggest import unknown_parameters


@dataclass(frozen=True)
class SteeringActuatorParameters:
    """The parameters of model.c; defaults: no lag, no rate limit, no saturation."""

    tau: float = 0.0
    """Time constant of the first-order lag (s), >= 0."""
    rate_max: float = math.inf
    """Largest rate of the rate-limited command (rad/s), > 0; inf: none."""
    y_max: float = math.inf
    """Saturation of the command (rad), > 0; inf: none."""
    y0: float = 0.0
    """Initial wheel angle (rad), within +-y_max."""

    @classmethod
    def from_mapping(cls, values: Mapping[str, float] | None, where: str = "steering-actuator"
                     ) -> SteeringActuatorParameters:
        values = dict(values or {})
        problem = unknown_parameters(values, [f.name for f in fields(cls)], where)
        if problem:
            raise ScenarioError(problem)
        params = cls(**{k: float(v) for k, v in values.items()})
        params.check(where)
        return params

    def check(self, where: str) -> None:
        """The same checks as the FMU's exitInitializationMode."""
        if not (math.isfinite(self.tau) and self.tau >= 0.0):
            raise ScenarioError(f"{where}: parameter tau must be a finite time >= 0, got {self.tau}")
        if math.isnan(self.rate_max) or self.rate_max <= 0.0:
            raise ScenarioError(f"{where}: parameter rate_max must be > 0 (inf: no limit), "
                                f"got {self.rate_max}")
        if math.isnan(self.y_max) or self.y_max <= 0.0:
            raise ScenarioError(f"{where}: parameter y_max must be > 0 (inf: no limit), "
                                f"got {self.y_max}")
        if not math.isfinite(self.y0) or abs(self.y0) > self.y_max:
            raise ScenarioError(f"{where}: parameter y0 must be finite and within +-y_max, "
                                f"got {self.y0}")

    @property
    def feedthrough(self) -> bool:
        return self.tau == 0.0 and math.isinf(self.rate_max)


def _clamp(v: float, lo: float, hi: float) -> float:
    return min(max(v, lo), hi)


class SteeringActuatorTwin:
    """The actuator as a Plant: input ``u``, output ``y`` (see model.h for the equations)."""

    inputs: tuple[str, ...] = ("u",)
    outputs: tuple[str, ...] = ("y",)

    def __init__(self, parameters: Mapping[str, float] | None = None, period: float = 0.01,
                 name: str = "actuator") -> None:
        self.name = name
        self.period = period
        self.params = SteeringActuatorParameters.from_mapping(parameters,
                                                              f"{name} (steering-actuator)")
        self.reset()

    @property
    def feedthrough(self) -> dict[str, tuple[str, ...]]:
        """y depends on u at the same instant only for a pure saturation."""
        return {self.outputs[0]: (self.inputs[0],)} if self.params.feedthrough else {}

    @classmethod
    def from_parameters(cls, parameters: Mapping[str, float] | None, period: float,
                        name: str = "actuator") -> SteeringActuatorTwin:
        """The constructor the model registry calls."""
        return cls(parameters, period, name)

    def reset(self) -> None:
        self.u = 0.0
        self.y = self.params.y0
        self.limited = self.params.y0

    def set_inputs(self, values: np.ndarray) -> None:
        self.u = float(values[0])

    def do_step(self, t: float, dt: float) -> None:
        if not math.isfinite(self.u):
            raise RunError(f"{self.name}: doStep at t={t:.17g}: input u must be finite, "
                           f"got {self.u}")
        self._advance(dt)

    def _advance(self, dt: float) -> None:
        """Keep identical to model_do_step in model.c."""
        p = self.params
        c = _clamp(self.u, -p.y_max, p.y_max)
        if math.isinf(p.rate_max):
            r = c
        else:
            step = p.rate_max * dt
            r = self.limited + _clamp(c - self.limited, -step, step)
        if p.tau == 0.0:
            w = r
        else:
            w = r + (self.y - r) * math.exp(-dt / p.tau)
        self.limited = r
        self.y = w

    def get_outputs(self) -> np.ndarray:
        p = self.params
        if p.feedthrough:
            return np.array([_clamp(self.u, -p.y_max, p.y_max)])
        return np.array([self.y])

    def close(self) -> None:
        """Nothing to release."""
