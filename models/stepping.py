"""What every Python plant checks around a step, the same way as the C models do.

The communication step must be finite and positive; a plant with ``fail_at_time`` fails
from that time on (fault tests); a step is split into n = ceil(dt / h - 1e-9) equal RK4
substeps, at least one and at most ``MAX_SUBSTEPS`` (MODEL_MAX_SUBSTEPS in the C models).
"""

from __future__ import annotations

import math

from testbench.core.errors import RunError

MAX_SUBSTEPS = 10_000_000


def check_step(name: str, t: float, dt: float, fail_at_time: float) -> None:
    """Refuse a step that is not finite and positive, or one at or past ``fail_at_time``."""
    if not (dt > 0.0 and math.isfinite(dt) and math.isfinite(t)):
        raise RunError(f"{name}: step at t = {t:.6g} s: communication step {dt} must "
                       f"be finite and > 0")
    if fail_at_time >= 0.0 and t >= fail_at_time:
        raise RunError(f"{name}: step failed at t = {t:.6g} s: injected failure "
                       f"(fail_at_time={fail_at_time:g})")


def substeps(name: str, t: float, dt: float, h: float) -> int:
    """How many equal RK4 substeps of at most ``h`` make the step ``dt``."""
    n = math.ceil(dt / h - 1e-9)
    if n > MAX_SUBSTEPS:
        raise RunError(f"{name}: step at t = {t:.6g} s: step {dt:g} needs more than "
                       f"{MAX_SUBSTEPS} substeps of integration_step={h:g}")
    return max(n, 1)
