"""The prediction model of every MPC formulation: eq. (10) condensed over the horizon, and
eq. (2) integrated exactly to show in a recording how far the linear model is from it."""

from __future__ import annotations

import math

import numpy as np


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


