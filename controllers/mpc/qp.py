"""The condensed QP of the MPC family, set up once in a DAQP workspace (paper section IV).

The QP is condensed once onto the N inputs (H, the constraint matrix and the prediction
maps are fixed by the settings), set up once in a DAQP workspace, and per call only the
linear term and the bounds change; DAQP hot-starts from the previous working set. Soft
constraints use DAQP's own soft-constraint handling (an exact quadratic slack penalty,
weight ``1 / (2 rho) = W``), so no slack variables enlarge the problem.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import daqp

from controllers.mpc.prediction import CondensedModel
from controllers.mpc.settings import OcpSettings
from testbench.core.errors import ScenarioError
from testbench.core.vehicle import STUDY_VEHICLE

INF = 1e30
"""What DAQP reads as an absent bound."""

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

    def __init__(self, s: OcpSettings, model: CondensedModel, n_extra: int) -> None:
        N = s.N
        self.N = N
        self.model = model
        self.W = float(s.slack_weight)
        self.rho = 1.0 / (2.0 * self.W)
        Gy2 = model.Gy[1:]  # rows y(2..N); y(1) cannot be influenced
        with np.errstate(over="ignore", invalid="ignore"):
            H = 2.0 * s.q * (Gy2.T @ Gy2)
            H[N - 1, N - 1] += 2.0 * s.r_last
            if s.R != 0.0:  # eq. (11)'s input term; nothing added at R = 0 (eq. (12))
                H += 2.0 * s.R * np.eye(N)
            # f = F @ (y_free(2..N) - y_ref)
            self.F = 2.0 * s.q * Gy2.T
        if not (np.isfinite(H).all() and np.isfinite(model.Gth).all() and math.isfinite(self.rho)):
            raise ScenarioError(
                f"mpc settings v = {s.v}, l = {s.l}, T = {s.T}, N = {s.N}, q = {s.q}, "
                f"slack_weight = {s.slack_weight}: the condensed QP overflows; use physical "
                f"values (m, s, rad; e.g. l = {STUDY_VEHICLE.wheelbase:g}, T = 0.3, q = 1, "
                "slack_weight = 1e5)")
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
        self.rho_default = np.zeros(self.m)
        """DAQP's soft weight of every row as set up (rho = 1 / (2 W) on the soft rows):
        ``solve`` uses it unless given others; copy it to vary some rows (do not write it)."""
        self.rho_default[N:][self.sense[N:] == 8] = self.rho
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
        self.daqp.soft_weights(rho_l=self.rho_default, rho_u=self.rho_default)
        self._rho_current = self.rho_default  # the workspace holds exactly these weights

    def solve(self, f: np.ndarray, bu: np.ndarray, bl: np.ndarray,
              rho: np.ndarray | None = None) -> QpResult:
        """Update the vectors and solve, hot-starting from the last working set."""
        self.daqp.update(f=f, bupper=bu, blower=bl)
        if rho is not None:
            self.daqp.soft_weights(rho_l=rho, rho_u=rho)
            self._rho_current = rho
        elif self._rho_current is not self.rho_default:
            self.daqp.soft_weights(rho_l=self.rho_default, rho_u=self.rho_default)
            self._rho_current = self.rho_default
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


