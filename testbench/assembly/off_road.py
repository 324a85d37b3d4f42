"""Whether the ego car left the road or lost control, and when: two lines of the summary.

*Left the road*: the ego car's rectangle (length x width, centred on (x, y), turned by
theta, as for the clearance) reaches beyond a road edge, y = 0 or y = lanes * lane_width.
A rectangle turned by theta reaches (length/2)|sin theta| + (width/2)|cos theta| to either
side of its centre in y, so it is off the road where y minus that reach is below 0, or y
plus it above the far edge.

*Lost control*: |theta| beyond pi/2 (the car turned across the road), or, for a plant that
reports its body slip angle ``beta`` and has a simplified Pacejka tyre (parameters B, C,
E, as the dynamic single-track model), |beta| beyond the slip angle at which that tyre's
force peaks: past it more slip gives less grip, so the slide feeds itself.

Both are checked at the trace's rows, as the collision is.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from testbench.fmi.protocol import fmu_info

PACEJKA = ("B", "C", "E")
"""The tyre parameters ``tyre_peak_slip`` reads: F = D sin(C atan(B a - E (B a - atan(B a))))."""

THETA_LIMIT = math.pi / 2
"""Beyond this |theta| (rad) the car points across the road: control is lost."""


@dataclass(frozen=True)
class Excursion:
    """When a run first went beyond a limit (None: never), and which limit it was."""

    time: float | None
    reason: str | None = None

    @property
    def happened(self) -> bool:
        return self.time is not None


def _first(t: np.ndarray, beyond: np.ndarray) -> float | None:
    rows = np.flatnonzero(beyond)
    return float(t[rows[0]]) if len(rows) else None


def lateral_reach(theta: np.ndarray, length: float, width: float) -> np.ndarray:
    """How far (m) a centred rectangle turned by theta reaches from its centre in y."""
    return 0.5 * length * np.abs(np.sin(theta)) + 0.5 * width * np.abs(np.cos(theta))


def left_road(t: np.ndarray, y: np.ndarray, theta: np.ndarray, road_width: float,
              length: float, width: float) -> Excursion:
    """The first row at which the turned rectangle reaches below y = 0 or above
    y = ``road_width`` (lanes * lane_width)."""
    with np.errstate(invalid="ignore", over="ignore"):  # NaN rows (a failed plant) do not count
        reach = lateral_reach(theta, length, width)
        below, above = y - reach < 0.0, y + reach > road_width
    first_below, first_above = _first(t, below), _first(t, above)
    if first_below is None and first_above is None:
        return Excursion(None)
    if first_above is None or (first_below is not None and first_below <= first_above):
        return Excursion(first_below, "beyond y = 0")
    return Excursion(first_above, f"beyond y = {road_width:g}")


def lost_control(t: np.ndarray, theta: np.ndarray, beta: np.ndarray | None,
                 peak_slip: float | None) -> Excursion:
    """The first row with |theta| > pi/2, or |beta| > ``peak_slip`` (when both are known),
    and which of the two it was."""
    with np.errstate(invalid="ignore"):
        candidates = [(_first(t, np.abs(theta) > THETA_LIMIT), "|theta| > pi/2")]
        if beta is not None and peak_slip is not None:
            candidates.append((_first(t, np.abs(beta) > peak_slip),
                               f"|beta| > tyre peak slip {peak_slip:.4g} rad"))
    found = [(time, reason) for time, reason in candidates if time is not None]
    if not found:
        return Excursion(None)
    return Excursion(*min(found, key=lambda pair: pair[0]))


def pacejka_peak_slip(b: float, c: float, e: float) -> float | None:
    """The slip angle (rad, in (0, pi/2]) where F = D sin(C atan(phi)), phi = B a -
    E (B a - atan(B a)), first peaks; None if it has no peak there.

    The sine peaks where C atan(phi) = pi/2, i.e. phi = tan(pi / (2 C)): reachable only
    for C > 1 (with C <= 1 the force rises towards D without a peak). For E < 1 phi grows
    with a, so the root is unique; it is bracketed on a grid and bisected to rounding.
    """
    if not (b > 0.0 and c > 1.0 and math.isfinite(e)):
        return None
    target = math.tan(math.pi / (2.0 * c))

    def excess(a: float) -> float:
        ba = b * a
        return ba - e * (ba - math.atan(ba)) - target

    grid = np.linspace(0.0, math.pi / 2, 2001)
    lo = 0.0
    for hi in grid[1:]:
        if excess(hi) >= 0.0:
            break
        lo = hi
    else:
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if excess(mid) < 0.0 else (lo, mid)
    return float(hi)


def tyre_parameters(plant: object, given: Mapping[str, float]) -> dict[str, float]:
    """B, C, E of the plant as it ran ({} when it lacks one of them).

    An FMU plant: its model description's start values, overridden by the parameters it
    was given (``given``). A Python plant (inside a steering actuator, which holds it as
    ``plant``): its own ``parameters`` mapping (the twin's include what it was given),
    else ``given``.
    """
    values: dict[str, float] = {}
    info = fmu_info(plant)
    if info is not None:
        for variable in info.description.modelVariables:
            if variable.name in PACEJKA and variable.start is not None:
                try:
                    values[variable.name] = float(variable.start)
                except ValueError:
                    pass
    else:
        while not isinstance(getattr(plant, "parameters", None), Mapping) and hasattr(plant,
                                                                                     "plant"):
            plant = plant.plant
        own = getattr(plant, "parameters", None)
        if isinstance(own, Mapping):
            values.update({k: v for k, v in own.items() if k in PACEJKA})
    values.update({k: v for k, v in given.items() if k in PACEJKA})
    if not all(k in values for k in PACEJKA):
        return {}
    try:
        return {k: float(values[k]) for k in PACEJKA}
    except (TypeError, ValueError):
        return {}


def tyre_peak_slip(plant: object, given: Mapping[str, float]) -> float | None:
    """The peak slip angle (rad) of the plant's Pacejka tyre, None without one."""
    tyre = tyre_parameters(plant, given)
    return pacejka_peak_slip(tyre["B"], tyre["C"], tyre["E"]) if tyre else None
