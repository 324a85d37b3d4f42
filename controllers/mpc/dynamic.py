"""Dynamic keep-out constraint, eqs. (23)-(24): a QP with ymin computed outside the optimiser.

For each predicted step, ``ymin(k) = min(gamma2, gamma2 + S (x_s - |x(k) - xL(k)|))`` with
gamma2 = lead_y + y_s, S = tan(slope angle), x(k) = x0 + k v T (eq. (10): independent of
the inputs) and xL(k) = lead_x + k T lead_v (constant-speed lead); then ``y(k) + s >= ymin(k)``.
A 90-degree angle is the straight edge: ymin = gamma2 where |x - xL| <= x_s, no
constraint elsewhere (tan(90 deg) would give inf * 0 at the corner).
"""

from __future__ import annotations

import math

import numpy as np

from controllers.mpc.ocp import KeepOut, KeepOutMpc, Lead, profile_arrays
from controllers.mpc.qp import INF
from controllers.mpc.settings import DynamicSettings


def dynamic_ymin(xk: np.ndarray, xLk: np.ndarray, gamma2: float, x_s: float,
                 slope_deg: float) -> np.ndarray:
    """ymin of eq. (23) at each predicted step (-INF where the straight edge is absent)."""
    dist = np.abs(xk - xLk)
    if slope_deg >= 90.0:
        return np.where(dist <= x_s, gamma2, -INF)
    S = math.tan(math.radians(slope_deg))
    return np.minimum(gamma2, gamma2 + S * (x_s - dist))


class DynamicMpc(KeepOutMpc):
    """``mpc-straight`` (90 degrees) and ``mpc-sloped`` (22.5 degrees by default)."""

    n_extra = 1
    settings: DynamicSettings

    def __init__(self, name: str, settings: DynamicSettings, slope_deg: float) -> None:
        super().__init__(name, settings)
        self.slope_deg = float(slope_deg)

    def keep_out_bounds(self, t: float, xk: np.ndarray, lead: Lead) -> KeepOut:
        xLk = lead.x_at(self.model.k * self.settings.T)
        gamma2 = lead.y + self.settings.y_s
        return KeepOut([dynamic_ymin(xk, xLk, gamma2, self.x_s, self.slope_deg)])

    def keep_out_arrays(self, t: float, xk: np.ndarray, lead: Lead,
                        keep_out: KeepOut) -> dict[str, np.ndarray]:
        """The forbidden region at the call time around the lead (map frame), and the
        ymin vector the optimiser used at the predicted x (path frame)."""
        gamma2 = lead.y + self.settings.y_s
        floor = min(self.settings.gamma1_value, gamma2)
        xs = self.x_s
        if self.slope_deg >= 90.0:
            run = 0.0
        else:
            run = (gamma2 - floor) / math.tan(math.radians(self.slope_deg))
        xl = lead.x
        poly = np.array([(xl - xs - run, floor), (xl - xs, gamma2), (xl + xs, gamma2),
                         (xl + xs + run, floor), (xl - xs - run, floor)])
        return {"keep_out": poly,
                "keep_out_bound": profile_arrays(xk, keep_out.bounds[0])}
