"""Discrete PID on the lateral position y, with output saturation and anti-windup.

The paper's eq. (3) with its Table I gains, sampled at 0.1 s. The derivative acts on the
measurement (-dy/dt) rather than on the error, so a step of the reference (the overtake
reference switching lanes) does not kick the wheel; with a constant reference the two are
the same. Anti-windup by conditional integration: the integral stops growing while the
output is saturated and the error would drive it further into saturation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from testbench.core.blocks import Diagnostics
from testbench.core.errors import ScenarioError
from testbench.core.settings import PeriodicSettings


@dataclass
class PidSettings(PeriodicSettings):
    """Gains and limits of the PID (defaults: the paper's Table I)."""

    kc: float = 0.13
    """Proportional gain (rad per m of error)."""
    ki: float = 0.001
    """Integral gain (rad per m s)."""
    kd: float = 0.035
    """Derivative gain (rad s per m)."""
    period: float = 0.1
    """Sample time (s); a multiple of the base step."""
    delta_max: float = math.pi / 8
    """Output saturation |delta| <= delta_max (rad)."""

    def check(self) -> None:
        if not self.delta_max > 0:
            raise ScenarioError(f"pid.delta_max = {self.delta_max!r}: must be > 0 rad")
        for name in ("kc", "ki", "kd"):
            if not math.isfinite(getattr(self, name)):
                raise ScenarioError(f"pid.{name}: must be a finite number")


class Pid:
    """delta = Kc e + Ki integral(e) - Kd dy/dt, saturated to +-delta_max."""

    inputs = ("y", "y_ref")
    outputs = ("delta",)

    def __init__(self, settings: PidSettings, name: str = "pid") -> None:
        settings.check()
        self.settings = settings
        self.name = name
        self.period = settings.call_period
        self.diagnostics: Diagnostics | None = None
        self.reset()

    def reset(self) -> None:
        self._integral = 0.0
        self._last_y: float | None = None
        self.diagnostics = None

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        s = self.settings
        y, y_ref = float(inputs[0]), float(inputs[1])
        error = y_ref - y
        rate = 0.0 if self._last_y is None else (y - self._last_y) / self.period
        self._last_y = y
        unsat = s.kc * error + s.ki * (self._integral + error * self.period) - s.kd * rate
        delta = min(max(unsat, -s.delta_max), s.delta_max)
        if delta == unsat or (unsat > 0) != (error > 0):
            self._integral += error * self.period
        self.diagnostics = Diagnostics(
            "saturated" if delta != unsat else "ok",
            {"error": error, "integral": self._integral, "unsaturated": unsat},
        )
        return np.array([delta])
