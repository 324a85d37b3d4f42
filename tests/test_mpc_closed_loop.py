"""Closed-loop behaviour of the MPC family through testbench.run (paper Figs. 8-10).

The overtake is the 12 s scenario of Fig. 10 (v = 30, vL = 20, gap 50 m, q = 1, N = 15,
T = 0.3, eq. (25) limits); the lane change the Fig. 8/9 settings (N = 10, T = 0.1, only
the wheel-angle limit).
"""

import numpy as np
import pytest

import testbench

OVERTAKERS = ("mpc-elliptical", "mpc-mixed-integer", "mpc-straight", "mpc-sloped")


@pytest.fixture(scope="module")
def overtakes():
    return {name: testbench.run(controller=name, scenario="overtake", record=False)
            for name in OVERTAKERS}


@pytest.mark.parametrize("name", OVERTAKERS)
def test_overtakes_without_collision_and_returns(overtakes, name):
    r = overtakes[name]
    assert r.ok, r.failure
    sm = r.summary
    assert not sm.collision
    assert sm.min_clearance > 0.5  # 4.7 x 1.8 m rectangles never closer than this
    assert sm.fallbacks == 0
    y, x, lead_x = r.signals["y"], r.signals["x"], r.signals["lead_x"]
    assert y.max() > 6.5  # passed on the left
    assert y.max() < 8.5 + 0.5  # within the road's soft bound (plus the slack's give)
    assert x[-1] - lead_x[-1] > 4.7  # ahead of the lead at the end
    assert y[-1] < 3.0  # back in the right lane (centre 2.5) by 12 s
    alongside = np.abs(x - lead_x) < 4.7
    assert np.all(y[alongside] > 2.5 + 1.8)  # never beside the lead in its lane


def test_mixed_integer_and_straight_edge_coincide(overtakes):
    """The paper's finding: the two formulations give nearly the same trajectory."""
    a = overtakes["mpc-mixed-integer"].signals["y"]
    b = overtakes["mpc-straight"].signals["y"]
    assert np.max(np.abs(a - b)) < 0.05


def excess_variation(t, y, t_from):
    """Length of y's back-and-forth after t_from: total variation minus the net change.

    Zero for a monotone return to the lane; each overshoot and undershoot adds twice its
    amplitude. This is the measure of "oscillates less".
    """
    seg = y[t >= t_from]
    return float(np.abs(np.diff(seg)).sum() - abs(seg[-1] - seg[0]))


def test_sloped_edge_oscillates_less_than_straight_edge():
    """With x_s = 58.3 m the ego starts inside the keep-out window, where both profiles are
    the flat gamma2: the runs are identical until the return (10.6 s) and both still
    descend monotonically at 12 s. So the same scenario runs 15 s, and the return's excess
    variation (after the last peak before the return) is compared."""
    runs = {n: testbench.run(controller=n, scenario="overtake", record=False, duration=15.0)
            for n in ("mpc-straight", "mpc-sloped")}
    measure = {}
    for n, r in runs.items():
        t, y = r.times, r.signals["y"]
        peak = t[np.argmax(np.where(t >= 9.0, y, -np.inf))]
        measure[n] = excess_variation(t, y, peak)
    assert measure["mpc-sloped"] < 0.75 * measure["mpc-straight"], measure


def test_lane_change_reaches_the_left_lane():
    r = testbench.run(controller="mpc", scenario="lane-change", record=False)
    assert r.ok and r.summary.fallbacks == 0
    y = r.signals["y"]
    assert abs(y[-1] - 7.5) < 0.01
    assert r.summary.lane_change_time < 1.0
    assert y.max() < 7.5 + 0.1


@pytest.mark.parametrize("N, T", [(50, 0.02), (20, 0.05), (10, 0.1), (5, 0.2)])
def test_fig_9_horizons_reach_the_lane(N, T):
    r = testbench.run(controller="mpc", scenario="lane-change", record=False, duration=3.0,
                      overrides=[f"mpc.N={N}", f"mpc.T={T}"])
    assert r.ok
    assert abs(r.signals["y"][-1] - 7.5) < 0.15


def test_fig_9_smaller_sample_time_is_faster_and_overshoots_less():
    results = [testbench.run(controller="mpc", scenario="lane-change", record=False,
                             duration=3.0, overrides=[f"mpc.N={N}", f"mpc.T={T}"]).summary
               for N, T in [(20, 0.05), (10, 0.1), (4, 0.5)]]
    times = [s.lane_change_time for s in results]
    overshoots = [s.overshoot for s in results]
    assert times == sorted(times)
    assert overshoots == sorted(overshoots)
