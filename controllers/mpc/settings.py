"""Settings of the MPC family: a base every formulation shares, one class per formulation.

``OcpSettings`` is the optimal control problem of every formulation (horizon, model, cost,
limits, solver); ``KeepOutSettings`` adds the safety distances of the formulations that
overtake a lead car, and each of those adds its own knobs. ``MpcSettings`` is the scenario's
``[mpc]`` table: one table shared by every formulation (a sweep sets a key across
controllers), so it holds the union of their fields; ``make_mpc`` hands each controller
only its own settings (``MpcSettings.for_class``). The defaults are the overtake of Fig. 10.

No solver is imported here: the configuration reads these classes without loading DAQP.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np

from controllers.safety import greibe_distance
from testbench.core.errors import ScenarioError
from testbench.core.settings import PeriodicSettings
from testbench.core.vehicle import STUDY_SPEED, STUDY_VEHICLE

S = TypeVar("S", bound="OcpSettings")

SOLVERS = ("daqp", "ipopt", "bonmin")
"""The values of ``mpc.solver``."""


def _bad(settings: Any, name: str, why: str) -> None:
    raise ScenarioError(f"mpc setting {name} = {getattr(settings, name)!r}: {why}")


def _check_positive(settings: Any, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(settings, name)
        if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
            _bad(settings, name, "must be a finite number > 0")


def _check_positive_or_absent(settings: Any, names: tuple[str, ...]) -> None:
    for name in names:
        value = getattr(settings, name)
        if value is not None and not (math.isfinite(value) and value > 0):
            _bad(settings, name, "must be a finite number > 0, or None for absent")


@dataclass
class OcpSettings(PeriodicSettings):
    """The optimal control problem every formulation shares (eqs. (10), (14), (15), (25))."""

    N: int = 15
    """Prediction horizon in steps (Fig. 10: 15; Fig. 8: 10)."""
    T: float = 0.3
    """Sample time of the prediction model, s (Fig. 10: 0.3; Fig. 8: 0.1)."""
    q: float = 1.0
    """Weight on (y - y_ref)^2, the element q22 of Q in eq. (13)."""
    R: float = 0.0
    """Weight on every input u(k..k+N-1)^2: the ||u||^2_R of eq. (11), which eq. (12) as
    printed drops. 0 = eq. (12) as printed (q then only scales the cost, see Fig. 8)."""
    slack_weight: float = 1e5
    """W of eq. (15)-(16): weight on every squared slack."""
    v: float = STUDY_SPEED
    """Ego speed of the prediction model, m/s (assumed constant, section II)."""
    l: float = STUDY_VEHICLE.wheelbase  # noqa: E741 - the paper's symbol
    """Wheelbase of the controller's own model, m (may differ from the plant's)."""
    y_ref: float = 2.5
    """Reference lane centre, m: 2.5 the right lane (overtake), 7.5 the left (Fig. 8/9)."""
    delta_max: float | None = math.pi / 8
    """Hard limit on |delta|, rad, eq. (25a); None = absent."""
    delta_rate_max: float | None = 0.05
    """Hard limit on |delta(k) - delta(k-1)| / T, rad/s, eq. (25c); None = absent. The
    first step compares with the applied input over the call period (= T by default)."""
    y_min: float | None = 1.5
    """Soft lower bound on y, m, eq. (25b); None = absent."""
    y_max: float | None = 8.5
    """Soft upper bound on y, m, eq. (25b); None = absent."""
    theta_max: float | None = math.pi / 4
    """Soft limit on |theta|, rad, eq. (25d); None = absent."""
    period: float | None = None
    """How often the controller runs, s; None = T."""
    r_last: float = 1e-4
    """Weight on u(k+N-1)^2. The last input enters no cost term of eq. (12) (y(k+N)
    depends on inputs up to u(k+N-2)), so without it the QP is only semi-definite; this
    picks the smallest such input and changes the optimal cost by <= r_last*delta_max^2."""
    qp_iter_limit: int = 1000
    """Iteration limit of each QP solve; reaching it counts as a failed solve."""
    solver: str = "daqp"
    """Who solves each call: "daqp" (the condensed QP set up once, hot-started; the
    elliptical NLP as sequential DAQP QPs; the MIQP reduced exactly to one QP), or through
    CasADi on the uncondensed problem: "ipopt" (any formulation but the mixed-integer one;
    the elliptical NLP as a general NLP) or "bonmin" (the mixed-integer MIQP with real
    binaries, branch and bound)."""
    rebuild: bool = False
    """Formulate the problem and hand it to the solver anew at every call, as YALMIP does
    (the thesis' MATLAB); False builds it once and only updates the data per call."""

    @classmethod
    def lane_change(cls: type[S], q: float = 1.0, N: int = 10, T: float = 0.1,
                    **overrides: Any) -> S:
        """The Fig. 8/9 settings: change to the left lane, only the steering-angle limit."""
        base = dict(N=N, T=T, q=q, y_ref=7.5, delta_rate_max=None, y_min=None, y_max=None,
                    theta_max=None)
        base.update(overrides)
        return cls(**base)

    @property
    def call_period(self) -> float:
        """The block's period in s: ``period``, or T when it is None."""
        return float(self.period) if self.period is not None else float(self.T)

    def validate(self) -> None:
        """Raise ScenarioError (one line: field and fix) for settings no controller can use."""
        if isinstance(self.N, bool) or not isinstance(self.N, (int, np.integer)) or self.N < 1:
            _bad(self, "N", "the horizon must be an integer >= 1 (Fig. 10 uses 15)")
        _check_positive(self, ("T", "v", "l", "slack_weight", "q"))
        _check_positive_or_absent(self, ("delta_max", "delta_rate_max", "theta_max", "period"))
        for name in ("y_ref", "y_min", "y_max"):
            if getattr(self, name) is not None and not math.isfinite(getattr(self, name)):
                _bad(self, name, "must be a finite number" + ("" if name == "y_ref" else " or None"))
        if self.y_min is not None and self.y_max is not None and self.y_min > self.y_max:
            _bad(self, "y_min", f"is above y_max = {self.y_max}: lower the lower bound or raise y_max")
        if not (isinstance(self.R, (int, float, np.floating)) and math.isfinite(self.R)
                and self.R >= 0.0):
            _bad(self, "R", "must be a finite number >= 0 (0 = eq. (12) as printed)")
        if not (self.r_last > 0.0 and math.isfinite(self.r_last)):
            _bad(self, "r_last", "must be a small number > 0 (keeps the QP strictly convex)")
        if int(self.qp_iter_limit) < 1:
            _bad(self, "qp_iter_limit", "must be >= 1")
        if self.solver not in SOLVERS:
            _bad(self, "solver", f"use one of {', '.join(repr(n) for n in SOLVERS)}")
        if not isinstance(self.rebuild, (bool, np.bool_)):
            _bad(self, "rebuild", "must be true or false")


@dataclass
class KeepOutSettings(OcpSettings):
    """The formulations that keep out of a region around a lead car (eqs. (17)-(24))."""

    friction: float = 0.8
    """Friction factor f of Greibe's formula, eq. (1) (used when x_s is None)."""
    x_s: float | None = None
    """Safety distance in x, m; None = Greibe's distance from v and friction (58.3 m)."""
    y_s: float = 4.5
    """Safety distance in y, m: the keep-out reaches lead_y + y_s (= gamma2)."""
    gamma1: float | None = None
    """Right bound of the keep-out region, m: eq. (21) of the mixed-integer formulation,
    the floor of the dynamic edge's picture; None = y_min (1.5 if absent)."""

    @property
    def x_safety(self) -> float:
        """x_s in m: the setting, or Greibe's distance at v with the friction factor."""
        return float(self.x_s) if self.x_s is not None else greibe_distance(self.v, self.friction)

    @property
    def gamma1_value(self) -> float:
        """gamma1 of eq. (21) in m."""
        if self.gamma1 is not None:
            return float(self.gamma1)
        return float(self.y_min) if self.y_min is not None else 1.5

    def validate(self) -> None:
        super().validate()
        _check_positive(self, ("y_s", "friction"))
        _check_positive_or_absent(self, ("x_s",))
        if self.gamma1 is not None and not math.isfinite(self.gamma1):
            _bad(self, "gamma1", "must be a finite number or None")


@dataclass
class DynamicSettings(KeepOutSettings):
    """``mpc-straight`` and ``mpc-sloped``: the dynamic edge of eqs. (23)-(24)."""

    slope_deg: float = 22.5
    """Angle of the sloped edge of eq. (23), degrees; S = tan(angle); 90 = straight edge
    (``mpc-straight`` always uses 90)."""

    def validate(self) -> None:
        super().validate()
        if not (0.0 < self.slope_deg <= 90.0):
            _bad(self, "slope_deg", "must be in (0, 90] degrees (90 = straight edge)")


@dataclass
class MixedIntegerSettings(KeepOutSettings):
    """``mpc-mixed-integer``: the big-M MIQP of eqs. (18)-(22)."""

    big_m: float = 1000.0
    """The large constant c of eq. (20)-(22); the MIQP is infeasible (as formulated) when
    |x - xL| comes within x_s of c."""

    def validate(self) -> None:
        super().validate()
        _check_positive(self, ("big_m",))


@dataclass
class EllipticalSettings(KeepOutSettings):
    """``mpc-elliptical``: the NLP of eq. (17), by sequential convex programming."""

    sqp_max_iter: int = 50
    """Maximum sequential-convex iterations per call."""
    sqp_tol: float = 1e-9
    """Stop when the inputs change by less than this (rad)."""

    def validate(self) -> None:
        super().validate()
        if int(self.sqp_max_iter) < 1:
            _bad(self, "sqp_max_iter", "must be >= 1")
        if not (self.sqp_tol > 0.0):
            _bad(self, "sqp_tol", "must be > 0")


@dataclass
class MpcSettings(EllipticalSettings, MixedIntegerSettings, DynamicSettings):
    """The ``[mpc]`` table: every formulation's settings in one (the union of their fields).

    A scenario holds one such table whichever MPC runs, so a key valid for any formulation
    is accepted in every MPC run; ``validate`` checks all of them. Use
    ``MpcSettings.lane_change()`` for the Fig. 8/9 lane change (N=10, T=0.1, only the
    steering-angle limit, y_ref = 7.5).
    """

    def for_class(self, cls: type[S]) -> S:
        """The settings of one formulation: this table's values of ``cls``'s fields."""
        return cls(**{f.name: getattr(self, f.name) for f in dataclasses.fields(cls)})
