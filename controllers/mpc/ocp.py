"""The MPC block every formulation shares (paper section IV): inputs, fallback, diagnostics.

Prediction model: eq. (10), the kinematic bicycle linearised around theta = 0, delta = 0,
with sample time T over N steps (``controllers.mpc.prediction``). Cost: eq. (15), ``q *
sum (y(k) - y_ref)^2`` over the predicted states z(k+1)..z(k+N) plus ``W * s^2`` for every
slack. Constraints: eq. (14) with the limits of eq. (25), each a setting that may be absent
(None). The QP and its solver are ``controllers.mpc.qp``; the settings
``controllers.mpc.settings``.

Indexing (a decision the paper leaves open, see DESIGN.md "Ambiguities"): the decision
variables are the inputs u(k)..u(k+N-1); the cost and every state constraint act on the
predicted states z(k+1)..z(k+N); the rate limit compares u(k) with the input currently
applied to the plant. Under eq. (10) y has relative degree 2 in delta, so y(k+1) is fixed
by the measured state: its constraints are kept (their slack is a constant of the call,
reported in ``cost`` and ``max_slack``) but cannot be changed by the optimiser. State
constraints are soft (own slack per constraint row, weight W, the paper's ``s^T W s``);
input constraints (|delta|, rate) are hard.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from controllers.mpc.prediction import CondensedModel, predict_nonlinear
from controllers.mpc.qp import INF, HorizonQP, soft_violation
from controllers.mpc.settings import KeepOutSettings, OcpSettings
from testbench.core.blocks import Diagnostics

SLACK_REPORT = 1e-3
"""A call's status is "slack" when some slack exceeds this (m, rad, or the ellipse's unit).
With the paper's quadratic slack penalty an active soft constraint is always violated a
little (about q * deviation / W, 5e-5 m here), so smaller slacks still count as "ok"."""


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


@dataclass
class KeepOut:
    """A formulation's keep-out rows for one call, handed from ``keep_out_bounds`` to
    ``keep_out_arrays`` (so nothing of the call is kept on the block)."""

    bounds: list[np.ndarray]
    """Lower bounds on y(1..N), one array per extra row group (-INF = absent)."""
    failed: Plan | None = None
    """A failed Plan when the formulation has no feasible choice (the call stops there)."""
    modes: np.ndarray | None = None
    """The mixed-integer formulation's chosen mode per step (1, 2, 3; 0: none allowed)."""


class MpcBlock:
    """Base of every MPC controller block: input handling, fallback and diagnostics.

    A formulation implements ``_plan``; ``step`` never raises: a failed solve (or any
    error inside it) falls back to the previous plan shifted to the current time, or,
    without one, holds the applied input; each fallback is counted.
    """

    inputs: tuple[str, ...] = ("x", "y", "theta", "delta", "lead_x", "lead_y", "lead_v")
    outputs: tuple[str, ...] = ("delta",)
    uses_lead = True

    def __init__(self, name: str, settings: OcpSettings) -> None:
        settings.validate()
        self.name = name
        self.settings = settings
        self.period = settings.call_period
        self.model = CondensedModel(settings.N, settings.T, settings.v, settings.l)
        self.diagnostics: Diagnostics | None = None
        self.diagnostic_arrays = True
        """Whether each call's report predicts the trajectories it draws (``prediction``,
        ``prediction_nonlinear``): only observers draw them, so a run that nobody records or
        watches turns this off (a third of a sweep point's MPC time)."""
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

    def _rebuild(self) -> None:
        """``rebuild = true``: formulate the problem anew before this call (as YALMIP)."""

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
                if s.rebuild:
                    self._rebuild()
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
        if self.diagnostic_arrays and math.isfinite(x0):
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

    def __init__(self, name: str, settings: OcpSettings) -> None:
        super().__init__(name, settings)
        self.qp = HorizonQP(settings, self.model, self.n_extra)
        # Work arrays: the QP's bound vectors; every call rewrites the rows that change.
        self._bu = self.qp.bu.copy()
        self._bl = self.qp.bl.copy()

    def _reset_solver(self) -> None:
        self.qp.setup()

    def _rebuild(self) -> None:
        """Condense the QP and set up a new DAQP workspace (no hot start) for this call."""
        self.qp = HorizonQP(self.settings, self.model, self.n_extra)
        self._bu = self.qp.bu.copy()
        self._bl = self.qp.bl.copy()

    def keep_out_bounds(self, t: float, xk: np.ndarray, lead: Lead) -> KeepOut:
        """Lower bounds on y(1..N), one array per extra row group (-INF = absent), or a
        failed Plan when the formulation has no feasible choice."""
        return KeepOut([])

    def keep_out_arrays(self, t: float, xk: np.ndarray, lead: Lead,
                        keep_out: KeepOut) -> dict[str, np.ndarray]:
        """Geometry of the keep-out for the recording."""
        return {}

    def base_vectors(self, x0: float, y0: float, th0: float,
                     u_prev: float) -> tuple[np.ndarray, np.ndarray]:
        """Fill the bounds of the rate, y-box and theta rows; return y_free(1..N) (the
        predicted y with u = 0) and the QP's linear term f of this call."""
        s = self.settings
        qp = self.qp
        y_free = y0 + self.model.kvT * th0  # y(1..N) with u = 0
        f = qp.F @ (y_free[1:] - s.y_ref)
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
        return y_free, f

    def box_slacks(self, y: np.ndarray, th: np.ndarray) -> list[np.ndarray]:
        """Slacks of the y and theta boxes at every step 1..N (the fixed y(1) included)."""
        s = self.settings
        out = []
        if self.qp.ybox_slice is not None:
            out.append(soft_violation(y, s.y_min, s.y_max))
        if self.qp.theta_slice is not None:
            out.append(soft_violation(th, -s.theta_max, s.theta_max))
        return out

    def paper_cost(self, y: np.ndarray, slacks: list[np.ndarray],
                   u: np.ndarray | None = None) -> tuple[float, float]:
        """Eq. (15) at the solution (without the r_last regulariser, with eq. (11)'s R ||u||^2
        when R > 0) and the largest slack."""
        s = self.settings
        sl = np.concatenate(slacks) if slacks else np.zeros(1)
        cost = s.q * float(np.dot(y - s.y_ref, y - s.y_ref)) + self.qp.W * float(np.dot(sl, sl))
        if s.R != 0.0 and u is not None:
            cost += s.R * float(np.dot(u, u))
        return cost, float(sl.max())

    def _plan(self, t: float, x0: float, y0: float, th0: float, u_prev: float,
              lead: Lead | None) -> Plan:
        s = self.settings
        m = self.model
        qp = self.qp
        y_free, f = self.base_vectors(x0, y0, th0, u_prev)
        bl = self._bl
        keep_out = KeepOut([])
        xk = x0 + m.kvT
        if qp.extra_slices:
            if lead is not None:
                keep_out = self.keep_out_bounds(t, xk, lead)
                if keep_out.failed is not None:
                    return keep_out.failed
            else:
                keep_out = KeepOut([np.full(s.N, -INF) for _ in qp.extra_slices])
            for sl, lo in zip(qp.extra_slices, keep_out.bounds):
                bl[sl] = np.maximum(lo[1:] - y_free[1:], -INF)
        res = qp.solve(f, self._bu, bl)
        if not res.ok:
            return Plan(res.u, res.status, False, solve_time=res.solve_time, iterations=res.iterations)
        u = res.u
        y = y_free + m.Gy @ u
        th = th0 + m.Gth @ u
        slacks = self.box_slacks(y, th)
        for lo in keep_out.bounds:
            slacks.append(np.maximum(lo - y, 0.0))
        cost, max_slack = self.paper_cost(y, slacks, u)
        status = "ok" if max_slack <= SLACK_REPORT else "slack"
        arrays = self.keep_out_arrays(t, xk, lead, keep_out) if lead is not None else {}
        return Plan(u, status, True, cost=cost, max_slack=max_slack, solve_time=res.solve_time,
                    iterations=res.iterations, arrays=arrays, scalars={"qp_fval": res.fval},
                    y=y, theta=th)


class KeepOutMpc(QpMpcBlock):
    """A QP MPC that keeps out of a region around the lead car, x_s long."""

    def __init__(self, name: str, settings: KeepOutSettings) -> None:
        super().__init__(name, settings)
        self.x_s = settings.x_safety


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
