"""How a Model Exchange plant integrates between communication points and locates events.

``MeSolverSettings`` is checked once (``check``) with one-line ScenarioErrors; ``overridden``
applies the loose solver options of a scenario (solver, step, substeps, rtol, atol).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from testbench.core.errors import ScenarioError
from testbench.core.suggest import did_you_mean

SOLVERS = ("rk4", "cvode")
CVODE_METHODS = ("bdf", "adams")


@dataclass(frozen=True)
class MeSolverSettings:
    """How an FmuMePlant integrates between communication points and locates events."""

    solver: str = "rk4"
    """``"rk4"`` (fixed step) or ``"cvode"`` (adaptive, variable order)."""
    step: float | None = None
    """RK4: largest substep (s); None: 1 ms, or period / ``substeps`` when that is given."""
    substeps: int | None = None
    """RK4: instead of ``step``, n equal substeps per communication step."""
    rtol: float = 1e-8
    """CVODE relative tolerance (also passed to the FMU as its tolerance). Tight by default:
    every event (an input that changes is one) restarts CVODE, and the local errors of the
    restarts add up (the bicycle under the PID overtake: 1.7e-5 m at 1e-8, 3e-4 m at 1e-6)."""
    atol: float | None = None
    """CVODE absolute tolerance for every state; None: rtol * the FMU's nominal of each."""
    method: str = "bdf"
    """CVODE linear multistep method: ``"bdf"`` (stiff, Newton with a dense Jacobian by
    differences, fmpy's choice) or ``"adams"`` (non-stiff, fixed-point iteration)."""
    max_step: float | None = None
    """CVODE largest internal step (s); None: no limit."""
    max_steps: int = 100_000
    """Integrator steps (RK4 substeps, CVODE steps) allowed per communication interval."""
    event_tolerance: float = 1e-12
    """RK4: width (s) to which bisection brackets a state event."""
    max_event_iterations: int = 1000
    """newDiscreteStates / updateDiscreteStates calls allowed in one event."""
    max_events: int = 10_000
    """Events allowed within one communication interval (guards against chattering)."""

    def check(self, where: str) -> None:
        """One-line ScenarioError for a setting that cannot work."""
        if self.solver not in SOLVERS:
            raise ScenarioError(f"{where}: solver {self.solver!r} is not known"
                                f"{did_you_mean(str(self.solver), SOLVERS)}; use "
                                f"{' or '.join(repr(s) for s in SOLVERS)}")
        if self.method not in CVODE_METHODS:
            raise ScenarioError(f"{where}: CVODE method {self.method!r} is not known"
                                f"{did_you_mean(str(self.method), CVODE_METHODS)}; use "
                                f"{' or '.join(repr(s) for s in CVODE_METHODS)}")
        if self.step is not None and self.substeps is not None:
            raise ScenarioError(f"{where}: give the RK4 step ({self.step:g} s) or substeps "
                                f"({self.substeps}), not both")
        for name in ("step", "max_step"):
            value = getattr(self, name)
            if value is not None and not (_real(value) and math.isfinite(value) and value > 0):
                raise ScenarioError(f"{where}: solver {name} must be a finite number of seconds "
                                    f"> 0, got {value!r}")
        for name in ("substeps", "max_steps", "max_event_iterations", "max_events"):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ScenarioError(f"{where}: solver {name} must be a whole number >= 1, "
                                    f"got {value!r}")
        if not (_real(self.rtol) and 0 < self.rtol < 1):
            raise ScenarioError(f"{where}: rtol must be a number in (0, 1), got {self.rtol!r}")
        if self.atol is not None and not (_real(self.atol) and math.isfinite(self.atol)
                                          and self.atol > 0):
            raise ScenarioError(f"{where}: atol must be a finite number > 0, got {self.atol!r}")
        if not (_real(self.event_tolerance) and math.isfinite(self.event_tolerance)
                and self.event_tolerance > 0):
            raise ScenarioError(f"{where}: event_tolerance must be a finite number of seconds "
                                f"> 0, got {self.event_tolerance!r}")

    def rk4_step(self, dt: float) -> float:
        """The largest RK4 substep for a communication step ``dt``."""
        if self.step is not None:
            return float(self.step)
        if self.substeps is not None:
            return dt / self.substeps
        return 1e-3

    def overridden(self, solver: str | None = None, step: float | None = None,
                   substeps: int | None = None, rtol: float | None = None,
                   atol: float | None = None) -> MeSolverSettings:
        """These settings with those given (not None) replaced; a step replaces substeps and
        substeps replace a step."""
        overrides = {k: v for k, v in (("solver", solver), ("step", step),
                                        ("substeps", substeps), ("rtol", rtol), ("atol", atol))
                     if v is not None}
        base = self
        if "step" in overrides:
            base = replace(base, substeps=None)
        elif "substeps" in overrides:
            base = replace(base, step=None)
        return replace(base, **overrides)


def _real(value: Any) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)
