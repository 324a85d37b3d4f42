"""Safety distances shared by the controllers, the reference blocks and the metrics."""

from __future__ import annotations

from testbench.core.errors import ScenarioError


def greibe_distance(v_mps: float, friction: float) -> float:
    """Greibe's braking distance x_s = v^2 / (250 f), with v in km/h (paper eq. 1).

    The formula takes km/h: at 30 m/s and f = 0.8 it gives 108^2 / 200 = 58.3 m (in m/s
    it would give 4.5 m, shorter than a car).
    """
    if not (friction > 0.0):
        raise ScenarioError(f"friction = {friction}: must be > 0 (0.8 dry asphalt, 0.1 ice)")
    v_kmh = 3.6 * float(v_mps)
    return v_kmh * v_kmh / (250.0 * float(friction))
