"""The measures that turn the paper's words into numbers.

Each claim of the reference study is judged by one of these, so each has one definition,
written once here and quoted in ``report.md`` (``DEFINITIONS``).
"""

from __future__ import annotations

import math

import numpy as np

DEFINITIONS = """\
- **lane time** t95: the first time y is within 5 % of a lane width (0.25 m) of the target
  lane centre; for a 5 m lane change this is the time to 95 % of the change (the testbench
  summary's `lane_change_time`). "Never" if it does not get there in the run.
- **half time** t50: the first time y has covered half of the lane change (2.5 m).
- **overshoot**: how far y goes beyond the target lane centre (m, >= 0).
- **excess variation** (the oscillation measure): the total variation of y, sum |y(k+1) - y(k)|
  on the 0.01 s grid, minus the variation of the monotone path through the manoeuvre's
  waypoints: y(0) -> y(end) for a lane change; y(0) -> gamma2 -> y(end) for an overtake, where
  gamma2 = lead_y + y_s = 7.0 m is the lowest y the keep-out allows beside the lead car (or the
  highest y reached, if the car never got up to gamma2). A monotone approach scores 0; every
  reversal counts twice its depth (m).
- **reversals**: how often dy/dt changes sign, counting a reversal only once y has come back
  by more than 1 cm from its last extreme (so numerical ripple does not count).
- **first peak**: the first local maximum of y beyond half of the way to the target lane
  (y = 5.0 m for the 2.5 -> 7.5 m manoeuvres): the first extreme after which y falls back by
  more than the 1 cm of the reversals. Its height is the **first overshoot** the paper's
  discussion speaks of ("a response with a significant overshoot"); "none" if y never turns
  back. A small hesitation early in the rise does not count, being below that level.
- **oscillation after the first peak**: the total variation of y from the first peak to the
  end, minus the monotone path from the peak to y(end). It separates "oscillatory behaviour"
  (sec. VI-B) from the first overshoot, which the excess variation mixes in: a car that peaks
  once and comes back monotonically scores 0, however high the peak. 0 without a peak.
- **commencement**: the first time y has left y(0) by more than 1 % of a lane width (0.05 m),
  i.e. the overtake has started; with it the **gap at commencement**, lead x - ego x then.
- **curve distance**: the largest |y_a(t) - y_b(t)| between two runs on their common 0.01 s grid (m).
- **compute time**: the sum of the controller block's wall times over all its calls in the run
  (`RunResult.blocks[<controller>].wall_times`), i.e. the solver work the paper's Table II
  reports; for Table II the best of the repeated runs (load from other processes only adds
  time). Two compute times within 10 % of each other count as equal (`TIE`).
- **clearance**: the shortest distance between the two cars' rectangles over the run (m);
  0 is a collision.
"""

LANE_TOLERANCE = 0.05
"""Share of a lane width within which a lane counts as reached (the summary's rule)."""

TIE = 0.10
"""Relative difference below which two compute times count as equal (timing noise)."""

REVERSAL_DEADBAND = 0.01
"""m: a change of direction counts once y has come back by this much."""

COMMENCE_TOLERANCE = 0.01
"""Share of a lane width y must leave y(0) by for a manoeuvre to have started."""


def first_time(t: np.ndarray, mask: np.ndarray) -> float | None:
    """The first time where ``mask`` holds, or None."""
    hits = np.flatnonzero(mask)
    return float(t[hits[0]]) if len(hits) else None


def lane_time(t: np.ndarray, y: np.ndarray, target: float, lane_width: float = 5.0) -> float | None:
    """First time |y - target| <= 5 % of a lane width."""
    return first_time(t, np.abs(y - target) <= LANE_TOLERANCE * lane_width)


def half_time(t: np.ndarray, y: np.ndarray, target: float) -> float | None:
    """First time y has covered half of the way from y(0) to ``target``."""
    y0 = y[0]
    if target >= y0:
        return first_time(t, y >= y0 + 0.5 * (target - y0))
    return first_time(t, y <= y0 + 0.5 * (target - y0))


def overshoot(y: np.ndarray, target: float, upward: bool = True) -> float:
    """How far y went beyond ``target`` in the direction of travel (m, >= 0)."""
    beyond = (y - target) if upward else (target - y)
    return float(max(0.0, np.max(beyond)))


def total_variation(y: np.ndarray) -> float:
    return float(np.sum(np.abs(np.diff(y))))


def excess_variation(y: np.ndarray, waypoints: list[float] | None = None) -> float:
    """Total variation of y beyond the monotone path y(0) -> waypoints -> y(end) (m)."""
    path = [float(y[0]), *(waypoints or []), float(y[-1])]
    return total_variation(y) - float(np.sum(np.abs(np.diff(path))))


def reversals(y: np.ndarray, deadband: float = REVERSAL_DEADBAND) -> int:
    """Changes of direction of y, each counted once y retraces more than ``deadband``."""
    count = 0
    direction = 0  # +1 rising, -1 falling, 0 not yet moved by more than the deadband
    start = extreme = float(y[0])
    for value in map(float, y[1:]):
        if direction == 0:
            if abs(value - start) > deadband:
                direction = 1 if value > start else -1
                extreme = value
        elif (value - extreme) * direction > 0:
            extreme = value
        elif abs(value - extreme) > deadband:
            count += 1
            direction = -direction
            extreme = value
    return count


def first_peak(y: np.ndarray, level: float, deadband: float = REVERSAL_DEADBAND) -> int | None:
    """Index of the first local maximum of y above ``level`` that y falls back from by more
    than ``deadband``; None if there is none (y never gets above ``level``, or never turns back)."""
    peak: int | None = None
    for k, value in enumerate(map(float, y)):
        if peak is None:
            if value > level:
                peak = k
        elif value > y[peak]:
            peak = k
        elif y[peak] - value > deadband:
            return peak
    return None


def after_peak_oscillation(y: np.ndarray, peak: int | None) -> float:
    """Total variation of y from index ``peak`` to the end beyond the monotone path y(peak) ->
    y(end) (m); 0 without a peak."""
    if peak is None:
        return 0.0
    tail = y[peak:]
    return total_variation(tail) - abs(float(tail[-1]) - float(tail[0]))


def commencement(y: np.ndarray, lane_width: float = 5.0) -> int | None:
    """Index of the first sample where y has left y(0) by more than 1 % of a lane width."""
    moved = np.flatnonzero(np.abs(y - y[0]) > COMMENCE_TOLERANCE * lane_width)
    return int(moved[0]) if len(moved) else None


def curve_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Largest |a - b| over the common length (m)."""
    n = min(len(a), len(b))
    return float(np.max(np.abs(a[:n] - b[:n]))) if n else math.nan


def fmt_time(value: float | None) -> str:
    return "never" if value is None else f"{value:.2f} s"
