"""Overrides reach the part that uses them: road.friction in the MPC and in the PID's
overtake reference, lead.y in the lead car, x0/theta0 in the FMU, the twin and the analytic
circle of a kinematic bicycle at constant steering (the independent truth)."""

import math

import numpy as np
import pytest

import testbench
from testbench.assembly.registry import make_blocks
from testbench.config.scenario import load_scenario
from testbench.fmi.build import find_c_compiler

V, LEAD_V, GAP = 30.0, 20.0, 50.0
X_S_ICE = (3.6 * V) ** 2 / (250 * 0.3)  # Greibe by hand: 108^2 / 75 = 155.52 m at f = 0.3


def test_friction_sets_the_mpcs_safety_distance_and_keeps_it_in_the_passing_lane():
    """At f = 0.3 x_s = 155.5 m: in 12 s the ego car gains only 120 - 50 = 70 m on the lead
    car, so it must still be in the passing lane at the end; at f = 0.8 (58.3 m) it is back."""
    ice = load_scenario("overtake", values={"road.friction": 0.3})
    (mpc,) = make_blocks("mpc-sloped", ice)
    assert mpc.settings.x_safety == pytest.approx(X_S_ICE)
    icy = testbench.run(controller="mpc-sloped", scenario=ice, record=False)
    gained = icy.signals["x"] - icy.signals["lead_x"]
    assert gained.max() < X_S_ICE and icy.signals["y"][-1] > 5.0  # beyond the lane boundary
    dry = testbench.run(controller="mpc-sloped", scenario="overtake", record=False)
    assert dry.signals["y"][-1] < 5.0


@pytest.mark.parametrize("friction", [0.3, 0.8])
def test_friction_sets_when_the_pids_overtake_reference_returns(friction):
    """The reference goes back to the travel lane at the first call with the ego car more
    than x_s = (3.6 v)^2 / (250 f) ahead of the lead car, not before (the PID's own 0.1 s)."""
    x_s = (3.6 * V) ** 2 / (250 * friction)
    spec = load_scenario("overtake", duration=24.0, values={"road.friction": friction})
    reference, _ = make_blocks("pid", spec)
    assert reference.x_s == pytest.approx(x_s)
    r = testbench.run(controller="pid", scenario=spec, record=False)
    t, y_ref, ahead = r.times, r.signals["y_ref"], r.signals["x"] - r.signals["lead_x"]
    calls = np.isclose(np.round(t / 0.1) * 0.1, t)  # the reference's call ticks
    back = np.flatnonzero((y_ref == 2.5) & (t > 0.0))[0]
    assert calls[back] and ahead[back] > x_s
    earlier = calls & (t < t[back]) & (t > 0.0)
    assert np.all(ahead[earlier] <= x_s) and np.all(y_ref[t < t[back]] == 7.5)
    # the gap grows by 10 m/s: back when it has grown from -50 m to x_s
    assert t[back] == pytest.approx((GAP + x_s) / (V - LEAD_V), abs=0.25)


def test_lead_y_places_the_lead_car():
    r = testbench.run(controller="pid", scenario="overtake", record=False,
                      overrides=["lead.y=7.5", "lead.gap=80", "reference.passing_y=2.5"])
    np.testing.assert_array_equal(r.signals["lead_y"], 7.5)
    np.testing.assert_allclose(r.signals["lead_x"], 80.0 + LEAD_V * r.times, rtol=0, atol=1e-9)
    # side by side when level: one lane apart, less the width of a car (1.8 m)
    assert r.summary.min_clearance == pytest.approx(5.0 - 1.8, abs=0.05)


IMPLEMENTATIONS = ["python"] + (["fmu"] if find_c_compiler() is not None else [])


@pytest.mark.parametrize("implementation", IMPLEMENTATIONS)
@pytest.mark.parametrize("x0, y0, theta0", [(0.0, 2.5, 0.0), (12.0, -3.0, 0.1),
                                            (-5.0, 4.0, -2.0)])
def test_constant_steering_drives_the_analytic_circle_from_any_start(implementation, x0, y0,
                                                                      theta0):
    """x = x0 + R (sin theta - sin theta0), y = y0 - R (cos theta - cos theta0),
    theta = theta0 + v t / R with R = l / tan(delta): start position and heading included."""
    delta, l = 0.05, 4.7  # noqa: E741 - the paper's symbol
    r = testbench.run(controller="none", scenario="lane-change", record=False, duration=5.0,
                      overrides=[f"plant.implementation={implementation}", f"plant.x0={x0}",
                                 f"plant.y0={y0}", f"plant.theta0={theta0}",
                                 f"open_loop.values=[{delta}]"])
    t, s = r.times, r.signals
    radius = l / math.tan(delta)
    theta = theta0 + V * t / radius
    np.testing.assert_allclose(s["theta"], theta, rtol=0, atol=1e-11)
    np.testing.assert_allclose(s["x"], x0 + radius * (np.sin(theta) - math.sin(theta0)),
                               rtol=0, atol=1e-8)
    np.testing.assert_allclose(s["y"], y0 - radius * (np.cos(theta) - math.cos(theta0)),
                               rtol=0, atol=1e-8)
