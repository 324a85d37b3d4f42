"""Elliptical keep-out, eq. (17): an NLP, solved by sequential convex programming on the
condensed QP (each iterate one DAQP solve, hot-started).

The constraint ``g(y) + s >= 1`` with ``g = ((x - xL)/x_s)^2 + ((y - yL)/y_s)^2`` involves
y only (x(k) and xL(k) are known, as in the other formulations), and g is convex in y. Its
tangent at a point p is a lower bound of g, so replacing g by the tangent gives a
*restriction*: the soft penalty W (1 - g_lin(y))_+^2 majorises W (1 - g(y))_+^2, equal at
p. Iterating (p := the last predicted y) is a majorise-minimise scheme: every iterate is
feasible, the cost of eq. (15) never increases, and a fixed point is a KKT point of the
NLP (same value and gradient as the tangent). Each tangent is a row ``y(k) >= bound``
with its own soft weight W a^2 (a = g'(p), so the slack is the paper's s), so the QP
matrix never changes; only bounds and weights do.

The NLP is non-convex: each step's y can be left or right of the lead. Each step is
linearised on the side its iterate is on (so the fixed point is a KKT point of the NLP,
as a local solver like the paper's fmincon finds); where the gradient vanishes (on the
lead's centre line, as at the start of the overtake) it is linearised at the ellipse
boundary of the preferred side instead, still a valid restriction. The preferred side is
the one with more room inside [y_min, y_max] (the left for the paper's road); without y
bounds, the side the ego is on.
"""

from __future__ import annotations


import numpy as np

from controllers.mpc.ocp import SLACK_REPORT, KeepOutMpc, Lead, Plan, ellipse_polygon
from controllers.mpc.qp import INF
from controllers.mpc.settings import EllipticalSettings



def pass_side(s: EllipticalSettings, lead: Lead, y0: float) -> float:
    """+1 to pass on the left (y > yL), -1 on the right: the side with more room in
    [y_min, y_max], else the side the ego car is on (the DAQP and the CasADi solvers alike)."""
    if s.y_min is not None and s.y_max is not None:
        room_left = s.y_max - (lead.y + s.y_s)
        room_right = (lead.y - s.y_s) - s.y_min
        if room_left != room_right:
            return 1.0 if room_left > room_right else -1.0
    return 1.0 if y0 >= lead.y else -1.0

class EllipticalMpc(KeepOutMpc):
    """``mpc-elliptical``: eq. (17) around the lead, semi-axes x_s and y_s."""

    n_extra = 1
    settings: EllipticalSettings

    def __init__(self, name: str, settings: EllipticalSettings) -> None:
        super().__init__(name, settings)
        # Work array: the soft weights of the QP's rows; each iterate rewrites the tangent
        # rows, the others keep the QP's defaults.
        self._rho = self.qp.rho_default.copy()

    def _rebuild(self) -> None:
        super()._rebuild()
        self._rho = self.qp.rho_default.copy()

    def _plan(self, t: float, x0: float, y0: float, th0: float, u_prev: float,
              lead: Lead | None) -> Plan:
        if lead is None:
            return self._plan_without_lead(t, x0, y0, th0, u_prev)
        s = self.settings
        m = self.model
        qp = self.qp
        N = s.N
        W = qp.W
        xs, ys, yL = self.x_s, s.y_s, lead.y
        y_free, f = self.base_vectors(x0, y0, th0, u_prev)
        xk = x0 + m.kvT
        dx2 = ((xk - lead.x_at(m.k * s.T)) / xs) ** 2
        r2 = 1.0 - dx2  # > 0 where the ellipse spans step k
        spans = r2 > 0.0
        h = ys * np.sqrt(np.maximum(r2, 0.0))  # half-height of the ellipse at step k
        side = pass_side(self.settings, lead, y0)
        sl = qp.extra_slices[0]
        bl, bu, rho = self._bl, self._bu, self._rho
        guess = self.shifted_plan(t)
        u = guess if guess is not None else np.zeros(N)
        p = y_free + m.Gy @ u
        total_time = 0.0
        total_iter = 0
        n_qp = 0
        converged = False
        rows = spans[1:]
        for _ in range(int(s.sqp_max_iter)):
            # per step, linearise on the side of the lead the iterate is on; where the
            # gradient vanishes (on the centre line) at the boundary of the preferred side
            off = p - yL
            centre = spans & (np.abs(off) <= 1e-6)
            p = np.where(centre, yL + side * h, p)
            a = 2.0 * (p - yL) / (ys * ys)
            g_p = dx2 + ((p - yL) / ys) ** 2
            use = rows & (np.abs(a[1:]) > 1e-12)
            a2 = np.where(use, a[1:], 1.0)
            bound = p[1:] + (1.0 - g_p[1:]) / a2 - y_free[1:]
            upper = a2 < 0.0  # right of the lead: the tangent bounds y from above
            bl[sl] = np.where(use & ~upper, bound, -INF)
            bu[sl] = np.where(use & upper, bound, INF)
            rho[sl] = np.where(use, 1.0 / (2.0 * W * a2 * a2), qp.rho)
            res = qp.solve(f, bu, bl, rho)
            n_qp += 1
            total_time += res.solve_time
            total_iter += res.iterations
            if not res.ok:
                return Plan(res.u, res.status, False, solve_time=total_time, iterations=total_iter,
                            scalars={"qp_solves": float(n_qp)})
            step = float(np.max(np.abs(res.u - u)))
            u = res.u
            p = y_free + m.Gy @ u
            if step <= s.sqp_tol:
                converged = True
                break
        y = p
        th = th0 + m.Gth @ u
        slacks = self.box_slacks(y, th)
        slacks.append(np.maximum(1.0 - dx2 - ((y - yL) / ys) ** 2, 0.0))
        cost, max_slack = self.paper_cost(y, slacks, u)
        status = ("ok" if max_slack <= SLACK_REPORT else "slack") if converged else "ok-not-converged"
        profile = np.column_stack((xk, np.where(spans, yL + side * h, np.nan)))
        return Plan(u, status, True, cost=cost, max_slack=max_slack, solve_time=total_time,
                    iterations=total_iter,
                    scalars={"qp_solves": float(n_qp), "converged": float(converged)},
                    arrays={"keep_out": ellipse_polygon(lead.x, lead.y, xs, ys),
                            "keep_out_bound": profile},
                    y=y, theta=th)

    def _plan_without_lead(self, t: float, x0: float, y0: float, th0: float,
                           u_prev: float) -> Plan:
        # the tangent rows: the plain plan resets their lower bounds (to -INF without a lead),
        # not their upper ones
        sl = self.qp.extra_slices[0]
        self._bu[sl] = INF
        return super()._plan(t, x0, y0, th0, u_prev, None)
