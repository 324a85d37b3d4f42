"""Safety distances shared by the controllers, the reference blocks and the metrics."""

from __future__ import annotations


def greibe_distance(v_mps: float, friction: float) -> float:
    """Greibe's braking distance x_s = v^2 / (250 f), with v in km/h (paper eq. 1).

    The formula takes km/h: at 30 m/s and f = 0.8 it gives 108^2 / 200 = 58.3 m.
    """
    v_kmh = 3.6 * v_mps
    return v_kmh * v_kmh / (250.0 * friction)
