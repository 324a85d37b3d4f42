"""Clearance and collision between the cars' rectangles: the geometry behind the summary."""

import math

import numpy as np
import pytest

from controllers.safety import KMH, MPS, greibe_distance
from testbench.assembly.metrics import rectangle_clearance, rectangle_corners
from testbench.core.errors import ScenarioError


def _rect(x, y, heading=0.0):
    return rectangle_corners(np.array([x]), np.array([y]), np.array([heading]), 4.7, 1.8)


def test_clearance_side_by_side_and_nose_to_tail():
    lead = _rect(0.0, 2.5)
    # side by side, one lane apart: 5 m between centres minus the width
    assert math.isclose(rectangle_clearance(_rect(0.0, 7.5), lead)[0], 5.0 - 1.8)
    # nose to tail in the same lane
    assert math.isclose(rectangle_clearance(_rect(-10.0, 2.5), lead)[0], 10.0 - 4.7)
    # diagonal: corner to corner
    d = rectangle_clearance(_rect(10.0, 7.5), lead)[0]
    assert math.isclose(d, math.hypot(10.0 - 4.7, 5.0 - 1.8))


def test_overlap_is_a_collision_with_zero_clearance():
    assert rectangle_clearance(_rect(3.0, 3.0), _rect(0.0, 2.5))[0] == 0.0
    # a turned car whose corner reaches into the other car, centres 2.1 m apart sideways
    turned = _rect(0.0, 2.5 + 2.1, heading=math.radians(30))
    straight = _rect(0.0, 2.5 + 2.1)
    assert rectangle_clearance(straight, _rect(0.0, 2.5))[0] > 0.0
    assert rectangle_clearance(turned, _rect(0.0, 2.5))[0] == 0.0


def test_clearances_of_many_pairs_at_once_are_each_pairs_own():
    """The summary computes all candidate rows in one broadcast: each row's clearance must
    be its own pair's hand-computed distance, not mixed up with another row's."""
    x = np.array([0.0, -10.0, 10.0, 0.0, 3.0])
    y = np.array([7.5, 2.5, 7.5, 2.5 + 2.35 + 0.9 + 1.0, 3.0])
    heading = np.array([0.0, 0.0, 0.0, math.pi / 2, 0.0])  # row 3 stands across the road
    ego = rectangle_corners(x, y, heading, 4.7, 1.8)
    lead = rectangle_corners(np.zeros(5), np.full(5, 2.5), np.zeros(5), 4.7, 1.8)
    expected = [5.0 - 1.8, 10.0 - 4.7, math.hypot(10.0 - 4.7, 5.0 - 1.8), 1.0, 0.0]
    np.testing.assert_allclose(rectangle_clearance(ego, lead), expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(rectangle_clearance(lead, ego), expected, rtol=0, atol=1e-12)


def test_greibe_distance_takes_kmh():
    assert math.isclose(greibe_distance(30.0, 0.8), 108.0**2 / 200.0)
    assert math.isclose(greibe_distance(30.0, 0.1), 8 * greibe_distance(30.0, 0.8))


def test_pruned_minimum_equals_the_full_minimum():
    from testbench.assembly.metrics import min_rectangle_clearance

    rng = np.random.default_rng(1)
    n = 500
    ego = rectangle_corners(rng.uniform(-30, 30, n), rng.uniform(0, 10, n),
                            rng.uniform(-0.5, 0.5, n), 4.7, 1.8)
    lead = rectangle_corners(np.zeros(n), np.full(n, 2.5), np.zeros(n), 4.7, 1.8)
    assert min_rectangle_clearance(ego, lead) == rectangle_clearance(ego, lead).min()
    far = rectangle_corners(np.linspace(20, 60, n), np.full(n, 7.5), np.zeros(n), 4.7, 1.8)
    assert min_rectangle_clearance(far, lead) == rectangle_clearance(far, lead).min()


def test_greibe_distance_reads_v_in_kmh_or_in_mps():
    assert math.isclose(greibe_distance(30.0, 0.8, reading=KMH), 108.0**2 / 200.0)
    assert math.isclose(greibe_distance(30.0, 0.8, reading=MPS), 30.0**2 / 200.0)  # 4.5 m
    assert math.isclose(greibe_distance(30.0, 0.8, MPS) * 3.6**2, greibe_distance(30.0, 0.8))
    with pytest.raises(ScenarioError, match=r"reading = 'mph': use 'km/h'"):
        greibe_distance(30.0, 0.8, reading="mph")
