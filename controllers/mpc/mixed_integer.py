"""Mixed-integer keep-out, eqs. (18)-(22): big-M with three binaries per step, solved exactly.

The MIQP (binaries f1, f2, f3 per step with f1 + f2 + f3 = 2, so exactly one is 0 and
selects a "mode": 1 behind, 2 alongside, 3 ahead of the lead) reduces to ONE QP:

1. Eq. (20) constrains only x(k) and the lead's xL(k) (phi1 = xL - x_s, phi2 = xL + x_s),
   and both are known before optimising: x(k) = x0 + k v T does not depend on delta in
   eq. (10), xL(k) = lead_x + k T lead_v. So the set of modes each step allows is data.
   (A step with no allowed mode makes the MIQP infeasible: |x - xL| too large for c.)
2. The y-part of a mode is three soft rows (22a-c), the selected one with bound gamma_sel
   and the other two relaxed by c. Per step and for EVERY y, the slack cost of a mode
   selecting gamma1 (modes 1 and 3, identical costs) is <= that of mode 2 when gamma1 <=
   gamma2: with a = gamma1 - y, b = gamma2 - y and phi(t) = max(t, 0)^2 (convex), mode 1
   costs phi(a) + phi(b - c) + phi(a - c) and mode 2 phi(b) + phi(a - c) + phi(a - c);
   {b, a - c} majorises {a, b - c} (same sum, b >= max(a, b - c)), so by convexity
   phi(b) + phi(a - c) >= phi(a) + phi(b - c). Nothing else in the problem depends on the
   binaries, so the pointwise-cheapest allowed mode per step gives the optimal cost for
   every input sequence, hence the MIQP optimum. (For gamma1 > gamma2 mode 2 is cheaper.)
3. The QP of that pattern, with all three rows of (22) per step, is solved by DAQP.

tests/test_mpc_mixed_integer.py checks this against exhaustive enumeration of all 3^N
patterns and against bonmin on the full MIQP.
"""

from __future__ import annotations

import numpy as np

from controllers.mpc.ocp import KeepOut, KeepOutMpc, Lead, Plan, profile_arrays
from controllers.mpc.settings import MixedIntegerSettings


def allowed_modes(xk: np.ndarray, xLk: np.ndarray, x_s: float, c: float) -> np.ndarray:
    """(3, N) booleans: mode i+1 (f_{i+1} = 0, the others 1) satisfies eq. (20) at step k."""
    phi1 = xLk - x_s
    phi2 = xLk + x_s
    out = np.empty((3, xk.size), dtype=bool)
    for i in range(3):
        f = np.ones(3)
        f[i] = 0.0
        out[i] = ((phi1 - xk + c * f[0] >= 0.0) & (xk - phi1 + c * f[1] >= 0.0)
                  & (xk - phi2 + c * f[2] >= 0.0))
    return out


def choose_modes(allowed: np.ndarray, gamma1: float, gamma2: float) -> np.ndarray:
    """Optimal mode (1, 2, 3) per step, 0 where none is allowed (see the module docstring)."""
    low = np.where(allowed[0], 1, np.where(allowed[2], 3, 0))
    high = np.where(allowed[1], 2, 0)
    if gamma1 <= gamma2:
        return np.where(low > 0, low, high)
    return np.where(high > 0, high, low)


def mode_bounds(modes: np.ndarray, gamma1: float, gamma2: float, c: float) -> list[np.ndarray]:
    """Lower bounds on y of rows (22a), (22b), (22c) for the chosen modes."""
    return [np.where(modes == 1, gamma1, gamma1 - c),
            np.where(modes == 2, gamma2, gamma2 - c),
            np.where(modes == 3, gamma1, gamma1 - c)]


class MixedIntegerMpc(KeepOutMpc):
    """``mpc-mixed-integer``: the big-M MIQP, optimal by the reduction above."""

    n_extra = 3
    settings: MixedIntegerSettings

    def keep_out_bounds(self, t: float, xk: np.ndarray, lead: Lead) -> KeepOut:
        s = self.settings
        xLk = lead.x_at(self.model.k * s.T)
        gamma1, gamma2 = s.gamma1_value, lead.y + s.y_s
        modes = choose_modes(allowed_modes(xk, xLk, self.x_s, s.big_m), gamma1, gamma2)
        if np.any(modes == 0):
            return KeepOut([], Plan(np.zeros(s.N), "infeasible", False, scalars={
                "infeasible_steps": float(np.count_nonzero(modes == 0))}), modes)
        return KeepOut(mode_bounds(modes, gamma1, gamma2, s.big_m), modes=modes)

    def keep_out_arrays(self, t: float, xk: np.ndarray, lead: Lead,
                        keep_out: KeepOut) -> dict[str, np.ndarray]:
        """The region the binaries forbid at the call time (map frame): y below gamma2
        for phi1 <= x < phi2 (y below gamma1 is forbidden everywhere); and the selected
        bound at each predicted x (path frame); and the chosen modes."""
        s = self.settings
        gamma1, gamma2 = s.gamma1_value, lead.y + s.y_s
        lo, hi = min(gamma1, gamma2), max(gamma1, gamma2)
        p1, p2 = lead.x - self.x_s, lead.x + self.x_s
        poly = np.array([[p1, lo], [p1, hi], [p2, hi], [p2, lo], [p1, lo]])
        selected = np.where(keep_out.modes == 2, gamma2, gamma1)
        return {"keep_out": poly, "keep_out_bound": profile_arrays(xk, selected),
                "modes": keep_out.modes.astype(float)}
