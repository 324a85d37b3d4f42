"""The QP formulations (mpc, mpc-straight, mpc-sloped) against an independent reference.

The reference (tests/oracles/mpc_reference.py) keeps the states as variables under the
dynamics of eq. (10), one explicit slack per constraint side and solves with qpOASES; the
controllers solve the condensed problem with DAQP's soft constraints. They must agree.
"""

import math

import numpy as np
import pytest

from controllers.mpc import MpcSettings, make_mpc
from oracles import mpc_reference as ref
from controllers.mpc.dynamic import dynamic_ymin
from controllers.mpc.prediction import CondensedModel, predict_nonlinear
from controllers.mpc.qp import INF


def sample_problems(seed: int, n: int, lead: bool = True):
    """States around an overtake: any lateral position, small angles, lead anywhere near."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        x = rng.uniform(-20.0, 20.0)
        lead_state = (x + rng.uniform(-90.0, 90.0), 2.5, rng.uniform(15.0, 25.0)) if lead else None
        out.append(ref.Problem(x, rng.uniform(1.0, 9.0), rng.uniform(-0.15, 0.15),
                               rng.uniform(-0.3, 0.3), lead_state))
    return out


def call(block, prob: ref.Problem):
    block.reset()
    lead = prob.lead if prob.lead is not None else (math.nan, math.nan, math.nan)
    inputs = np.array([prob.x, prob.y, prob.theta, prob.delta_applied, *lead])
    block.step(0.0, inputs[: len(block.inputs)])
    return block.diagnostics


def assert_matches(d, r, rel=1e-7):
    assert r.success and r.max_violation < 1e-8
    assert d.status in ("ok", "slack")
    assert d.scalars["cost"] == pytest.approx(r.cost, rel=rel, abs=1e-7)
    # the applied input; the whole plan except the last input, which no cost term sees
    assert d.arrays["plan"][0] == pytest.approx(r.u[0], abs=1e-6)
    np.testing.assert_allclose(d.arrays["plan"][:-1], r.u[:-1], atol=1e-5)


@pytest.mark.parametrize("name", ["mpc-straight", "mpc-sloped"])
def test_overtaking_qps_match_the_reference(name):
    s = MpcSettings()
    block = make_mpc(name, s)
    for prob in sample_problems(1, 12):
        assert_matches(call(block, prob), ref.solve_qp(name, s, prob))


@pytest.mark.parametrize("settings", [MpcSettings(y_ref=7.5), MpcSettings.lane_change(),
                                      MpcSettings.lane_change(q=100.0, N=20, T=0.05)])
def test_lane_change_qp_matches_the_reference(settings):
    block = make_mpc("mpc", settings)
    for prob in sample_problems(2, 6, lead=False):
        assert_matches(call(block, prob), ref.solve_qp("mpc", settings, prob))


def test_warm_started_sequence_matches_cold_reference():
    """Hot-starting DAQP from the previous working set must not change the answer."""
    s = MpcSettings()
    block = make_mpc("mpc-sloped", s)
    x, y, th, d = 0.0, 2.5, 0.0, 0.0
    lead_x = 50.0
    for k in range(12):
        t = k * s.T
        block.step(t, np.array([x, y, th, d, lead_x, 2.5, 20.0]))
        dg = block.diagnostics
        r = ref.solve_qp("mpc-sloped", s, ref.Problem(x, y, th, d, (lead_x, 2.5, 20.0)))
        assert_matches(dg, r)
        d = float(dg.arrays["plan"][0])
        # advance with the controller's own linear model (an open-loop state sequence)
        x, y, th = x + s.v * s.T, y + s.v * s.T * th, th + s.v / s.l * s.T * d
        lead_x += 20.0 * s.T


def test_rate_limit_is_against_the_applied_input():
    s = MpcSettings()
    block = make_mpc("mpc-straight", s)
    applied = 0.1
    block.step(0.0, np.array([0.0, 2.5, 0.0, applied, 30.0, 2.5, 20.0]))
    plan = block.diagnostics.arrays["plan"]
    steps = np.diff(np.concatenate(([applied], plan))) / s.T
    assert np.all(np.abs(steps) <= s.delta_rate_max + 1e-9)
    assert np.all(np.abs(plan) <= s.delta_max + 1e-12)


def test_relative_degree_first_step_is_fixed():
    """y(k+1) does not depend on delta(k): its slack is a constant of the call."""
    m = CondensedModel(15, 0.3, 30.0, 4.7)
    assert np.all(m.Gy[0] == 0.0)
    assert np.all(m.Gy[1, 1:] == 0.0) and m.Gy[1, 0] > 0.0
    s = MpcSettings()
    block = make_mpc("mpc-straight", s)
    # inside the keep-out window in the right lane: y(1) = 2.5 must violate gamma2 = 7
    d = call(block, ref.Problem(0.0, 2.5, 0.0, 0.0, (20.0, 2.5, 20.0)))
    assert d.status == "slack"
    assert d.scalars["max_slack"] >= 4.5 - 1e-9
    assert d.arrays["prediction"][1, 2] == pytest.approx(2.5)


def test_dynamic_ymin_profiles():
    xk = np.array([0.0, 50.0, 58.32, 60.0, 70.0])
    xL = np.zeros(5)
    straight = dynamic_ymin(xk, xL, 7.0, 58.32, 90.0)
    assert list(straight[:3]) == [7.0, 7.0, 7.0]
    assert np.all(straight[3:] == -INF)
    sloped = dynamic_ymin(xk, xL, 7.0, 58.32, 22.5)
    S = math.tan(math.radians(22.5))
    np.testing.assert_allclose(sloped, [7.0, 7.0, 7.0, 7.0 - S * 1.68, 7.0 - S * 11.68])
    # symmetric behind and ahead of the lead
    np.testing.assert_allclose(dynamic_ymin(-xk, xL, 7.0, 58.32, 22.5), sloped)


@pytest.mark.parametrize("name", ["mpc-straight", "mpc-sloped", "mpc-mixed-integer", "mpc-elliptical"])
def test_keep_out_geometry(name):
    s = MpcSettings()
    block = make_mpc(name, s)
    block.step(0.0, np.array([0.0, 2.5, 0.0, 0.0, 50.0, 2.5, 20.0]))
    d = block.diagnostics
    poly = d.arrays["keep_out"].T  # rows of the array are (x, y) vertices
    assert poly.shape[0] == 2 and poly.shape[1] >= 4
    np.testing.assert_allclose(poly[:, 0], poly[:, -1])  # closed
    xs, gamma2 = s.x_safety, 2.5 + s.y_s
    assert poly[1].max() == pytest.approx(gamma2)
    assert poly[0].min() <= 50.0 - xs + 1e-9 and poly[0].max() >= 50.0 + xs - 1e-9
    if name == "mpc-elliptical":
        e = ((poly[0] - 50.0) / xs) ** 2 + ((poly[1] - 2.5) / s.y_s) ** 2
        np.testing.assert_allclose(e, 1.0)
    if name == "mpc-sloped":
        run = (gamma2 - 1.5) / math.tan(math.radians(22.5))
        assert poly[0].min() == pytest.approx(50.0 - xs - run)
    bound = d.arrays["keep_out_bound"]
    np.testing.assert_allclose(bound[:, 0], d.arrays["prediction"][1:, 1])


def test_predictions_start_at_the_state_and_follow_the_models():
    s = MpcSettings()
    block = make_mpc("mpc-sloped", s)
    state = (10.0, 3.0, 0.05, 0.01)
    block.step(2.4, np.array([*state, 60.0, 2.5, 20.0]))
    d = block.diagnostics
    u = d.arrays["plan"]
    for key in ("prediction", "prediction_nonlinear"):
        p = d.arrays[key].T  # the array's rows are (t, x, y, theta) points
        assert p.shape == (4, s.N + 1)
        np.testing.assert_allclose(p[:, 0], [2.4, 10.0, 3.0, 0.05])
        np.testing.assert_allclose(p[0], 2.4 + s.T * np.arange(s.N + 1))
    # linear: eq. (10) step by step
    z = np.array(state[:3])
    for k in range(s.N):
        z = np.array([z[0] + s.v * s.T, z[1] + s.v * s.T * z[2], z[2] + s.v / s.l * s.T * u[k]])
        np.testing.assert_allclose(d.arrays["prediction"][k + 1, 1:], z, atol=1e-9)
    # nonlinear: eq. (2) integrated finely
    x, y, th = state[:3]
    n_sub = 3000
    for k in range(s.N):
        for _ in range(n_sub):
            dt = s.T / n_sub
            x, y, th = (x + s.v * math.cos(th) * dt, y + s.v * math.sin(th) * dt,
                        th + s.v / s.l * math.tan(u[k]) * dt)
    np.testing.assert_allclose(d.arrays["prediction_nonlinear"][-1, 1:], [x, y, th], atol=2e-2)


def test_nonlinear_prediction_straight_line():
    p = predict_nonlinear(1.0, 0.0, 1.0, 0.1, np.zeros(3), 0.5, 20.0, 4.0)
    np.testing.assert_allclose(p[:, 0], 1.0 + 0.5 * np.arange(4))
    np.testing.assert_allclose(p[:, 1], 10.0 * math.cos(0.1) * np.arange(4))
    np.testing.assert_allclose(p[:, 2], 1.0 + 10.0 * math.sin(0.1) * np.arange(4))


def test_faster_call_period_limits_the_first_change_over_the_period():
    s = MpcSettings(period=0.1)
    block = make_mpc("mpc-sloped", s)
    for prob in sample_problems(5, 4):
        d = call(block, prob)
        assert_matches(d, ref.solve_qp("mpc-sloped", s, prob))
        applied = min(max(prob.delta_applied, -s.delta_max), s.delta_max)
        assert abs(d.arrays["plan"][0] - applied) <= s.delta_rate_max * 0.1 + 1e-9
