"""Geometry of the top-down map: road markings and car outlines, vectorised over ticks."""

from __future__ import annotations

import math

import numpy as np

from testbench.core.observers import Geometry

# Swedish motorway lane divider: 3 m of paint, 9 m gap (a 12 m period).
DASH_LENGTH = 3.0
DASH_PERIOD = 12.0
# The road is drawn in whole blocks of this length so that it is re-sent only rarely.
ROAD_BLOCK = 100.0
ROAD_BEHIND = 20.0
ROAD_AHEAD = 60.0


def road_span(x_min: float, x_max: float) -> tuple[float, float]:
    """The drawn stretch of road for cars seen between ``x_min`` and ``x_max``."""
    start = math.floor((x_min - ROAD_BEHIND) / ROAD_BLOCK) * ROAD_BLOCK
    end = math.ceil((x_max + ROAD_AHEAD) / ROAD_BLOCK) * ROAD_BLOCK
    return start, end


def road_edges(geometry: Geometry, start: float, end: float) -> tuple[np.ndarray, np.ndarray]:
    """Two solid lines, at y = 0 and at the far edge of the last lane."""
    top = geometry.n_lanes * geometry.lane_width
    points = np.array([[start, 0.0], [end, 0.0], [start, top], [end, top]])
    return points, np.array([2, 2])


MAX_DASHES = 20_000
"""Dashes per divider at most (240 km of road)."""


def lane_dashes(geometry: Geometry, start: float, end: float) -> tuple[np.ndarray, np.ndarray]:
    """Dashed dividers between lanes, on a fixed 12 m grid so that extending keeps them put.

    A road longer than ``MAX_DASHES`` dashes (far-apart cars) gets solid dividers instead:
    the recording stays small whatever the distances.
    """
    dividers = [k * geometry.lane_width for k in range(1, geometry.n_lanes)]
    if not dividers or not (math.isfinite(start) and math.isfinite(end)) or end <= start:
        return np.zeros((0, 2)), np.zeros(0, dtype=np.int32)
    if (end - start) / DASH_PERIOD > MAX_DASHES:
        points = np.array([[p, y] for y in dividers for p in (start, end)])
        return points, np.full(len(dividers), 2, dtype=np.int32)
    first = math.floor(start / DASH_PERIOD) * DASH_PERIOD
    x0 = np.arange(first, end, DASH_PERIOD)
    segs = []
    for y in dividers:
        seg = np.empty((len(x0), 2, 2))
        seg[:, 0, 0] = x0
        seg[:, 1, 0] = x0 + DASH_LENGTH
        seg[:, :, 1] = y
        segs.append(seg)
    points = np.concatenate(segs).reshape(-1, 2)
    return points, np.full(len(points) // 2, 2, dtype=np.int32)


def car_outlines(
    x: np.ndarray, y: np.ndarray, theta: np.ndarray | None, geometry: Geometry
) -> np.ndarray:
    """Closed rectangles (n, 5, 2) of cars centred at (x, y), heading ``theta`` (rad)."""
    half_l = 0.5 * geometry.car_length
    half_w = 0.5 * geometry.car_width
    local = np.array(
        [[half_l, half_w], [-half_l, half_w], [-half_l, -half_w], [half_l, -half_w], [half_l, half_w]]
    )
    out = np.empty((len(x), 5, 2))
    if theta is None:
        out[:, :, 0] = x[:, None] + local[None, :, 0]
        out[:, :, 1] = y[:, None] + local[None, :, 1]
        return out
    c = np.cos(theta)[:, None]
    s = np.sin(theta)[:, None]
    out[:, :, 0] = x[:, None] + c * local[None, :, 0] - s * local[None, :, 1]
    out[:, :, 1] = y[:, None] + s * local[None, :, 0] + c * local[None, :, 1]
    return out

