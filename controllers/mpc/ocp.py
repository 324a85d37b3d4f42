"""The optimal control problem all MPC formulations share (paper section IV).

Prediction model: eq. (10), the kinematic bicycle linearised around theta = 0, delta = 0,
with sample time T over N steps. Cost: eq. (15), ``q * sum (y(k) - y_ref)^2`` over the
predicted states z(k+1)..z(k+N) plus ``W * s^2`` for every slack. Constraints: eq. (14)
with the limits of eq. (25), each a setting that may be absent (None).

Indexing (a decision the paper leaves open, see DESIGN.md "Ambiguities"): the decision
variables are the inputs u(k)..u(k+N-1); the cost and every state constraint act on the
predicted states z(k+1)..z(k+N); the rate limit compares u(k) with the input currently
applied to the plant. Under eq. (10) y has relative degree 2 in delta, so y(k+1) is fixed
by the measured state: its constraints are kept (their slack is a constant of the call,
reported in ``cost`` and ``max_slack``) but cannot be changed by the optimiser. State
constraints are soft (own slack per constraint row, weight W, the paper's ``s^T W s``);
input constraints (|delta|, rate) are hard.

Solver: the QP is condensed once onto the N inputs (H, the constraint matrix and the
prediction maps are fixed by the settings), set up once in a DAQP workspace, and per call
only the linear term and the bounds change; DAQP hot-starts from the previous working set.
Soft constraints use DAQP's own soft-constraint handling (an exact quadratic slack
penalty, weight ``1 / (2 rho) = W``), so no slack variables enlarge the problem.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import daqp

from controllers.safety import greibe_distance as _greibe
from testbench.core.blocks import Diagnostics
from testbench.core.errors import ScenarioError

INF = 1e30
"""What DAQP reads as an absent bound."""

SLACK_REPORT = 1e-3
"""A call's status is "slack" when some slack exceeds this (m, rad, or the ellipse's unit).
With the paper's quadratic slack penalty an active soft constraint is always violated a
little (about q * deviation / W, 5e-5 m here), so smaller slacks still count as "ok"."""

_DAQP_STATUS = {
    1: "ok",
    2: "ok",  # SOFT_OPTIMAL: optimal, some soft constraint violated (see max_slack)
    -1: "infeasible",
    -2: "cycling",
    -3: "unbounded",
    -4: "iteration_limit",
    -5: "nonconvex",
    -6: "overdetermined_initial_active_set",
    -100: "non_finite",
}


def greibe_distance(v_mps: float, friction: float) -> float:
    """Safety distance in x of eq. (1), Greibe's braking distance ``v^2 / (250 f)``.

    The formula takes v in km/h (at 30 m/s, f = 0.8: 108^2 / 200 = 58.3 m); in m/s it
    would give 4.5 m, shorter than a car.
    """
    if not (friction > 0.0):
        raise ScenarioError(f"friction = {friction}: must be > 0 (0.8 dry asphalt, 0.1 ice)")
    return _greibe(float(v_mps), float(friction))  # one formula for the whole testbench


@dataclass
class MpcSettings:
    """Settings of every MPC formulation; the defaults are the overtake of Fig. 10.

    Use ``MpcSettings.lane_change()`` for the Fig. 8/9 lane change (N=10, T=0.1, only the
    steering-angle limit, y_ref = 7.5).
    """

    N: int = 15
    """Prediction horizon in steps (Fig. 10: 15; Fig. 8: 10)."""
    T: float = 0.3
    """Sample time of the prediction model, s (Fig. 10: 0.3; Fig. 8: 0.1)."""
    q: float = 1.0
    """Weight on (y - y_ref)^2, the element q22 of Q in eq. (13)."""
    slack_weight: float = 1e5
    """W of eq. (15)-(16): weight on every squared slack."""
    v: float = 30.0
    """Ego speed of the prediction model, m/s (assumed constant, section II)."""
    l: float = 4.7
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
    friction: float = 0.8
    """Friction factor f of Greibe's formula, eq. (1) (used when x_s is None)."""
    x_s: float | None = None
    """Safety distance in x, m; None = Greibe's distance from v and friction (58.3 m)."""
    y_s: float = 4.5
    """Safety distance in y, m: the keep-out reaches lead_y + y_s (= gamma2)."""
    gamma1: float | None = None
    """Right bound of the mixed-integer constraint, eq. (21); None = y_min (1.5 if absent)."""
    slope_deg: float = 22.5
    """Angle of the sloped edge of eq. (23), degrees; S = tan(angle); 90 = straight edge."""
    big_m: float = 1000.0
    """The large constant c of eq. (20)-(22); the MIQP is infeasible (as formulated) when
    |x - xL| comes within x_s of c."""
    period: float | None = None
    """How often the controller runs, s; None = T."""
    r_last: float = 1e-4
    """Weight on u(k+N-1)^2. The last input enters no cost term of eq. (12) (y(k+N)
    depends on inputs up to u(k+N-2)), so without it the QP is only semi-definite; this
    picks the smallest such input and changes the optimal cost by <= r_last*delta_max^2."""
    qp_iter_limit: int = 1000
    """Iteration limit of each QP solve; reaching it counts as a failed solve."""
    sqp_max_iter: int = 50
    """Elliptical only: maximum sequential-convex iterations per call."""
    sqp_tol: float = 1e-9
    """Elliptical only: stop when the inputs change by less than this (rad)."""

    @classmethod
    def lane_change(cls, q: float = 1.0, N: int = 10, T: float = 0.1, **overrides: Any) -> "MpcSettings":
        """The Fig. 8/9 settings: change to the left lane, only the steering-angle limit."""
        base = dict(N=N, T=T, q=q, y_ref=7.5, delta_rate_max=None, y_min=None, y_max=None,
                    theta_max=None)
        base.update(overrides)
        return cls(**base)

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

    @property
    def call_period(self) -> float:
        """The block's period in s."""
        return float(self.period) if self.period is not None else float(self.T)

    def validate(self) -> None:
        """Raise ScenarioError (one line: field and fix) for settings no controller can use."""
        def bad(name: str, why: str) -> None:
            raise ScenarioError(f"mpc setting {name} = {getattr(self, name)!r}: {why}")

        if isinstance(self.N, bool) or not isinstance(self.N, (int, np.integer)) or self.N < 1:
            bad("N", "the horizon must be an integer >= 1 (Fig. 10 uses 15)")
        for name in ("T", "v", "l", "slack_weight", "q", "y_s", "friction", "big_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float, np.floating)) and math.isfinite(value) and value > 0):
                bad(name, "must be a finite number > 0")
        for name in ("delta_max", "delta_rate_max", "theta_max", "x_s", "period"):
            value = getattr(self, name)
            if value is not None and not (math.isfinite(value) and value > 0):
                bad(name, "must be a finite number > 0, or None for absent")
        for name in ("y_ref", "y_min", "y_max", "gamma1"):
            value = getattr(self, name)
            if value is not None and not math.isfinite(value):
                bad(name, "must be a finite number" + ("" if name == "y_ref" else " or None"))
        if self.y_min is not None and self.y_max is not None and self.y_min > self.y_max:
            bad("y_min", f"is above y_max = {self.y_max}: lower the lower bound or raise y_max")
        if not (0.0 < self.slope_deg <= 90.0):
            bad("slope_deg", "must be in (0, 90] degrees (90 = straight edge)")
        if not (self.r_last > 0.0 and math.isfinite(self.r_last)):
            bad("r_last", "must be a small number > 0 (keeps the QP strictly convex)")
        if int(self.qp_iter_limit) < 1:
            bad("qp_iter_limit", "must be >= 1")
        if int(self.sqp_max_iter) < 1:
            bad("sqp_max_iter", "must be >= 1")
        if not (self.sqp_tol > 0.0):
            bad("sqp_tol", "must be > 0")


class CondensedModel:
    """Eq. (10) stacked over the horizon: states z(1..N) as affine maps of u(0..N-1).

    x(k) = x0 + k v T does not depend on the inputs; theta(k) = theta0 + Gth[k-1] @ u and
    y(k) = y0 + k v T theta0 + Gy[k-1] @ u, with Gy[0] = 0 (relative degree 2).
    """

    def __init__(self, N: int, T: float, v: float, l: float) -> None:
        self.N = N
        self.T = T
        self.v = v
        self.vT = v * T
        self.b = v / l * T
        k = np.arange(1, N + 1, dtype=float)
        self.k = k
        self.kvT = k * self.vT
        j = np.arange(N)
        kk = np.arange(1, N + 1)[:, None]
        with np.errstate(over="ignore", invalid="ignore"):
            self.Gth = np.where(j[None, :] < kk, self.b, 0.0)
            self.Gy = np.where(j[None, :] < kk - 1, self.vT * self.b * (kk - 1 - j[None, :]), 0.0)

    def predict(self, t0: float, x0: float, y0: float, th0: float, u: np.ndarray,
                y: np.ndarray | None = None, th: np.ndarray | None = None) -> np.ndarray:
        """(N+1, 4): one row (t, x, y, theta) per step 0..N under the linear model; pass
        y(1..N) and theta(1..N) if they are already computed."""
        out = np.empty((self.N + 1, 4))
        out[0] = (t0, x0, y0, th0)
        out[1:, 0] = t0 + self.k * self.T
        out[1:, 1] = x0 + self.kvT
        out[1:, 2] = y if y is not None else y0 + self.kvT * th0 + self.Gy @ u
        out[1:, 3] = th if th is not None else th0 + self.Gth @ u
        return out


def predict_nonlinear(t0: float, x0: float, y0: float, th0: float, u: np.ndarray, T: float,
                      v: float, l: float) -> np.ndarray:
    """(N+1, 4): one row (t, x, y, theta) per step 0..N under eq. (2), inputs held over T.

    Exact integration of the kinematic bicycle (each step a circular arc, advanced along
    its chord), to show in a recording how far the linear prediction the optimiser used is
    from the nonlinear model. A scalar loop: cheaper than numpy for N ~ 15.
    """
    k = 0.5 * v * T / l
    vT = v * T
    t, x, y, th = t0, x0, y0, th0
    rows = [(t, x, y, th)]
    for ui in u.tolist():
        h = k * math.tan(ui)  # half the heading change over the step
        chord = vT * (math.sin(h) / h) if h != 0.0 else vT
        mid = th + h
        t += T
        x += chord * math.cos(mid)
        y += chord * math.sin(mid)
        th += 2.0 * h
        rows.append((t, x, y, th))
    return np.array(rows)


@dataclass
class QpResult:
    """One DAQP solve of the condensed QP."""

    u: np.ndarray
    fval: float
    exitflag: int
    solve_time: float
    iterations: int

    @property
    def status(self) -> str:
        return _DAQP_STATUS.get(self.exitflag, f"daqp_exitflag_{self.exitflag}")

    @property
    def ok(self) -> bool:
        return self.exitflag > 0


class HorizonQP:
    """The condensed QP of one formulation, set up once in a DAQP workspace.

    Variables: u(0..N-1). Simple bounds: |u| <= delta_max (hard). General rows, in order:
    rate limit (N rows, hard, if set); y box on y(2..N) (N-1 rows, soft, if any y bound is
    set); theta box on theta(1..N) (N rows, soft, if set); then ``n_extra`` groups of N-1
    soft rows on y(2..N) for the formulation's keep-out constraints. Every row's matrix is
    fixed; per call only f, the bounds and (optionally) the soft weights change.
    """

    def __init__(self, s: MpcSettings, model: CondensedModel, n_extra: int) -> None:
        N = s.N
        self.N = N
        self.model = model
        self.W = float(s.slack_weight)
        self.rho = 1.0 / (2.0 * self.W)
        Gy2 = model.Gy[1:]  # rows y(2..N); y(1) cannot be influenced
        with np.errstate(over="ignore", invalid="ignore"):
            H = 2.0 * s.q * (Gy2.T @ Gy2)
            H[N - 1, N - 1] += 2.0 * s.r_last
            # f = F @ (y_free(2..N) - y_ref)
            self.F = 2.0 * s.q * Gy2.T
        if not (np.isfinite(H).all() and np.isfinite(model.Gth).all() and math.isfinite(self.rho)):
            raise ScenarioError(
                f"mpc settings v = {s.v}, l = {s.l}, T = {s.T}, N = {s.N}, q = {s.q}, "
                f"slack_weight = {s.slack_weight}: the condensed QP overflows; use physical "
                "values (m, s, rad; e.g. l = 4.7, T = 0.3, q = 1, slack_weight = 1e5)")
        self.H = H
        rows: list[np.ndarray] = []
        soft: list[bool] = []
        self.rate_slice = self.ybox_slice = self.theta_slice = None
        start = N  # bounds index of the first general row
        if s.delta_rate_max is not None:
            D = np.eye(N) - np.eye(N, k=-1)
            rows.append(D)
            soft += [False] * N
            self.rate_slice = slice(start, start + N)
            start += N
        if s.y_min is not None or s.y_max is not None:
            rows.append(Gy2)
            soft += [True] * (N - 1)
            self.ybox_slice = slice(start, start + N - 1)
            start += N - 1
        if s.theta_max is not None:
            rows.append(model.Gth)
            soft += [True] * N
            self.theta_slice = slice(start, start + N)
            start += N
        self.extra_slices = []
        for _ in range(n_extra):
            rows.append(Gy2)
            soft += [True] * (N - 1)
            self.extra_slices.append(slice(start, start + N - 1))
            start += N - 1
        self.m = start
        self.A = np.vstack(rows) if rows else np.zeros((0, N))
        self.sense = np.zeros(self.m, dtype=np.intc)
        self.sense[N:] = np.where(np.array(soft, dtype=bool), 8, 0) if soft else 0
        self.bu = np.full(self.m, INF)
        self.bl = np.full(self.m, -INF)
        if s.delta_max is not None:
            self.bu[:N] = s.delta_max
            self.bl[:N] = -s.delta_max
        self.rate_step = (s.delta_rate_max * s.T) if s.delta_rate_max is not None else None
        self.rate_first = (s.delta_rate_max * s.call_period) if s.delta_rate_max is not None else None
        if self.rate_slice is not None:
            self.bu[self.rate_slice] = self.rate_step
            self.bl[self.rate_slice] = -self.rate_step
        self.iter_limit = int(s.qp_iter_limit)
        self._rho_default = np.zeros(self.m)
        self._rho_default[N:][self.sense[N:] == 8] = self.rho
        self.setup()

    def setup(self) -> None:
        """(Re)create the workspace: forgets the working set of earlier solves."""
        if not hasattr(daqp, "Model") or not hasattr(daqp.Model, "soft_weights"):
            raise ScenarioError(
                f"mpc: daqp {getattr(daqp, '__version__', '(unknown version)')} lacks "
                "per-constraint soft weights (daqp.Model.soft_weights): pip install 'daqp>=0.11'")
        self.daqp = daqp.Model()
        f0 = np.zeros(self.N)
        flag, _ = self.daqp.setup(self.H, f0, self.A, self.bu.copy(), self.bl.copy(), self.sense.copy())
        if flag < 0:
            raise ScenarioError(
                f"mpc: DAQP cannot set up the QP (exitflag {flag}): the settings q, "
                "slack_weight, r_last, v, l, T are too far apart in scale; use physical values")
        self.daqp.settings = {"iter_limit": self.iter_limit}
        self.daqp.soft_weights(rho_l=self._rho_default, rho_u=self._rho_default)
        self._rho_current = self._rho_default.copy()

    def solve(self, f: np.ndarray, bu: np.ndarray, bl: np.ndarray,
              rho: np.ndarray | None = None) -> QpResult:
        """Update the vectors and solve, hot-starting from the last working set."""
        self.daqp.update(f=f, bupper=bu, blower=bl)
        if rho is not None:
            self.daqp.soft_weights(rho_l=rho, rho_u=rho)
            self._rho_current = rho
        elif self._rho_current is not self._rho_default:
            self.daqp.soft_weights(rho_l=self._rho_default, rho_u=self._rho_default)
            self._rho_current = self._rho_default
        x, fval, flag, info = self.daqp.solve()
        x = np.array(x, dtype=float)
        if flag > 0 and not np.isfinite(x).all():
            flag = -100  # "non_finite": e.g. a state so large that the vectors overflowed
        result = QpResult(x, float(fval), int(flag), float(info["solve_time"]),
                          int(info["iterations"]))
        if flag < 0:
            self.setup()  # do not hot-start the next call from a failed working set
        return result


def soft_violation(value: np.ndarray, lower: np.ndarray | float | None,
                   upper: np.ndarray | float | None) -> np.ndarray:
    """Slack a soft box needs at the given values (0 where it holds)."""
    out = np.zeros_like(value)
    if lower is not None:
        out = np.maximum(out, lower - value)
    if upper is not None:
        out = np.maximum(out, value - upper)
    return out


@dataclass
class Lead:
    """The lead vehicle as measured at this call; predicted at constant speed and lane."""

    x: float
    y: float
    v: float

    def x_at(self, t_offsets: np.ndarray) -> np.ndarray:
        return self.x + self.v * t_offsets


@dataclass
class Plan:
    """What a formulation returns for one call."""

    u: np.ndarray
    status: str
    ok: bool
    cost: float = math.nan
    max_slack: float = math.nan
    solve_time: float = 0.0
    iterations: int = 0
    scalars: dict[str, float] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    y: np.ndarray | None = None
    """Predicted y(1..N) of the plan (linear model), if the formulation computed it."""
    theta: np.ndarray | None = None
    """Predicted theta(1..N) of the plan (linear model)."""


class MpcBlock:
    """Base of every MPC controller block: input handling, fallback and diagnostics.

    A formulation implements ``_plan``; ``step`` never raises: a failed solve (or any
    error inside it) falls back to the previous plan shifted to the current time, or,
    without one, holds the applied input; each fallback is counted.
    """

    inputs: tuple[str, ...] = ("x", "y", "theta", "delta", "lead_x", "lead_y", "lead_v")
    outputs: tuple[str, ...] = ("delta",)
    uses_lead = True

    def __init__(self, name: str, settings: MpcSettings) -> None:
        settings.validate()
        self.name = name
        self.settings = settings
        self.period = settings.call_period
        self.model = CondensedModel(settings.N, settings.T, settings.v, settings.l)
        self.x_s = settings.x_safety
        self.diagnostics: Diagnostics | None = None
        self._fallbacks = 0
        self._plan_u: np.ndarray | None = None
        self._plan_t = 0.0
        self._out = np.zeros(1)

    # -- life cycle --------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the previous plan, the fallback count and the solver's working set."""
        self.diagnostics = None
        self._fallbacks = 0
        self._plan_u = None
        self._plan_t = 0.0
        self._reset_solver()

    def _reset_solver(self) -> None:
        """Formulations with a workspace re-create it here."""

    # -- helpers for formulations -----------------------------------------------------
    def shifted_plan(self, t: float) -> np.ndarray | None:
        """The previous plan as seen from time t (held on its last input), or None."""
        if self._plan_u is None:
            return None
        N = self.settings.N
        j = int(math.floor((t - self._plan_t) / self.settings.T + 1e-9))
        j = min(max(j, 0), N)
        out = np.empty(N)
        out[: N - j] = self._plan_u[j:]
        out[N - j:] = self._plan_u[-1]
        return out

    def clip_applied(self, delta: float) -> float:
        """The applied input, clipped into |delta| <= delta_max so the rate limit is feasible."""
        dmax = self.settings.delta_max
        if dmax is None:
            return delta
        return min(max(delta, -dmax), dmax)

    # -- the block interface ----------------------------------------------------------
    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        """One MPC call: solve, apply the first input of the plan (or fall back)."""
        with np.errstate(all="ignore"):  # overflow shows as a failed call, not a warning
            return self._step(t, inputs)

    def _step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        t_start = time.perf_counter()
        s = self.settings
        x0 = y0 = th0 = math.nan
        u_applied = 0.0
        lead = None
        try:
            x0, y0, th0 = float(inputs[0]), float(inputs[1]), float(inputs[2])
            u_applied = float(inputs[3])
            if not math.isfinite(u_applied):
                u_applied = 0.0
            if self.uses_lead and len(inputs) >= 7:
                lx, ly, lv = float(inputs[4]), float(inputs[5]), float(inputs[6])
                if math.isfinite(lx) and math.isfinite(ly) and math.isfinite(lv):
                    lead = Lead(lx, ly, lv)
            if not (math.isfinite(x0) and math.isfinite(y0) and math.isfinite(th0)):
                plan = Plan(np.zeros(s.N), "bad_input", False)
            else:
                plan = self._plan(t, x0, y0, th0, self.clip_applied(u_applied), lead)
        except Exception as exc:  # never let a solver problem end the run
            plan = Plan(np.zeros(s.N), f"error:{type(exc).__name__}", False)
        if plan.ok:
            self._plan_u = plan.u.copy()
            self._plan_t = t
            u_out = plan.u
            status = plan.status
        else:
            self._fallbacks += 1
            shifted = self.shifted_plan(t)
            if shifted is not None:
                u_out = shifted
                status = f"fallback-shift:{plan.status}"
            else:
                u_out = np.full(s.N, self.clip_applied(u_applied))
                status = f"fallback-hold:{plan.status}"
        self._out[0] = u_out[0]
        try:
            self.diagnostics = self._diagnostics(t, x0, y0, th0, u_out, plan, status, lead, t_start)
        except Exception as exc:  # diagnostics must not end the run either
            self.diagnostics = Diagnostics(status=f"{status};diagnostics_error:{type(exc).__name__}",
                                           scalars={"fallbacks": float(self._fallbacks)})
        return self._out.copy()

    def _diagnostics(self, t: float, x0: float, y0: float, th0: float, u: np.ndarray, plan: Plan,
                     status: str, lead: Lead | None, t_start: float) -> Diagnostics:
        """The call's report. Arrays hold one point per row, as the recorder draws them:
        ``prediction`` and ``prediction_nonlinear`` (N+1, 4) rows (t, x, y, theta) from the
        current state (the linear model of eq. (10) the optimiser used, and eq. (2)
        integrated exactly); ``plan`` the N inputs; ``keep_out`` (n, 2) a closed polygon of
        the region forbidden at the call time around the lead's current position;
        ``keep_out_bound`` (N, 2) rows (x(k), bound on y) at the predicted x."""
        s = self.settings
        scalars = {
            "solve_time": plan.solve_time,
            "iterations": float(plan.iterations),
            "cost": plan.cost if plan.ok else math.nan,
            "max_slack": plan.max_slack if plan.ok else math.nan,
            "fallbacks": float(self._fallbacks),
        }
        scalars.update(plan.scalars)
        arrays: dict[str, np.ndarray] = {}
        if math.isfinite(x0):
            own = plan.ok and plan.y is not None
            arrays["prediction"] = self.model.predict(t, x0, y0, th0, u, plan.y if own else None,
                                                      plan.theta if own else None)
            arrays["prediction_nonlinear"] = predict_nonlinear(t, x0, y0, th0, u, s.T, s.v, s.l)
        arrays["plan"] = u.copy()
        arrays.update(plan.arrays)
        scalars["step_time"] = time.perf_counter() - t_start
        return Diagnostics(status=status, scalars=scalars, arrays=arrays)

    def _plan(self, t: float, x0: float, y0: float, th0: float, u_prev: float,
              lead: Lead | None) -> Plan:
        raise NotImplementedError


class QpMpcBlock(MpcBlock):
    """An MPC whose per-call problem is one QP: the lane change and the dynamic and
    mixed-integer keep-outs. Subclasses give the keep-out lower bounds on y(1..N)."""

    n_extra = 0
    """Groups of keep-out rows (N-1 rows each) the formulation adds."""

    def __init__(self, name: str, settings: MpcSettings) -> None:
        super().__init__(name, settings)
        self.qp = HorizonQP(settings, self.model, self.n_extra)
        self._bu = self.qp.bu.copy()
        self._bl = self.qp.bl.copy()

    def _reset_solver(self) -> None:
        self.qp.setup()

    def keep_out_bounds(self, t: float, xk: np.ndarray, lead: Lead) -> tuple[list[np.ndarray], Plan | None]:
        """Lower bounds on y(1..N), one array per extra row group (-INF = absent).

        Return a failed Plan instead when the formulation has no feasible choice.
        """
        return [], None

    def keep_out_arrays(self, t: float, xk: np.ndarray, lead: Lead, bounds: list[np.ndarray]) -> dict[str, np.ndarray]:
        """Geometry of the keep-out for the recording."""
        return {}

    def base_vectors(self, x0: float, y0: float, th0: float, u_prev: float) -> np.ndarray:
        """Fill f and the bounds of the rate, y-box and theta rows; return y_free(1..N)."""
        s = self.settings
        qp = self.qp
        y_free = y0 + self.model.kvT * th0  # y(1..N) with u = 0
        self._f = qp.F @ (y_free[1:] - s.y_ref)
        bu, bl = self._bu, self._bl
        if qp.rate_slice is not None:
            i = qp.rate_slice.start
            bu[i] = u_prev + qp.rate_first
            bl[i] = u_prev - qp.rate_first
        if qp.ybox_slice is not None:
            bl[qp.ybox_slice] = (s.y_min - y_free[1:]) if s.y_min is not None else -INF
            bu[qp.ybox_slice] = (s.y_max - y_free[1:]) if s.y_max is not None else INF
        if qp.theta_slice is not None:
            bl[qp.theta_slice] = -s.theta_max - th0
            bu[qp.theta_slice] = s.theta_max - th0
        return y_free

    def box_slacks(self, y: np.ndarray, th: np.ndarray) -> list[np.ndarray]:
        """Slacks of the y and theta boxes at every step 1..N (the fixed y(1) included)."""
        s = self.settings
        out = []
        if self.qp.ybox_slice is not None:
            out.append(soft_violation(y, s.y_min, s.y_max))
        if self.qp.theta_slice is not None:
            out.append(soft_violation(th, -s.theta_max, s.theta_max))
        return out

    def paper_cost(self, y: np.ndarray, slacks: list[np.ndarray]) -> tuple[float, float]:
        """Eq. (15) at the solution (without the r_last regulariser) and the largest slack."""
        s = self.settings
        sl = np.concatenate(slacks) if slacks else np.zeros(1)
        cost = s.q * float(np.dot(y - s.y_ref, y - s.y_ref)) + self.qp.W * float(np.dot(sl, sl))
        return cost, float(sl.max())

    def _plan(self, t: float, x0: float, y0: float, th0: float, u_prev: float,
              lead: Lead | None) -> Plan:
        s = self.settings
        m = self.model
        qp = self.qp
        y_free = self.base_vectors(x0, y0, th0, u_prev)
        bl = self._bl
        bounds: list[np.ndarray] = []
        xk = x0 + m.kvT
        if qp.extra_slices:
            if lead is not None:
                bounds, failed = self.keep_out_bounds(t, xk, lead)
                if failed is not None:
                    return failed
            else:
                bounds = [np.full(s.N, -INF) for _ in qp.extra_slices]
            for sl, lo in zip(qp.extra_slices, bounds):
                bl[sl] = np.maximum(lo[1:] - y_free[1:], -INF)
        res = qp.solve(self._f, self._bu, bl)
        if not res.ok:
            return Plan(res.u, res.status, False, solve_time=res.solve_time, iterations=res.iterations)
        u = res.u
        y = y_free + m.Gy @ u
        th = th0 + m.Gth @ u
        slacks = self.box_slacks(y, th)
        for lo in bounds:
            slacks.append(np.maximum(lo - y, 0.0))
        cost, max_slack = self.paper_cost(y, slacks)
        status = "ok" if max_slack <= SLACK_REPORT else "slack"
        arrays = self.keep_out_arrays(t, xk, lead, bounds) if lead is not None else {}
        return Plan(u, status, True, cost=cost, max_slack=max_slack, solve_time=res.solve_time,
                    iterations=res.iterations, arrays=arrays, scalars={"qp_fval": res.fval},
                    y=y, theta=th)


def ellipse_polygon(xc: float, yc: float, ax: float, ay: float, n: int = 48) -> np.ndarray:
    """Closed polygon of an axis-aligned ellipse: one (x, y) row per vertex."""
    a = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return np.column_stack((xc + ax * np.cos(a), yc + ay * np.sin(a)))


def profile_arrays(xk: np.ndarray, lower: np.ndarray) -> np.ndarray:
    """One (x, bound) row per step: the bound on y the optimiser used at each predicted x
    (NaN where there is none)."""
    out = np.empty((xk.size, 2))
    out[:, 0] = xk
    out[:, 1] = lower
    out[lower <= -INF / 2, 1] = np.nan
    return out
