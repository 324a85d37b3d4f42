"""The requirements' signed clearance (``requirement_signals.signed_clearance``): the
distance of the two cars' rectangles where they are apart, minus the overlap's depth where
they overlap, from the cars' poses in elementwise numpy.

Three truths: pairs worked out by hand from the rectangles' edges and corners; the formula
it replaced (corners of every row, 32 corner-to-edge distances, the overlap projected on
the four edge normals, written out below) on the golden traces, where both must agree to
the rounding of the coordinates and in sign at every row; and the summary's
``rectangle_clearance`` on random poses (apart: equal; overlapping: exactly where it is 0).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from testbench.assembly.clearance import min_car_clearance
from testbench.assembly.metrics import rectangle_clearance, rectangle_corners
from testbench.assembly.requirement_signals import signed_clearance
from testbench.config.scenario import load_scenario

EPS = np.finfo(float).eps
GOLDEN = Path(__file__).resolve().parent / "golden" / "traces.npz"


def golden_cars() -> dict[str, tuple[np.ndarray, ...]]:
    """Every golden run with a lead car: x, y, theta, lead_x, lead_y, and the overtake
    scenario's car (the golden cases' own)."""
    vehicle = load_scenario("overtake").vehicle
    with np.load(GOLDEN) as data:
        names = sorted(k.split("|")[0] for k in data.files if k.endswith("|signal/lead_x"))
        return {name: (*(data[f"{name}|signal/{s}"] for s in ("x", "y", "theta", "lead_x",
                                                              "lead_y")),
                       vehicle.length, vehicle.width) for name in names}


def clearance(x, y, theta=0.0, other_x=0.0, other_y=0.0, other_theta=None,
              length=4.0, width=2.0) -> float:
    """One row: a car of 4 x 2 m at (x, y, theta) against one at (other_x, other_y)."""
    row = [np.array([float(v)]) for v in (x, y, theta, other_x, other_y)]
    heading = None if other_theta is None else np.array([float(other_theta)])
    return float(signed_clearance(*row, heading, length, width)[0])


# --- by hand: a 4 x 2 m car at the origin (x in [-2, 2], y in [-1, 1]) ----------------------

def test_cars_in_line_are_the_gap_between_their_ends_apart():
    assert clearance(5.0, 0.0) == pytest.approx(1.0)  # ends at x = 2 and x = 3
    assert clearance(-5.0, 0.0) == pytest.approx(1.0)
    assert clearance(0.0, 3.5) == pytest.approx(1.5)  # side by side: y = 1 and y = 2.5
    assert clearance(4.0, 0.0) == 0.0  # touching end to end: no gap, no depth


def test_cars_off_both_axes_are_their_nearest_corners_apart():
    # the corners (2, 1) and (4, 3): sqrt(2^2 + 2^2)
    assert clearance(6.0, 4.0) == pytest.approx(2.0 * math.sqrt(2.0))
    assert clearance(-6.0, -4.0) == pytest.approx(2.0 * math.sqrt(2.0))


def test_a_turned_car_is_its_outermost_corner_from_the_others_end():
    # turned by 0.3 rad, the corner (2, -1) is at x = 2 cos 0.3 + sin 0.3 (y = 2 sin 0.3 -
    # cos 0.3 = -0.36, within the other car's width): to the other's rear end at x = 10 - 2
    assert clearance(0.0, 0.0, 0.3, 10.0, 0.0) == pytest.approx(
        8.0 - 2.0 * math.cos(0.3) - math.sin(0.3))
    # the other car turned by 45 degrees at x = 6: its corner (-2, 1) turned is at
    # x = 6 - 3 / sqrt(2), y = -1 / sqrt(2) (within this car's width): to this car's end x = 2
    assert clearance(0.0, 0.0, 0.0, 6.0, 0.0, math.pi / 4) == pytest.approx(
        4.0 - 3.0 / math.sqrt(2.0))
    # the same from the turned car's side (its heading as this car's)
    assert clearance(6.0, 0.0, math.pi / 4, 0.0, 0.0) == pytest.approx(4.0 - 3.0 / math.sqrt(2.0))


def test_overlapping_cars_are_minus_their_shallower_overlap():
    assert clearance(3.7, 0.0) == pytest.approx(-0.3)  # 0.3 m into each other lengthwise
    assert clearance(0.5, 1.5) == pytest.approx(-0.5)  # 3.5 m lengthwise, 0.5 m across
    # turned across at y = 2: y from 0 to 4 is 1 m into y from -1 to 1 (2 m in x)
    assert clearance(0.0, 2.0, math.pi / 2) == pytest.approx(-1.0)
    assert clearance(0.0, 2.0, 0.0, 0.0, 0.0, math.pi / 2) == pytest.approx(-1.0)


def test_a_cross_with_no_corner_inside_the_other_is_an_overlap():
    # x in [-1, 1], y in [-2, 2] against x in [-2, 2], y in [-1, 1]: no corner of either is
    # inside the other, yet they overlap 2 m on both axes
    assert clearance(0.0, 0.0, math.pi / 2) == pytest.approx(-2.0)


def test_a_row_without_a_position_is_no_number_and_a_huge_gap_is_no_overflow():
    assert math.isnan(clearance(float("nan"), 0.0))
    assert clearance(1e300, 0.0) == pytest.approx(1e300)
    assert clearance(0.0, 0.0, 0.0, 0.0, -1e300) == pytest.approx(1e300)


# --- the formula it replaced, written out -----------------------------------------------------

def corner_signed_clearance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rectangles a[i], b[i] as (n, 4, 2) corners: the least of the 32 distances of a corner
    of one to an edge of the other; where the projections on all four edge normals
    overlap, minus the least overlap."""
    def corner_to_edges(p, q):
        start, end = q[:, None, :, :], np.roll(q, -1, axis=1)[:, None, :, :]
        edge, d = end - start, p[:, :, None, :] - start
        along = np.clip(np.sum(d * edge, -1) / np.sum(edge * edge, -1), 0.0, 1.0)
        return np.linalg.norm(d - along[..., None] * edge, axis=-1).min(axis=(1, 2))

    distance = np.minimum(corner_to_edges(a, b), corner_to_edges(b, a))
    depth = np.full(len(a), np.inf)
    for poly in (a, b):
        for i in range(2):
            edge = poly[:, i + 1] - poly[:, i]
            normal = np.stack([-edge[:, 1], edge[:, 0]], -1)
            normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
            pa, pb = np.einsum("nkd,nd->nk", a, normal), np.einsum("nkd,nd->nk", b, normal)
            depth = np.minimum(depth, np.minimum(pa.max(1), pb.max(1))
                               - np.maximum(pa.min(1), pb.min(1)))
    return np.where(depth > 0.0, -depth, distance)


def rounding(*columns: np.ndarray, length: float, width: float) -> float:
    """What rounding the corners may move a distance by: a few units in the last place of
    the largest coordinate (each corner is a sum of 3 rounded terms, each distance a few
    more operations on two of them)."""
    return 8 * EPS * (max(float(np.max(np.abs(c))) for c in columns) + length + width)


def test_on_the_golden_runs_it_is_the_corner_formula_to_the_rounding_of_the_coordinates():
    cases = golden_cars()
    assert len(cases) >= 20  # the overtake under every controller, and the ones that collide
    collided = 0
    for name, (x, y, theta, lead_x, lead_y, length, width) in cases.items():
        fast = signed_clearance(x, y, theta, lead_x, lead_y, None, length, width)
        slow = corner_signed_clearance(
            rectangle_corners(x, y, theta, length, width),
            rectangle_corners(lead_x, lead_y, np.zeros_like(lead_x), length, width))
        assert np.array_equal(fast < 0, slow < 0), name
        np.testing.assert_allclose(fast, slow, rtol=0, atol=rounding(
            x, y, lead_x, lead_y, length=length, width=width), err_msg=name)
        collided += bool((fast < 0).any())
        # the robustness of "always (clearance > 0)" of a run that kept apart: the
        # summary's exact minimum clearance
        if not (fast < 0).any():
            assert fast.min() == pytest.approx(
                min_car_clearance(x, y, theta, lead_x, lead_y, length, width),
                abs=rounding(x, y, lead_x, lead_y, length=length, width=width)), name
    assert 0 < collided < len(cases)  # both kinds of run were compared


@pytest.mark.parametrize("length, width", [(4.7, 1.8), (1.8, 4.7)])  # a wider one too
def test_on_random_poses_apart_it_is_the_summarys_clearance_and_negative_where_they_overlap(
        length, width):
    rng = np.random.default_rng(1)
    n = 20000
    x, y, theta = rng.uniform(-6, 6, n), rng.uniform(-3, 3, n), rng.uniform(-4, 4, n)
    ox, oy, other = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(-4, 4, n)
    signed = signed_clearance(x, y, theta, ox, oy, other, length, width)
    a = rectangle_corners(x, y, theta, length, width)
    b = rectangle_corners(ox, oy, other, length, width)
    summary = rectangle_clearance(a, b)
    np.testing.assert_allclose(np.maximum(signed, 0.0), summary, rtol=0, atol=1e-13)
    assert np.array_equal(signed < 0, summary == 0.0) and 0.1 * n < (signed < 0).sum() < 0.9 * n
    # where they overlap, the depth is the corner formula's
    inside = signed < 0
    slow = corner_signed_clearance(a[inside], b[inside])
    np.testing.assert_allclose(signed[inside], slow, rtol=0, atol=1e-13)


def test_a_straight_other_car_is_the_same_as_one_turned_by_zero():
    rng = np.random.default_rng(2)
    x, y, theta = rng.uniform(-6, 6, 2000), rng.uniform(-3, 3, 2000), rng.uniform(-1, 1, 2000)
    ox, oy = rng.uniform(-1, 1, 2000), rng.uniform(-1, 1, 2000)
    np.testing.assert_array_equal(
        signed_clearance(x, y, theta, ox, oy, None, 4.7, 1.8),
        signed_clearance(x, y, theta, ox, oy, np.zeros(2000), 4.7, 1.8))
