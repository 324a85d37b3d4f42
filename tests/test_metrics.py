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


# --- summarize() on a synthetic trace whose every figure is computed by hand -------------------

Y = [2.5, 3.5, 4.5, 5.5, 6.5, 7.2, 7.26, 7.7, 7.9, 7.6, 7.5, 7.5, 7.5, 7.5, 7.5, 7.5, 7.5, 7.5,
     7.5, 7.5, 4.0]
"""y every 0.1 s: 7.2 is outside 5 % of a lane (0.25 m) of 7.5, 7.26 inside; the last row is
back in the right lane."""


def _synthetic_summary(lead_dx: np.ndarray, length: float = 6.0, width: float = 2.0):
    from testbench.assembly.metrics import summarize
    from testbench.core.observers import Geometry

    t = np.round(np.arange(len(Y)) * 0.1, 12)
    x = 30.0 * t
    delta = np.zeros(len(Y))
    delta[[4, 12]] = [0.3, -0.35]
    signals = {"time": t, "x": x, "y": np.array(Y), "theta": np.zeros(len(Y)), "delta": delta,
               "lead_x": x + lead_dx, "lead_y": np.full(len(Y), 2.5)}
    return summarize(signals, scenario="s", controller="c", plant="p", passing_y=7.5,
                     lane_width=5.0, geometry=Geometry(5.0, 2, length, width), wall_times=[],
                     overruns=0, statuses=[], fallbacks=0, failure=None)


def test_summary_figures_of_a_synthetic_trace():
    lead_dx = np.full(len(Y), 50.0)
    lead_dx[0] = 7.0  # nose to tail, same lane: 7 m between centres less a 6 m car
    lead_dx[10] = 0.0  # side by side: 5 m between centres less a 2 m wide car
    s = _synthetic_summary(lead_dx)
    assert s.lane_change_time == pytest.approx(0.6, abs=1e-12)  # y = 7.26, not 7.2 at 0.5 s
    assert s.overshoot == pytest.approx(0.4, abs=1e-12)  # 7.9 - 7.5
    # rows 3 (5.5 m) to 19 are beyond the lane boundary y = 5, each for 0.1 s
    assert s.time_in_left_lane == pytest.approx(17 * 0.1, abs=1e-12)
    assert s.min_clearance == pytest.approx(1.0, abs=1e-12) and s.collision is False
    assert s.max_abs_delta == 0.35 and s.final_y == 4.0 and s.max_abs_theta == 0.0
    assert s.simulated_time == pytest.approx(2.0) and s.completed
    side_by_side = lead_dx.copy()
    side_by_side[0] = 50.0
    assert _synthetic_summary(side_by_side).min_clearance == pytest.approx(3.0, abs=1e-12)


def test_summary_sees_an_overlap_of_cars_of_another_size_as_a_collision():
    lead_dx = np.full(len(Y), 50.0)
    lead_dx[1] = 5.0  # y = 3.5 against 2.5: a 2 m wide car overlaps by 1 m, 6 m long by 1 m
    s = _synthetic_summary(lead_dx)
    assert s.collision is True and s.min_clearance == 0.0
    lead_dx[1] = 6.5  # 0.5 m between nose and tail (the cars overlap sideways)
    assert _synthetic_summary(lead_dx).min_clearance == pytest.approx(0.5, abs=1e-12)
    assert _synthetic_summary(lead_dx, length=4.0).min_clearance == pytest.approx(2.5, abs=1e-12)


def test_a_trace_that_never_reaches_the_passing_lane_has_no_lane_change_time():
    from testbench.assembly.metrics import summarize
    from testbench.core.observers import Geometry

    t = np.arange(3) * 0.1
    y = np.array([2.5, 7.0, 7.2])  # 0.3 m short of 7.5: outside 0.25 m
    s = summarize({"time": t, "x": t, "y": y, "theta": 0 * t, "delta": 0 * t}, scenario="s",
                  controller="c", plant="p", passing_y=7.5, lane_width=5.0,
                  geometry=Geometry(), wall_times=[], overruns=0, statuses=[], fallbacks=0,
                  failure=None)
    assert s.lane_change_time is None and s.overshoot == 0.0 and s.min_clearance is None
    assert s.time_in_left_lane == pytest.approx(0.1)  # row 1 (7.0 > 5), until row 2
