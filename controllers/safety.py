"""Safety distances shared by the controllers, the reference blocks and the metrics."""

from __future__ import annotations

from testbench.core.errors import ScenarioError

KMH, MPS = "km/h", "m/s"
EQ1_READINGS = (KMH, MPS)
"""The two readings of the speed in the paper's eq. (1), which prints no unit."""


def greibe_distance(v_mps: float, friction: float, reading: str = KMH) -> float:
    """Greibe's braking distance x_s = v^2 / (250 f) of the paper's eq. (1), for a speed given in m/s.

    ``reading`` is the unit eq. (1)'s v is taken in. Greibe's formula takes km/h (the default,
    this project's reading): at 30 m/s and f = 0.8 it gives 108^2 / 200 = 58.3 m. With v read in
    m/s (``reading="m/s"``) it gives 30^2 / 200 = 4.5 m, shorter than a car, but consistent with
    the paper's 50 m start gap being larger than x_s ("This distance xs will determine when the
    controller will commence the overtaking"); ``testbench reproduce`` runs Fig. 10 under both.
    """
    if not (friction > 0.0):
        raise ScenarioError(f"friction = {friction}: must be > 0 (0.8 dry asphalt, 0.1 ice)")
    if reading not in EQ1_READINGS:
        raise ScenarioError(f"eq. (1) reading = {reading!r}: use {KMH!r} (Greibe's, the default) "
                            f"or {MPS!r}")
    v = 3.6 * float(v_mps) if reading == KMH else float(v_mps)
    return v * v / (250.0 * float(friction))
