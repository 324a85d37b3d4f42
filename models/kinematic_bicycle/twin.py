"""Pure-Python twin of the kinematic bicycle FMU (model.c), for runs without a C compiler.

It must stay identical to ``model_do_step`` in model.c, operation by operation: both use
IEEE doubles and the C library's cos/sin/tan (Python's ``math`` calls libm), so FMU and twin
agree to rounding (~1e-12 over a 12 s run). Do not use numpy here: its vectorised trig
functions may round differently from libm.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields

import numpy as np

from models.stepping import check_step, substeps
from testbench.core.errors import RunError, ScenarioError
from testbench.core.suggest import unknown_parameters
from testbench.core.vehicle import STUDY_SPEED, STUDY_VEHICLE



@dataclass(frozen=True)
class BicycleParameters:
    """Parameters of eq. (2a-c) and of the integrator; defaults are the study's."""

    v: float = STUDY_SPEED
    """Constant speed (m/s); the FMU's start value in modelDescription.xml is the same."""
    l: float = STUDY_VEHICLE.wheelbase  # noqa: E741 - the paper's symbol
    """Wheel base (m), the vehicle length in the study."""
    x0: float = 0.0
    """Initial x (m)."""
    y0: float = 2.5
    """Initial y (m): the centre of the right lane."""
    theta0: float = 0.0
    """Initial heading (rad)."""
    integration_step: float = 0.001
    """Largest RK4 step (s); a step dt takes ceil(dt / integration_step - 1e-9) equal substeps."""
    fail_at_time: float = -1.0
    """Test only: ``do_step`` from t >= fail_at_time fails (negative: never)."""

    @classmethod
    def from_mapping(cls, values: Mapping[str, float] | None, where: str = "kinematic-bicycle"
                     ) -> BicycleParameters:
        """Defaults overridden by ``values``; unknown names and bad values raise ScenarioError."""
        values = dict(values or {})
        problem = unknown_parameters(values, [f.name for f in fields(cls)], where)
        if problem:
            raise ScenarioError(problem)
        params = cls(**{k: float(v) for k, v in values.items()})
        params.check(where)
        return params

    def check(self, where: str) -> None:
        """The same checks as the FMU's exitInitializationMode."""
        for name in ("v", "x0", "y0", "theta0"):
            if not math.isfinite(getattr(self, name)):
                raise ScenarioError(f"{where}: parameter {name} must be finite, "
                                    f"got {getattr(self, name)}")
        if not (math.isfinite(self.l) and self.l > 0.0):
            raise ScenarioError(f"{where}: parameter l must be a finite length > 0, got {self.l}")
        if not (math.isfinite(self.integration_step) and self.integration_step > 0.0):
            raise ScenarioError(f"{where}: parameter integration_step must be finite and > 0, "
                                f"got {self.integration_step}")
        if math.isnan(self.fail_at_time):
            raise ScenarioError(f"{where}: parameter fail_at_time must not be NaN")


class KinematicBicycle:
    """The kinematic bicycle as a Plant: input ``delta``, outputs ``x``, ``y``, ``theta``."""

    inputs: tuple[str, ...] = ("delta",)
    outputs: tuple[str, ...] = ("x", "y", "theta")

    def __init__(self, parameters: Mapping[str, float] | None = None, period: float = 0.01,
                 name: str = "plant") -> None:
        self.name = name
        self.period = period
        self.params = BicycleParameters.from_mapping(parameters, f"{name} (kinematic-bicycle)")
        self.reset()

    @classmethod
    def from_parameters(cls, parameters: Mapping[str, float] | None, period: float,
                        name: str) -> KinematicBicycle:
        """The constructor the model registry calls."""
        return cls(parameters, period, name)

    @property
    def parameters(self) -> dict[str, float]:
        return asdict(self.params)

    def reset(self) -> None:
        p = self.params
        self.x, self.y, self.theta = p.x0, p.y0, p.theta0
        self.delta = 0.0
        self.time = 0.0

    def set_inputs(self, values: np.ndarray) -> None:
        self.delta = float(values[0])

    def do_step(self, t: float, dt: float) -> None:
        check_step(self.name, t, dt, self.params.fail_at_time)
        x, y, theta = self._advance(self.x, self.y, self.theta, self.delta, t, dt)
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
            raise RunError(f"{self.name}: step failed at t = {t:.6g} s: state became "
                           f"non-finite (x={x:g}, y={y:g}, theta={theta:g}, delta={self.delta:g})")
        self.x, self.y, self.theta = x, y, theta
        self.time = t + dt

    def _advance(self, x: float, y: float, theta: float, delta: float, t: float, dt: float
                 ) -> tuple[float, float, float]:
        """One communication step: n equal classic RK4 substeps (mirror of model_do_step)."""
        v = self.params.v
        h = self.params.integration_step
        n = substeps(self.name, t, dt, h)
        hs = dt / n
        half = 0.5 * hs
        sixth = hs / 6.0
        omega = v / self.params.l * math.tan(delta)
        cos, sin = math.cos, math.sin
        for _ in range(n):
            k1x = v * cos(theta)
            k1y = v * sin(theta)
            k1t = omega
            th = theta + half * k1t
            k2x = v * cos(th)
            k2y = v * sin(th)
            k2t = omega
            th = theta + half * k2t
            k3x = v * cos(th)
            k3y = v * sin(th)
            k3t = omega
            th = theta + hs * k3t
            k4x = v * cos(th)
            k4y = v * sin(th)
            k4t = omega
            x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
            theta = theta + sixth * (k1t + 2.0 * k2t + 2.0 * k3t + k4t)
        return x, y, theta

    def get_outputs(self) -> np.ndarray:
        return np.array((self.x, self.y, self.theta))

    def close(self) -> None:
        """Nothing to release."""
