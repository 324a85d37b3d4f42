"""The clearance between the two cars: the shortest distance between their rectangles.

Cars are rectangles (length x width) centred on their (x, y) and turned by their heading;
the ego car by theta, the lead car drives straight. Clearance is the shortest distance
between the two rectangles, zero when they overlap (a collision). The summary's minimum
over a run (``min_car_clearance``) computes the exact distance only at the rows that can
hold it, bit for bit the minimum over every row.
"""

from __future__ import annotations

import numpy as np


def rectangle_corners(x: np.ndarray, y: np.ndarray, heading: np.ndarray,
                      length: float, width: float) -> np.ndarray:
    """Corners of centred, turned rectangles: shape (n, 4, 2), counter-clockwise."""
    return _corners(x, y, np.cos(heading), np.sin(heading), length, width)


def _corners(x: np.ndarray, y: np.ndarray, cos: np.ndarray, sin: np.ndarray,
             length: float, width: float) -> np.ndarray:
    """``rectangle_corners`` from the heading's cosine and sine, computed by the caller."""
    local = 0.5 * np.array([[length, width], [-length, width], [-length, -width], [length, -width]])
    c, s = cos[:, None], sin[:, None]
    cx = x[:, None] + c * local[:, 0] - s * local[:, 1]
    cy = y[:, None] + s * local[:, 0] + c * local[:, 1]
    return np.stack([cx, cy], axis=-1)


@np.errstate(invalid="ignore", over="ignore")
def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def _overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Separating-axis test for pairs of convex quadrilaterals, (n, 4, 2) each."""
    overlapping = np.ones(a.shape[0], dtype=bool)
    for poly in (a, b):
        for i in range(2):  # a rectangle has two edge directions
            edge = poly[:, i + 1] - poly[:, i]
            axis = np.stack([-edge[:, 1], edge[:, 0]], axis=-1)
            pa = np.einsum("nkd,nd->nk", a, axis)
            pb = np.einsum("nkd,nd->nk", b, axis)
            separated = (pa.max(1) < pb.min(1)) | (pb.max(1) < pa.min(1))
            overlapping &= ~separated
    return overlapping


def rectangle_clearance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shortest distance between rectangles a[i] and b[i]; 0 where they overlap.

    The smallest of the 32 distances of a corner of one to an edge of the other, all in
    one broadcast call (the same operations, row by row, as one call per pair)."""
    points = np.stack([a, b], axis=1)[:, :, :, None, :]  # (n, 2, 4 corners, 1, 2)
    edges = np.stack([b, a], axis=1)  # the other rectangle's: edge k runs k -> k + 1
    start, end = edges[:, :, None, :, :], np.roll(edges, -1, axis=2)[:, :, None, :, :]
    clearance = _point_segment_distance(points, start, end).min(axis=(1, 2, 3))
    return np.where(_overlap(a, b), 0.0, clearance)


def _length(d: np.ndarray) -> np.ndarray:
    return np.hypot(d[:, 0], d[:, 1])


def min_rectangle_clearance(a: np.ndarray, b: np.ndarray) -> float:
    """The smallest clearance over all pairs, computing the exact value only where needed.

    The distance of the centres bounds the clearance from above, and that distance less
    both half-diagonals bounds it from below; only pairs whose lower bound is below the
    smallest upper bound can hold the minimum.
    """
    centre_a, centre_b = a.mean(axis=1), b.mean(axis=1)
    upper = _length(centre_a - centre_b)  # hypot: no overflow for cars 1e300 m apart
    reach = _length(a[:, 0] - centre_a) + _length(b[:, 0] - centre_b)
    # "not >" keeps NaN rows (cars at the float limit) among the candidates
    candidates = np.flatnonzero(~(upper - reach > np.nanmin(upper, initial=np.inf)))
    if len(candidates) == 0:
        return float("nan")
    return float(rectangle_clearance(a[candidates], b[candidates]).min())


def min_car_clearance(x: np.ndarray, y: np.ndarray, theta: np.ndarray, lead_x: np.ndarray,
                      lead_y: np.ndarray, length: float, width: float) -> float:
    """The smallest clearance between the ego car (turned by theta) and the lead car
    (straight), row by row: bit for bit the minimum of ``rectangle_clearance`` over every
    row's corners, with the exact value computed only at the rows that can hold it.

    Every row's clearance is at least the distance of the cars' axis-aligned boxes (the
    ego car's half extents are l/2 |cos| + w/2 |sin| and l/2 |sin| + w/2 |cos|), which
    takes no corners. The exact clearance of the row with the closest boxes bounds the
    minimum from above; a row whose box distance exceeds that by more than ``margin``
    cannot hold it. Rounding: the computed box distance and the computed clearance are
    each within ~10 eps * scale of the true distance of the rounded corners (scale: the
    largest coordinate plus the car's size), so a margin of 1e-9 * scale (10^6 times
    that) prunes no row that could hold the minimum, ties included. NaN rows stay (as
    ``rectangle_clearance`` they count as an overlap); cars beyond 1e150 m (where squares
    overflow) are computed at every row.
    """
    if not len(x):
        return float("nan")
    # on the whole column, as rectangle_corners takes it: the same bits at every row
    cos, sin = np.cos(theta), np.sin(theta)
    half_l, half_w = 0.5 * length, 0.5 * width
    with np.errstate(invalid="ignore", over="ignore"):
        abs_cos, abs_sin = np.abs(cos), np.abs(sin)
        gap_x = np.abs(lead_x - x) - (half_l * abs_cos + half_w * abs_sin) - half_l
        gap_y = np.abs(lead_y - y) - (half_l * abs_sin + half_w * abs_cos) - half_w
        lower = np.hypot(np.maximum(gap_x, 0.0), np.maximum(gap_y, 0.0))
        scale = length + width + max(np.nanmax(np.abs(v), initial=0.0)
                                     for v in (x, y, lead_x, lead_y))
    closest = np.fmin.reduce(lower)  # NaN only if every row is NaN

    def exact(rows: np.ndarray | slice) -> np.ndarray:
        ego = _corners(x[rows], y[rows], cos[rows], sin[rows], length, width)
        lead = rectangle_corners(lead_x[rows], lead_y[rows], np.zeros_like(lead_x[rows]),
                                 length, width)
        return rectangle_clearance(ego, lead)

    if not scale < 1e150 or np.isnan(closest):
        return float(exact(slice(None)).min())
    upper = exact(np.flatnonzero(lower == closest)[:1])[0]
    margin = 1e-9 * scale
    # "not >" keeps NaN rows among the candidates
    return float(exact(np.flatnonzero(~(lower > upper + margin))).min())
