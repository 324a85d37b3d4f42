"""The MPC family's parts against hand computations and independent references.

Each test pins what a user sees of one part: the prediction model against eq. (10) stepped
by hand and eq. (2) against the closed-form circle; the QP's rows against the limits they
stand for; the solution against the uncondensed reference of tests/oracles (qpOASES,
ipopt, enumeration of the binaries) under settings the other tests leave at their defaults;
the keep-out geometry, the fallback and the diagnostics against values worked out by hand;
and every settings error word for word. Fast: the whole file runs in a few seconds.
"""

from __future__ import annotations

import math
import time
import warnings

import numpy as np
import pytest

from controllers.mpc import MpcSettings, make_mpc
from controllers.mpc.elliptical import pass_side
from controllers.mpc.mixed_integer import allowed_modes, choose_modes, mode_bounds
from controllers.mpc.ocp import SLACK_REPORT, Lead, ellipse_polygon, profile_arrays
from controllers.mpc.prediction import CondensedModel, predict_nonlinear
from controllers.mpc.qp import INF, HorizonQP, QpResult, soft_violation
from controllers.mpc.settings import (DynamicSettings, EllipticalSettings, KeepOutSettings,
                                      MixedIntegerSettings, OcpSettings)
from oracles import mpc_reference as ref
from testbench.core.errors import ScenarioError


def _eq10(N, T, v, l, z0, u):
    """Eq. (10) stepped by hand: rows (x, y, theta) of z(1..N)."""
    x, y, th = z0
    rows = []
    for k in range(N):
        x, y, th = x + v * T, y + v * T * th, th + v / l * T * u[k]
        rows.append((x, y, th))
    return np.array(rows)


def _call(block, x, y, th, applied, lead=(math.nan, math.nan, math.nan), t=0.0):
    block.step(t, np.array([x, y, th, applied, *lead])[: len(block.inputs)])
    return block.diagnostics


# -- the prediction model -------------------------------------------------------------------

def test_condensed_maps_are_eq_10_stepped_by_hand():
    N, T, v, l = 5, 0.2, 20.0, 4.0
    m = CondensedModel(N, T, v, l)
    assert (m.N, m.T, m.v, m.vT, m.b) == (N, T, v, 4.0, 1.0)
    np.testing.assert_array_equal(m.k, [1, 2, 3, 4, 5])
    np.testing.assert_allclose(m.kvT, [4, 8, 12, 16, 20])
    for j in range(N):  # the response to a unit input at step j is column j
        e = np.zeros(N)
        e[j] = 1.0
        z = _eq10(N, T, v, l, (0.0, 0.0, 0.0), e)
        np.testing.assert_allclose(m.Gy[:, j], z[:, 1], atol=1e-12)
        np.testing.assert_allclose(m.Gth[:, j], z[:, 2], atol=1e-12)
    u = np.array([0.1, -0.05, 0.02, 0.0, 0.3])
    p = m.predict(1.5, 3.0, 2.0, 0.05, u)
    assert p.shape == (6, 4)
    np.testing.assert_allclose(p[0], [1.5, 3.0, 2.0, 0.05])
    np.testing.assert_allclose(p[1:, 0], 1.5 + 0.2 * np.arange(1, 6))
    np.testing.assert_allclose(p[1:, 1:], _eq10(N, T, v, l, (3.0, 2.0, 0.05), u), atol=1e-12)
    # the plan's own y and theta are used as given
    given = m.predict(0.0, 0.0, 0.0, 0.0, u, y=np.full(5, 7.0), th=np.full(5, -1.0))
    assert given[1:, 2].tolist() == [7.0] * 5 and given[1:, 3].tolist() == [-1.0] * 5


@pytest.mark.parametrize("x0, y0, th0, delta", [(0.0, 2.5, 0.0, 0.1), (5.0, -1.0, 0.3, -0.2)])
def test_nonlinear_prediction_is_the_circle_of_eq_2(x0, y0, th0, delta):
    T, v, l, n = 0.3, 30.0, 4.7, 6
    p = predict_nonlinear(2.0, x0, y0, th0, np.full(n, delta), T, v, l)
    omega = v / l * math.tan(delta)
    R = v / omega
    t = T * np.arange(n + 1)
    th = th0 + omega * t
    np.testing.assert_allclose(p[:, 0], 2.0 + t, atol=1e-12)
    np.testing.assert_allclose(p[:, 3], th, atol=1e-12)
    np.testing.assert_allclose(p[:, 1], x0 + R * (np.sin(th) - np.sin(th0)), atol=1e-9)
    np.testing.assert_allclose(p[:, 2], y0 - R * (np.cos(th) - np.cos(th0)), atol=1e-9)


# -- the QP's rows ---------------------------------------------------------------------------

def test_the_qp_rows_stand_for_the_limits_they_are_named_after():
    s = OcpSettings(N=4, T=0.25, v=20.0, l=5.0, q=2.0, R=0.5, r_last=0.01, slack_weight=50.0,
                    delta_max=0.3, delta_rate_max=0.2, y_min=1.0, y_max=9.0, theta_max=0.5,
                    period=0.05)
    m = CondensedModel(4, 0.25, 20.0, 5.0)
    qp = HorizonQP(s, m, n_extra=2)
    Gy2 = m.Gy[1:]
    H = 2 * 2.0 * Gy2.T @ Gy2 + 2 * 0.5 * np.eye(4)
    H[3, 3] += 2 * 0.01
    np.testing.assert_allclose(qp.H, H, rtol=1e-14)
    np.testing.assert_allclose(qp.F, 2 * 2.0 * Gy2.T, rtol=1e-14)
    assert (qp.W, qp.rho, qp.N, qp.m) == (50.0, 0.01, 4, 4 + 4 + 3 + 4 + 3 + 3)
    assert (qp.rate_slice, qp.ybox_slice, qp.theta_slice) == (slice(4, 8), slice(8, 11),
                                                              slice(11, 15))
    assert qp.extra_slices == [slice(15, 18), slice(18, 21)]
    D = np.eye(4) - np.eye(4, k=-1)  # u(k) - u(k-1); u(-1) enters the bound
    np.testing.assert_array_equal(qp.A, np.vstack([D, Gy2, m.Gth, Gy2, Gy2]))
    np.testing.assert_array_equal(qp.sense, [0] * 8 + [8] * 13)  # 8: DAQP's soft row
    np.testing.assert_array_equal(qp.rho_default, [0.0] * 8 + [0.01] * 13)
    np.testing.assert_allclose(qp.bu[:8], [0.3] * 4 + [0.05] * 4)
    np.testing.assert_allclose(qp.bl[:8], [-0.3] * 4 + [-0.05] * 4)
    assert np.all(qp.bu[8:] == INF) and np.all(qp.bl[8:] == -INF)
    assert qp.rate_step == pytest.approx(0.05) and qp.rate_first == pytest.approx(0.01)
    assert qp.iter_limit == 1000
    one = HorizonQP(OcpSettings(N=4, R=1.0), CondensedModel(4, 0.3, 30.0, 4.7), 0)
    plain = HorizonQP(OcpSettings(N=4, R=0.0), CondensedModel(4, 0.3, 30.0, 4.7), 0)
    np.testing.assert_allclose(one.H - plain.H, 2.0 * np.eye(4), atol=1e-12)


def test_a_qp_without_limits_has_no_rows_and_no_bounds():
    s = OcpSettings(N=3, delta_max=None, delta_rate_max=None, y_min=None, y_max=None,
                    theta_max=None, R=0.0)
    qp = HorizonQP(s, CondensedModel(3, s.T, s.v, s.l), n_extra=0)
    assert qp.m == 3 and qp.A.shape == (0, 3) and qp.extra_slices == []
    assert qp.rate_slice is None and qp.ybox_slice is None and qp.theta_slice is None
    assert qp.rate_step is None and qp.rate_first is None
    assert np.all(qp.bu == INF) and np.all(qp.bl == -INF) and np.all(qp.rho_default == 0.0)
    Gy2 = qp.model.Gy[1:]
    H = 2.0 * Gy2.T @ Gy2
    H[2, 2] += 2e-4
    np.testing.assert_allclose(qp.H, H, rtol=1e-14)  # R = 0 adds nothing (eq. (12))
    res = qp.solve(np.array([1.0, -2.0, 0.5]), qp.bu.copy(), qp.bl.copy())
    # unconstrained: H u = -f
    np.testing.assert_allclose(qp.H @ res.u, [-1.0, 2.0, -0.5], atol=1e-9)
    assert res.ok and res.status == "ok" and res.exitflag == 1 and res.iterations >= 0
    assert res.fval == pytest.approx(0.5 * res.u @ qp.H @ res.u + np.array([1.0, -2.0, 0.5]) @ res.u)


@pytest.mark.parametrize("name, extra", [("mpc", 0), ("mpc-straight", 1), ("mpc-sloped", 1),
                                         ("mpc-elliptical", 1), ("mpc-mixed-integer", 3)])
def test_input_limits_are_hard_rows_and_state_limits_soft(name, extra):
    block = make_mpc(name, MpcSettings())
    # |u| <= delta_max (15 simple bounds) and the rate (15 rows) hard; y box (14), theta box
    # (15) and each keep-out group (14) soft: DAQP's flag 8
    assert block.qp.sense.tolist() == [0] * 30 + [8] * (14 + 15 + 14 * extra)
    # from y = 0, 1.5 m below y_min: the soft y box gives (slack 1.5 m at y(1), which no input
    # moves), the hard rate limit (0.05 rad/s over T = 0.3 s) holds at its bound
    d = _call(block, 0.0, 0.0, 0.0, 0.0, (500.0, 2.5, 20.0))
    steps = np.abs(np.diff(d.arrays["plan"], prepend=0.0))
    assert d.status == "slack" and d.scalars["max_slack"] == pytest.approx(1.5, abs=1e-12)
    assert steps.max() == pytest.approx(0.015, abs=1e-9)


_OVERFLOW_FIX = ("the condensed QP overflows; use physical values (m, s, rad; e.g. l = 4.7, "
                 "T = 0.3, q = 1, slack_weight = 1e5)")


@pytest.mark.parametrize("changes, shown", [
    # v T b = 1e308: Gy's entries v T b (k-1-j) overflow in the prediction model
    ({"v": 1e154, "T": 1.0, "l": 1.0}, "v = 1e+154, l = 1.0, T = 1.0, N = 15, q = 1.0"),
    # v T b = inf: inf * 0 is NaN in the prediction model's zero entries
    ({"v": 1e200, "T": 1e200}, "v = 1e+200, l = 4.7, T = 1e+200, N = 15, q = 1.0"),
    # the model is finite, H = 2 q Gy'Gy overflows (theta's map stays finite)
    ({"q": 1e305}, "v = 30.0, l = 4.7, T = 0.3, N = 15, q = 1e+305"),
    # 2 q = inf: inf * 0 is NaN in H's last row and column
    ({"q": 1e308}, "v = 30.0, l = 4.7, T = 0.3, N = 15, q = 1e+308"),
])
def test_settings_that_overflow_the_qp_are_one_line_errors_without_a_warning(changes, shown):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's RuntimeWarning would surface as an error
        with pytest.raises(ScenarioError) as caught:
            make_mpc("mpc", MpcSettings(**changes))
    assert str(caught.value) == f"mpc settings {shown}, slack_weight = 100000.0: {_OVERFLOW_FIX}"


def test_a_qp_daqp_cannot_factor_is_a_one_line_error():
    # q = 1e300 keeps H finite (entries ~1e305) but too large to factor: DAQP's setup fails
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ScenarioError) as caught:
            make_mpc("mpc", MpcSettings(q=1e300))
    assert str(caught.value) == (
        "mpc: DAQP cannot set up the QP (exitflag -5): the settings q, slack_weight, r_last, v, "
        "l, T are too far apart in scale; use physical values")


def test_a_one_step_horizon_plans_whatever_the_speed():
    # u(0) cannot move y(1) (relative degree 2): the model adds exactly 0 to it, even where
    # v T b = 1e300 * 1e290 overflows
    block = make_mpc("mpc", MpcSettings(N=1, v=1e300, T=1.0, l=1e10))
    block.step(0.0, np.array([0.0, 2.0, 0.0, 0.0]))
    d = block.diagnostics
    assert d.status == "ok" and d.arrays["plan"].tolist() == [0.0]
    assert d.arrays["prediction"].tolist() == [[0.0, 0.0, 2.0, 0.0], [1.0, 1e300, 2.0, 0.0]]


def test_integer_settings_predict_as_their_float_values():
    # Python ints are valid settings; k v T = k 2**60 m exceeds int64 from k = 8 on
    d = _call(make_mpc("mpc", MpcSettings(v=2**60, T=1, l=10**36)), 0.0, 2.0, 0.0, 0.0)
    f = _call(make_mpc("mpc", MpcSettings(v=2.0**60, T=1.0, l=1e36)), 0.0, 2.0, 0.0, 0.0)
    assert d.status == f.status == "ok"
    assert d.arrays["prediction"][1:, 1].tolist() == [k * 2.0**60 for k in range(1, 16)]
    assert d.arrays["prediction"][1:, 0].tolist() == [float(k) for k in range(1, 16)]
    np.testing.assert_array_equal(d.arrays["prediction"], f.arrays["prediction"])
    np.testing.assert_array_equal(d.arrays["plan"], f.arrays["plan"])


@pytest.mark.parametrize("flag, status, ok", [
    (1, "ok", True), (2, "ok", True), (-1, "infeasible", False), (-2, "cycling", False),
    (-3, "unbounded", False), (-4, "iteration_limit", False), (-5, "nonconvex", False),
    (-6, "overdetermined_initial_active_set", False), (-100, "non_finite", False),
    (-7, "daqp_exitflag_-7", False), (0, "daqp_exitflag_0", False)])
def test_daqp_exit_flags_are_named(flag, status, ok):
    r = QpResult(np.zeros(2), 0.0, flag, 0.0, 0)
    assert (r.status, r.ok) == (status, ok)


def test_soft_violation_is_the_distance_outside_the_box():
    v = np.array([0.0, 1.0, 2.5, 9.0, 10.0])
    assert soft_violation(v, 1.0, 9.0).tolist() == [1.0, 0.0, 0.0, 0.0, 1.0]
    assert soft_violation(v, None, 2.0).tolist() == [0.0, 0.0, 0.5, 7.0, 8.0]
    assert soft_violation(v, 2.0, None).tolist() == [2.0, 1.0, 0.0, 0.0, 0.0]
    assert soft_violation(v, None, None).tolist() == [0.0] * 5


# -- solutions against the uncondensed reference under the settings others leave alone ----

LIMITS = [
    dict(),
    dict(y_min=None, y_max=6.0, y_ref=7.5),  # only an upper y bound, active
    dict(y_max=None, y_min=3.0),  # only a lower one, active
    dict(theta_max=0.02),  # an active heading limit
    dict(delta_rate_max=None, delta_max=0.05),  # steering limit only, active
    dict(delta_max=None, delta_rate_max=0.5),  # rate limit only
    dict(R=2.0, q=5.0),  # eq. (11)'s input weight
    dict(period=0.1, delta_rate_max=0.2),  # the first change is over the call period
    dict(r_last=0.5),
]


@pytest.mark.parametrize("changes", LIMITS, ids=[",".join(c) or "defaults" for c in LIMITS])
@pytest.mark.parametrize("name", ["mpc", "mpc-sloped"])
def test_the_plan_is_the_references_optimum_under_each_limit(name, changes):
    s = MpcSettings(N=8, **changes)
    block = make_mpc(name, s)
    rng = np.random.default_rng(7)
    for _ in range(3):
        prob = ref.Problem(rng.uniform(-10, 10), rng.uniform(1.0, 8.0), rng.uniform(-0.1, 0.1),
                           rng.uniform(-0.45, 0.45), (30.0, 2.5, 20.0) if name != "mpc" else None)
        block.reset()
        d = _call(block, prob.x, prob.y, prob.theta, prob.delta_applied,
                  prob.lead or (math.nan,) * 3)
        r = ref.solve_qp(name, s, prob)
        assert r.success and r.max_violation < 1e-8
        assert d.status in ("ok", "slack")
        assert d.scalars["cost"] == pytest.approx(r.cost, rel=1e-7, abs=1e-7)
        np.testing.assert_allclose(d.arrays["plan"][:-1], r.u[:-1], atol=1e-5)


def test_the_reported_cost_and_slack_are_eq_15_at_the_plan():
    s = MpcSettings(N=6, R=0.3, theta_max=0.01, y_max=4.0)
    block = make_mpc("mpc-straight", s)
    before = time.perf_counter()
    d = _call(block, 0.0, 3.9, 0.05, 0.0, (20.0, 2.5, 20.0))
    took = time.perf_counter() - before
    u = d.arrays["plan"]
    z = _eq10(6, s.T, s.v, s.l, (0.0, 3.9, 0.05), u)
    y, th = z[:, 1], z[:, 2]
    xk, xL = z[:, 0], 20.0 + 20.0 * s.T * np.arange(1, 7)
    slacks = np.concatenate([np.maximum(y - 4.0, 0.0) + np.maximum(1.5 - y, 0.0),
                             np.maximum(np.abs(th) - 0.01, 0.0),
                             np.where(np.abs(xk - xL) <= s.x_safety, np.maximum(7.0 - y, 0), 0)])
    cost = np.sum((y - 2.5) ** 2) + 1e5 * np.sum(slacks**2) + 0.3 * np.sum(u**2)
    assert d.scalars["cost"] == pytest.approx(cost, rel=1e-9)
    assert d.scalars["max_slack"] == pytest.approx(slacks.max(), rel=1e-9)
    assert slacks.max() > SLACK_REPORT and d.status == "slack"
    assert d.scalars["solve_time"] > 0.0 and d.scalars["iterations"] >= 1.0  # DAQP's own
    assert took > d.scalars["step_time"] > d.scalars["solve_time"] and "qp_fval" in d.scalars
    np.testing.assert_allclose(d.arrays["prediction"][1:, 1:], z, atol=1e-12)


def test_a_slack_below_the_report_threshold_is_ok():
    s = MpcSettings(N=6)
    d = _call(make_mpc("mpc", s), 0.0, 2.5, 0.0, 0.0)  # on the reference: no slack at all
    assert d.status == "ok" and d.scalars["max_slack"] == 0.0
    d = _call(make_mpc("mpc", s), 0.0, 8.5 + 0.5 * SLACK_REPORT, 0.0, 0.0)
    assert d.status == "ok" and d.scalars["max_slack"] == pytest.approx(0.5 * SLACK_REPORT)
    d = _call(make_mpc("mpc", s), 0.0, 8.5 + 2.0 * SLACK_REPORT, 0.0, 0.0)
    assert d.status == "slack" and d.scalars["max_slack"] == pytest.approx(2 * SLACK_REPORT)


def test_rebuilding_at_every_call_gives_the_same_plans_without_the_hot_start():
    for name in ("mpc-sloped", "mpc-elliptical", "mpc-mixed-integer"):
        once, every = make_mpc(name, MpcSettings()), make_mpc(name, MpcSettings(rebuild=True))
        x, y, th, d = 0.0, 2.5, 0.0, 0.0
        hot, rebuilt, cold = [], [], []
        for k in range(6):
            lead = (50.0 + 6 * k, 2.5, 20.0)
            a = _call(once, x, y, th, d, lead, t=0.3 * k)
            b = _call(every, x, y, th, d, lead, t=0.3 * k)
            c = _call(make_mpc(name, MpcSettings()), x, y, th, d, lead, t=0.3 * k)
            assert a.status == b.status
            np.testing.assert_allclose(b.arrays["plan"], a.arrays["plan"], atol=1e-9)
            hot.append(a.scalars["iterations"])
            rebuilt.append(b.scalars["iterations"])
            cold.append(c.scalars["iterations"])
            d = float(a.arrays["plan"][0])
            x, y, th = x + 9.0, y + 9.0 * th, th + 30.0 / 4.7 * 0.3 * d
        # DAQP hot-starts from the last working set unless the problem is built anew
        assert sum(hot) < sum(rebuilt) if name != "mpc-elliptical" else hot != rebuilt
        if name != "mpc-elliptical":  # (the elliptical one keeps its shifted warm start)
            assert rebuilt == cold


# -- the block: inputs, fallback, diagnostics -------------------------------------------------

def test_a_non_finite_applied_input_counts_as_zero_and_a_bad_lead_as_none():
    s = MpcSettings()
    block = make_mpc("mpc-straight", s)
    d = _call(block, 0.0, 2.5, 0.0, math.nan, (20.0, 2.5, 20.0))
    assert abs(d.arrays["plan"][0]) <= s.delta_rate_max * s.T + 1e-12  # rate limit around 0
    assert d.arrays["plan"][0] > 0.0  # and steering left for the lead
    for bad in ((math.nan, 2.5, 20.0), (20.0, math.inf, 20.0), (20.0, 2.5, math.nan)):
        d = _call(make_mpc("mpc-straight", s), 0.0, 2.5, 0.0, 0.0, bad)
        assert "keep_out" not in d.arrays and d.status == "ok"
        assert d.arrays["plan"].tolist() == pytest.approx([0.0] * 15, abs=1e-9)


def test_the_lane_change_mpc_reads_no_lead():
    block = make_mpc("mpc", MpcSettings())
    assert block.inputs == ("x", "y", "theta", "delta") and not block.uses_lead
    alone = _call(block, 0.0, 2.5, 0.0, 0.0).arrays["plan"]
    block.reset()
    block.step(0.0, np.array([0.0, 2.5, 0.0, 0.0, 20.0, 2.5, 20.0]))  # extra values ignored
    np.testing.assert_array_equal(block.diagnostics.arrays["plan"], alone)


def test_a_failed_call_reports_nan_cost_and_holds_the_clipped_input():
    block = make_mpc("mpc-mixed-integer", MpcSettings(big_m=100.0))
    out = block.step(0.0, np.array([0.0, 2.5, 0.0, -0.9, 900.0, 2.5, 20.0]))
    d = block.diagnostics
    assert d.status == "fallback-hold:infeasible" and out.tolist() == [-math.pi / 8]
    assert math.isnan(d.scalars["cost"]) and math.isnan(d.scalars["max_slack"])
    assert d.scalars["fallbacks"] == 1.0 and d.scalars["infeasible_steps"] == 15.0
    assert d.arrays["plan"].tolist() == [-math.pi / 8] * 15
    assert d.scalars["step_time"] >= 0.0 and d.scalars["iterations"] == 0.0
    # a lead 70 m ahead: steps 1..9 are more than c - x_s behind it (9 k < 70 + 6 k + x_s - c)
    part = make_mpc("mpc-mixed-integer", MpcSettings(big_m=100.0))
    part.step(0.0, np.array([0.0, 2.5, 0.0, 0.0, 70.0, 2.5, 20.0]))
    assert part.diagnostics.status == "fallback-hold:infeasible"
    assert part.diagnostics.scalars["infeasible_steps"] == 9.0
    # without a steering limit the held input is the applied one
    free = make_mpc("mpc-mixed-integer", MpcSettings(big_m=100.0, delta_max=None))
    assert free.step(0.0, np.array([0.0, 2.5, 0.0, -0.9, 900.0, 2.5, 20.0])).tolist() == [-0.9]


def test_the_shifted_plan_counts_whole_sample_times_since_the_plan():
    s = MpcSettings(N=6, big_m=100.0)
    block = make_mpc("mpc-mixed-integer", s)
    assert block.shifted_plan(0.0) is None
    block.step(0.6, np.array([0.0, 2.5, 0.0, 0.0, 40.0, 2.5, 20.0]))
    u = block.diagnostics.arrays["plan"].copy()
    np.testing.assert_array_equal(block.shifted_plan(0.6), u)
    np.testing.assert_array_equal(block.shifted_plan(0.5), u)  # before the plan: no shift
    np.testing.assert_array_equal(block.shifted_plan(0.6 + 0.29), u)
    # (0.6 + 0.3 - 0.6) / 0.3 is 0.9999999999999998 in floating point: still one sample time
    np.testing.assert_array_equal(block.shifted_plan(0.6 + 0.3), [*u[1:], u[5]])
    np.testing.assert_array_equal(block.shifted_plan(0.6 + 4 * 0.3), [u[4], u[5], *[u[5]] * 4])
    np.testing.assert_array_equal(block.shifted_plan(60.0), [u[5]] * 6)
    block.reset()
    assert block.shifted_plan(0.9) is None
    assert block.diagnostics is None


def test_inputs_missing_from_a_call_are_an_error_holding_zero():
    block = make_mpc("mpc-sloped", MpcSettings())
    assert block.step(0.0, np.array([0.0, 2.5])).tolist() == [0.0]
    d = block.diagnostics
    assert d.status == "fallback-hold:error:IndexError" and "prediction" not in d.arrays
    assert block.step(0.3, np.array([0.0, 2.5, 0.0])).tolist() == [0.0]
    assert block.diagnostics.status == "fallback-hold:error:IndexError"
    assert block.diagnostics.arrays["prediction"].shape == (16, 4)
    assert block.diagnostics.scalars["fallbacks"] == 2.0


def test_a_state_too_large_for_the_qp_is_non_finite_and_the_next_call_recovers():
    block = make_mpc("mpc", MpcSettings())
    assert block.step(0.0, np.array([0.0, 1e308, 0.0, 0.0])).tolist() == [0.0]
    assert block.diagnostics.status == "fallback-hold:non_finite"
    block.step(0.3, np.array([0.0, 2.5, 0.0, 0.0]))
    assert block.diagnostics.status == "ok" and block.diagnostics.scalars["fallbacks"] == 1.0
    np.testing.assert_allclose(block.diagnostics.arrays["plan"], 0.0, atol=1e-12)


def test_an_old_daqp_is_named_with_the_version_to_install(monkeypatch):
    import controllers.mpc.qp as qp_module

    class OldDaqp:
        __version__ = "0.5.1"

    block = make_mpc("mpc", MpcSettings())
    monkeypatch.setattr(qp_module, "daqp", OldDaqp)
    with pytest.raises(ScenarioError) as caught:
        block.qp.setup()
    assert str(caught.value) == ("mpc: daqp 0.5.1 lacks per-constraint soft weights "
                                 "(daqp.Model.soft_weights): pip install 'daqp>=0.11'")
    monkeypatch.setattr(qp_module, "daqp", object())  # not even a version
    with pytest.raises(ScenarioError, match=r"^mpc: daqp \(unknown version\) lacks "):
        block.qp.setup()


def test_a_failing_diagnostic_is_reported_and_the_command_still_applied(monkeypatch):
    block = make_mpc("mpc", MpcSettings())
    good = block.step(0.0, np.array([0.0, 2.5, 0.0, 0.0]))
    block.reset()

    def broken(*args, **kwargs):
        raise ValueError("no prediction")

    monkeypatch.setattr(block.model, "predict", broken)
    assert block.step(0.0, np.array([0.0, 2.5, 0.0, 0.0])).tolist() == good.tolist()
    d = block.diagnostics
    assert d.status == "ok;diagnostics_error:ValueError"
    assert d.scalars == {"fallbacks": 0.0} and d.arrays == {}


# -- keep-out geometry -----------------------------------------------------------------------

def test_the_dynamic_keep_out_picture_and_bound():
    for name, run in (("mpc-straight", 0.0), ("mpc-sloped", (7.0 - 1.5) / math.tan(math.radians(22.5)))):
        d = _call(make_mpc(name, MpcSettings(x_s=40.0)), 0.0, 2.5, 0.0, 0.0, (30.0, 2.5, 20.0))
        np.testing.assert_allclose(d.arrays["keep_out"], [
            (-10.0 - run, 1.5), (-10.0, 7.0), (70.0, 7.0), (70.0 + run, 1.5), (-10.0 - run, 1.5)])
        xk = 9.0 * np.arange(1, 16)
        xL = 30.0 + 6.0 * np.arange(1, 16)
        slope = 90.0 if name == "mpc-straight" else 22.5
        bound = d.arrays["keep_out_bound"]
        np.testing.assert_allclose(bound[:, 0], xk)
        dist = np.abs(xk - xL)
        if slope == 90.0:  # gamma2 inside the window, no bound outside
            expected = np.where(dist <= 40.0, 7.0, np.nan)
        else:
            expected = np.minimum(7.0, 7.0 + math.tan(math.radians(22.5)) * (40.0 - dist))
        np.testing.assert_allclose(bound[:, 1], expected)
    # the floor is gamma1 when set, and never above gamma2
    d = _call(make_mpc("mpc-straight", MpcSettings(x_s=40.0, gamma1=9.0)), 0.0, 2.5, 0.0, 0.0,
              (30.0, 2.5, 20.0))
    assert d.arrays["keep_out"][:, 1].tolist() == [7.0] * 5
    # the straight edge is vertical to the bit, also where its corner is at x = 0
    for block in (make_mpc("mpc-straight", MpcSettings(x_s=40.0)),
                  make_mpc("mpc-sloped", MpcSettings(x_s=40.0, slope_deg=90.0))):
        d = _call(block, 0.0, 2.5, 0.0, 0.0, (40.0, 2.5, 20.0))
        assert d.arrays["keep_out"][:, 0].tolist() == [0.0, 0.0, 80.0, 80.0, 0.0]


def test_profile_arrays_mark_absent_bounds_nan():
    out = profile_arrays(np.array([1.0, 2.0, 3.0, 4.0]), np.array([5.0, -INF, -INF / 2, -4e29]))
    assert out.shape == (4, 2)  # rows (x, bound), as the recorder draws them
    assert out[:, 0].tolist() == [1.0, 2.0, 3.0, 4.0]
    # -INF (DAQP's absent bound) and down to half of it are absent; -4e29 m, from a lead at
    # y = -4e29 (any finite y is a valid input), is drawn
    assert out[0, 1] == 5.0 and np.isnan(out[1:3, 1]).all() and out[3, 1] == -4e29
    assert ellipse_polygon(0.0, 0.0, 1.0, 1.0).shape == (49, 2)  # 48 sides, closed
    e = ellipse_polygon(1.0, 2.0, 3.0, 0.5, n=4)
    np.testing.assert_allclose(e, [(4.0, 2.0), (1.0, 2.5), (-2.0, 2.0), (1.0, 1.5), (4.0, 2.0)],
                               atol=1e-15)


def test_allowed_modes_follow_eq_20_by_hand():
    # phi1 = 40, phi2 = 60, c = 100: mode 1 (behind) phi2 - c <= x <= phi1, mode 2
    # (alongside) phi1 <= x <= phi1 + c, mode 3 (ahead) phi2 <= x <= phi1 + c
    xk = np.array([-61.0, -40.5, -40.0, 0.0, 40.0, 50.0, 60.0, 140.0, 140.5])
    out = allowed_modes(xk, np.full(9, 50.0), 10.0, 100.0)
    assert out.shape == (3, 9) and out.dtype == bool
    assert out[0].tolist() == [False, False, True, True, True, False, False, False, False]
    assert out[1].tolist() == [False, False, False, False, True, True, True, True, False]
    assert out[2].tolist() == [False, False, False, False, False, False, True, True, False]


def test_choose_modes_prefers_the_cheaper_bound():
    allowed = np.array([[True, False, False, True, False],
                        [True, True, False, False, False],
                        [False, True, True, True, False]])
    assert choose_modes(allowed, 1.5, 7.0).tolist() == [1, 3, 3, 1, 0]
    assert choose_modes(allowed, 1.5, 1.5).tolist() == [1, 3, 3, 1, 0]
    assert choose_modes(allowed, 8.0, 7.0).tolist() == [2, 2, 3, 1, 0]
    b = mode_bounds(np.array([1, 2, 3]), 1.5, 7.0, 100.0)
    assert [x.tolist() for x in b] == [[1.5, -98.5, -98.5], [-93.0, 7.0, -93.0],
                                       [-98.5, -98.5, 1.5]]


def test_the_mixed_integer_optimum_equals_enumeration_of_all_patterns_at_n_3():
    s = MpcSettings(N=3, T=0.9, big_m=200.0)
    block = make_mpc("mpc-mixed-integer", s)
    for gap, y in ((-58.0, 2.5), (-70.0, 6.0), (-5.0, 4.0), (50.0, 8.0)):
        prob = ref.Problem(0.0, y, 0.02, 0.01, (-gap, 2.5, 20.0))
        block.reset()
        d = _call(block, prob.x, prob.y, prob.theta, prob.delta_applied, prob.lead)
        best, modes = ref.solve_miqp_enumerate(s, prob)
        assert d.scalars["cost"] == pytest.approx(best.cost, rel=1e-7, abs=1e-7)
        assert d.arrays["plan"][0] == pytest.approx(best.u[0], abs=1e-6)


def test_the_mixed_integer_picture_and_selected_bound():
    s = MpcSettings(big_m=200.0, x_s=30.0)
    d = _call(make_mpc("mpc-mixed-integer", s), 0.0, 2.5, 0.0, 0.0, (50.0, 2.5, 20.0))
    np.testing.assert_allclose(d.arrays["keep_out"], [(20.0, 1.5), (20.0, 7.0), (80.0, 7.0),
                                                      (80.0, 1.5), (20.0, 1.5)])
    xk = 9.0 * np.arange(1, 16)
    xL = 50.0 + 6.0 * np.arange(1, 16)
    behind, ahead = xk <= xL - 30.0, xk >= xL + 30.0
    modes = np.where(behind, 1, np.where(ahead, 3, 2))
    assert d.arrays["modes"].tolist() == modes.tolist()
    np.testing.assert_allclose(d.arrays["keep_out_bound"][:, 1], np.where(modes == 2, 7.0, 1.5))
    # gamma1 above gamma2: the picture spans from gamma2 up to gamma1
    d = _call(make_mpc("mpc-mixed-integer", MpcSettings(big_m=200.0, x_s=30.0, gamma1=8.0)),
              0.0, 2.5, 0.0, 0.0, (50.0, 2.5, 20.0))
    assert sorted(set(d.arrays["keep_out"][:, 1].tolist())) == [7.0, 8.0]


# -- the elliptical keep-out -----------------------------------------------------------------

def test_pass_side_is_the_side_with_more_room_else_the_egos():
    s = EllipticalSettings()  # y in [1.5, 8.5], y_s = 4.5
    assert pass_side(s, Lead(0.0, 2.5, 20.0), 0.0) == 1.0  # room 1.5 left, -3.5 right
    assert pass_side(s, Lead(0.0, 7.5, 20.0), 9.0) == -1.0
    assert pass_side(s, Lead(0.0, 5.0, 20.0), 5.0) == 1.0  # equal room: the ego's side
    assert pass_side(s, Lead(0.0, 5.0, 20.0), 4.9) == -1.0
    free = EllipticalSettings(y_min=None)
    assert pass_side(free, Lead(0.0, 2.5, 20.0), 2.0) == -1.0
    assert pass_side(EllipticalSettings(y_max=None), Lead(0.0, 2.5, 20.0), 2.5) == 1.0


def test_the_elliptical_plan_passes_on_the_right_at_a_kkt_point():
    s = MpcSettings()
    block = make_mpc("mpc-elliptical", s)
    prob = ref.Problem(0.0, 7.5, 0.0, 0.0, (40.0, 7.5, 20.0))
    d = _call(block, prob.x, prob.y, prob.theta, prob.delta_applied, prob.lead)
    assert d.status in ("ok", "slack") and d.scalars["converged"] == 1.0
    assert d.arrays["prediction"][-1, 2] < 7.5 - 1.0
    r = ref.solve_nlp("mpc-elliptical", s, prob, u_guess=d.arrays["plan"])
    assert r.success
    assert d.scalars["cost"] == pytest.approx(r.cost, rel=1e-6, abs=1e-6)
    assert d.arrays["plan"][0] == pytest.approx(r.u[0], abs=1e-5)
    # the picture: the ellipse, and its half-height on the passing side where it spans
    np.testing.assert_allclose(d.arrays["keep_out"], ellipse_polygon(40.0, 7.5, s.x_safety, 4.5))
    xk = 9.0 * np.arange(16)
    dx = (xk - (40.0 + 6.0 * np.arange(16))) / s.x_safety
    h = np.where(dx**2 < 1, 7.5 - 4.5 * np.sqrt(np.maximum(1 - dx**2, 0)), np.nan)
    np.testing.assert_allclose(d.arrays["keep_out_bound"][:, 1], h[1:], atol=1e-12)


def test_the_ellipses_tip_bounds_nothing():
    # x_s = 20: at k = 10 the ego (x = 90) is exactly x_s behind the lead (50 + 20 * 3.0): the
    # ellipse's tip, where g = dx^2 + dy^2 >= 1 holds for any y: no bound, NaN in the picture
    d = _call(make_mpc("mpc-elliptical", MpcSettings(x_s=20.0)), 0.0, 2.5, 0.0, 0.0,
              (50.0, 2.5, 20.0))
    bound = d.arrays["keep_out_bound"]
    assert bound[9, 0] == 90.0 and math.isnan(bound[9, 1]) and math.isnan(bound[8, 1])
    assert bound[10, 1] == pytest.approx(2.5 + 4.5 * math.sqrt(1.0 - (17.0 / 20.0) ** 2))


def test_the_elliptical_plan_at_a_low_slack_weight_is_the_nlps_optimum():
    # W = 10: the QP's soft rows are cheap to violate, and DAQP reads every row's bounds,
    # the tangent rows' absent ones (INF) included
    s = MpcSettings(slack_weight=10.0)
    prob = ref.Problem(0.0, 2.5, -0.3, 0.0, (20.0, 2.5, 20.0))
    d = _call(make_mpc("mpc-elliptical", s), prob.x, prob.y, prob.theta, prob.delta_applied,
              prob.lead)
    assert d.status == "slack" and d.scalars["converged"] == 1.0
    r = ref.solve_nlp("mpc-elliptical", s, prob, u_guess=d.arrays["plan"])
    assert r.success
    assert d.scalars["cost"] == pytest.approx(r.cost, rel=1e-6, abs=1e-6)


def test_the_sequential_programme_reports_its_qp_solves(monkeypatch):
    solves = []
    original = HorizonQP.solve

    def spy(self, *args, **kwargs):
        solves.append(original(self, *args, **kwargs))
        return solves[-1]

    monkeypatch.setattr(HorizonQP, "solve", spy)
    for max_iter in (3, 50):
        solves.clear()
        d = _call(make_mpc("mpc-elliptical", MpcSettings(sqp_max_iter=max_iter)), 0.0, 2.5, 0.0,
                  0.0, (40.0, 2.5, 20.0))
        assert d.scalars["qp_solves"] == len(solves) and len(solves) >= 3
        assert d.scalars["iterations"] == sum(r.iterations for r in solves)
        assert d.scalars["solve_time"] == pytest.approx(sum(r.solve_time for r in solves))
        assert d.scalars["step_time"] > d.scalars["solve_time"] > 0.0
    assert d.status == "slack" and d.scalars["converged"] == 1.0  # y(1) = 2.5 is in the ellipse


def test_the_sequential_programme_stops_at_its_iteration_limit():
    s = MpcSettings(sqp_max_iter=1)
    d = _call(make_mpc("mpc-elliptical", s), 0.0, 2.5, 0.0, 0.0, (40.0, 2.5, 20.0))
    assert d.status == "ok-not-converged"
    assert d.scalars["qp_solves"] == 1.0 and d.scalars["converged"] == 0.0
    loose = MpcSettings(sqp_tol=1.0)  # any first step is below 1 rad
    d = _call(make_mpc("mpc-elliptical", loose), 0.0, 2.5, 0.0, 0.0, (40.0, 2.5, 20.0))
    assert d.scalars["qp_solves"] == 1.0 and d.scalars["converged"] == 1.0


@pytest.mark.parametrize("slack_weight", [1e5, 10.0])
def test_the_elliptical_mpc_without_a_lead_is_the_plain_qp(slack_weight):
    # absent tangent-row bounds are exactly INF: at a low slack weight the solve reads them
    s = MpcSettings(slack_weight=slack_weight)
    ell = make_mpc("mpc-elliptical", s)
    _call(ell, 0.0, 2.5, 0.0, 0.0, (40.0, 2.5, 20.0))  # tangent rows set by a call with a lead
    d = _call(ell, 0.0, 3.5, 0.02, 0.01, t=0.3)
    plain = _call(make_mpc("mpc", s), 0.0, 3.5, 0.02, 0.01)
    np.testing.assert_allclose(d.arrays["plan"], plain.arrays["plan"], atol=1e-9)
    assert d.status == "ok" and "keep_out" not in d.arrays


@pytest.mark.parametrize("y1, th1, lead_y, y2, th2", [
    (9.5, 0.3, 2.5, 2.5, 0.3),  # passing on the left: the tangent rows bound y from below
    (0.5, -0.3, 6.5, 5.0, -0.3),  # on the right: from above
])
def test_after_a_lead_the_hot_start_without_it_beats_a_cold_start(y1, th1, lead_y, y2, th2):
    # the lead call leaves its tangent rows in DAQP's working set with their own soft weights;
    # the call without the lead resets the weights to the QP's, so hot-starting pays
    s = MpcSettings()
    hot = make_mpc("mpc-elliptical", s)
    _call(hot, 0.0, y1, th1, 0.0, (40.0, lead_y, 20.0))
    d = _call(hot, 3.0, y2, th2, 0.0, t=0.3)
    cold = _call(make_mpc("mpc-elliptical", s), 3.0, y2, th2, 0.0, t=0.3)
    assert d.status == cold.status
    np.testing.assert_allclose(d.arrays["plan"], cold.arrays["plan"], atol=1e-9)
    assert d.scalars["iterations"] < cold.scalars["iterations"]


# -- settings, word for word -------------------------------------------------------------------

@pytest.mark.parametrize("changes, message", [
    ({"N": 0}, "N = 0: the horizon must be an integer >= 1 (Fig. 10 uses 15)"),
    ({"N": True}, "N = True: the horizon must be an integer >= 1 (Fig. 10 uses 15)"),
    ({"N": 2.0}, "N = 2.0: the horizon must be an integer >= 1 (Fig. 10 uses 15)"),
    ({"T": 0.0}, "T = 0.0: must be a finite number > 0"),
    ({"v": math.inf}, "v = inf: must be a finite number > 0"),
    ({"l": "4"}, "l = '4': must be a finite number > 0"),
    ({"slack_weight": -1.0}, "slack_weight = -1.0: must be a finite number > 0"),
    ({"q": math.nan}, "q = nan: must be a finite number > 0"),
    ({"delta_max": 0.0}, "delta_max = 0.0: must be a finite number > 0, or None for absent"),
    ({"delta_rate_max": math.inf},
     "delta_rate_max = inf: must be a finite number > 0, or None for absent"),
    ({"theta_max": -0.1}, "theta_max = -0.1: must be a finite number > 0, or None for absent"),
    ({"period": 0.0}, "period = 0.0: must be a finite number > 0, or None for absent"),
    ({"y_ref": math.nan}, "y_ref = nan: must be a finite number"),
    ({"y_min": -math.inf}, "y_min = -inf: must be a finite number or None"),
    ({"y_max": math.nan}, "y_max = nan: must be a finite number or None"),
    ({"y_min": 9.0}, "y_min = 9.0: is above y_max = 8.5: lower the lower bound or raise y_max"),
    ({"R": -1.0}, "R = -1.0: must be a finite number >= 0 (0 = eq. (12) as printed)"),
    ({"R": math.inf}, "R = inf: must be a finite number >= 0 (0 = eq. (12) as printed)"),
    ({"R": None}, "R = None: must be a finite number >= 0 (0 = eq. (12) as printed)"),
    ({"r_last": 0.0}, "r_last = 0.0: must be a small number > 0 (keeps the QP strictly convex)"),
    ({"r_last": math.inf},
     "r_last = inf: must be a small number > 0 (keeps the QP strictly convex)"),
    ({"qp_iter_limit": 0}, "qp_iter_limit = 0: must be >= 1"),
    ({"solver": "osqp"}, "solver = 'osqp': use one of 'daqp', 'ipopt', 'bonmin'"),
    ({"rebuild": 1}, "rebuild = 1: must be true or false"),
    ({"y_s": 0.0}, "y_s = 0.0: must be a finite number > 0"),
    ({"friction": math.nan}, "friction = nan: must be a finite number > 0"),
    ({"x_s": -5.0}, "x_s = -5.0: must be a finite number > 0, or None for absent"),
    ({"gamma1": math.inf}, "gamma1 = inf: must be a finite number or None"),
    ({"slope_deg": 0.0}, "slope_deg = 0.0: must be in (0, 90] degrees (90 = straight edge)"),
    ({"slope_deg": 90.5}, "slope_deg = 90.5: must be in (0, 90] degrees (90 = straight edge)"),
    ({"big_m": 0.0}, "big_m = 0.0: must be a finite number > 0"),
    ({"sqp_max_iter": 0}, "sqp_max_iter = 0: must be >= 1"),
    ({"sqp_tol": 0.0}, "sqp_tol = 0.0: must be > 0"),
    ({"sqp_tol": math.nan}, "sqp_tol = nan: must be > 0"),
])
def test_every_bad_setting_is_one_line_naming_field_and_fix(changes, message):
    with pytest.raises(ScenarioError) as caught:
        MpcSettings(**changes).validate()
    assert str(caught.value) == f"mpc setting {message}"


def test_the_edges_of_the_settings_are_accepted():
    MpcSettings(N=np.int64(3), R=0.0, y_min=2.0, y_max=2.0, slope_deg=90.0,
                T=np.float64(0.1), rebuild=np.bool_(True), delta_max=None, delta_rate_max=None,
                theta_max=None, gamma1=-3.0).validate()
    MpcSettings(y_min=None, y_max=None, y_ref=-1.0, solver="bonmin").validate()
    assert make_mpc("mpc-sloped", MpcSettings(slope_deg=0.5)).slope_deg == 0.5  # a gentle edge


def test_the_defaults_not_shown_in_fig_10():
    s = MpcSettings()
    assert (s.R, s.period, s.r_last, s.qp_iter_limit, s.solver, s.rebuild) == (
        0.0, None, 1e-4, 1000, "daqp", False)
    assert (s.friction, s.x_s, s.gamma1, s.sqp_max_iter, s.sqp_tol) == (0.8, None, None, 50, 1e-9)
    assert MpcSettings.lane_change().q == 1.0 and MpcSettings.lane_change().R == 0.0
    MpcSettings(N=1, qp_iter_limit=1, sqp_max_iter=1).validate()


def test_derived_settings():
    assert OcpSettings(T=0.2).call_period == 0.2 and OcpSettings(period=0.05).call_period == 0.05
    assert KeepOutSettings(gamma1=3.0).gamma1_value == 3.0
    assert KeepOutSettings(y_min=2.0).gamma1_value == 2.0
    assert KeepOutSettings(y_min=None).gamma1_value == 1.5
    assert KeepOutSettings(x_s=12.0).x_safety == 12.0
    lc = DynamicSettings.lane_change(q=3.0, N=7, T=0.2, slope_deg=45.0)
    assert type(lc) is DynamicSettings
    assert (lc.q, lc.N, lc.T, lc.slope_deg, lc.y_ref, lc.delta_max) == (3.0, 7, 0.2, 45.0, 7.5,
                                                                         math.pi / 8)
    assert (lc.delta_rate_max, lc.y_min, lc.y_max, lc.theta_max) == (None, None, None, None)
    table = MpcSettings(N=9, big_m=50.0, x_s=20.0, sqp_max_iter=3)
    mi = table.for_class(MixedIntegerSettings)
    assert type(mi) is MixedIntegerSettings and (mi.N, mi.big_m, mi.x_s) == (9, 50.0, 20.0)
    assert make_mpc("mpc-elliptical", table).settings.sqp_max_iter == 3
    assert make_mpc("mpc-sloped", table).slope_deg == 22.5
    assert make_mpc("mpc-straight", MpcSettings(slope_deg=30.0)).slope_deg == 90.0


def test_make_mpc_refuses_what_it_cannot_build_in_one_line():
    with pytest.raises(ScenarioError) as caught:
        make_mpc("mpc", OcpSettings())
    assert str(caught.value) == "mpc settings: expected MpcSettings, got OcpSettings"
    with pytest.raises(ScenarioError) as caught:
        make_mpc("pid", MpcSettings())
    assert str(caught.value) == ("controller 'pid' is not an MPC formulation: use one of mpc, "
                                 "mpc-elliptical, mpc-mixed-integer, mpc-straight, mpc-sloped")
    with pytest.raises(ScenarioError) as caught:
        make_mpc("mpc-mixed-integer", MpcSettings(solver="ipopt"))
    assert str(caught.value) == ("mpc setting solver = 'ipopt' does not solve mpc-mixed-integer: "
                                 "use solver = 'daqp' or 'bonmin' (ipopt would relax the binaries)")
    with pytest.raises(ScenarioError) as caught:
        make_mpc("mpc-sloped", MpcSettings(solver="bonmin"))
    assert str(caught.value) == ("mpc setting solver = 'bonmin' does not solve mpc-sloped: "
                                 "use solver = 'daqp' or 'ipopt'")
    with pytest.raises(ScenarioError, match="^mpc setting N = 0: "):
        make_mpc("mpc", MpcSettings(N=0))
    assert make_mpc("mpc").settings == OcpSettings()
    # through CasADi: the straight edge is 90 degrees whatever slope_deg says
    assert make_mpc("mpc-straight", MpcSettings(solver="ipopt", slope_deg=30.0)).slope_deg == 90.0
    sloped = make_mpc("mpc-sloped", MpcSettings(solver="ipopt", slope_deg=30.0))
    assert (sloped.name, sloped.slope_deg) == ("mpc-sloped", 30.0)


@pytest.mark.parametrize("name", ["mpc-straight", "mpc-elliptical"])
def test_a_solve_stopped_at_its_iteration_limit_reports_the_work_done(name):
    d = _call(make_mpc(name, MpcSettings(qp_iter_limit=1)), 0.0, 2.5, 0.0, 0.0, (40.0, 2.5, 20.0))
    assert d.status == "fallback-hold:iteration_limit"
    assert d.scalars["iterations"] == 1.0 and d.scalars["solve_time"] > 0.0
    assert d.scalars.get("qp_solves", 1.0) == 1.0
    assert ("qp_solves" in d.scalars) == (name == "mpc-elliptical")


def test_without_road_bounds_the_elliptical_plan_passes_on_the_egos_side():
    s = MpcSettings(y_min=None, y_max=None, y_ref=2.5)
    for y0, sign in ((2.6, 1.0), (2.4, -1.0)):
        d = _call(make_mpc("mpc-elliptical", s), 0.0, y0, 0.0, 0.0, (40.0, 2.5, 20.0))
        assert d.status in ("ok", "slack")
        assert sign * (d.arrays["prediction"][8, 2] - 2.5) > 1.0


@pytest.mark.parametrize("name", ["mpc-elliptical", "mpc-mixed-integer", "mpc-sloped"])
def test_the_prediction_and_cost_with_an_input_weight_are_eq_10_and_11(name):
    s = MpcSettings(R=1.0, theta_max=0.01)
    prob = ref.Problem(0.0, 7.0, 0.01, 0.02, (40.0, 2.5, 20.0))  # beside the lead, left lane
    d = _call(make_mpc(name, s), prob.x, prob.y, prob.theta, prob.delta_applied, prob.lead)
    u = d.arrays["plan"]
    z = _eq10(s.N, s.T, s.v, s.l, (0.0, 7.0, 0.01), u)
    np.testing.assert_allclose(d.arrays["prediction"][1:, 1:], z, atol=1e-12)
    y, th = z[:, 1], z[:, 2]
    box = (np.maximum(y - 8.5, 0) + np.maximum(1.5 - y, 0), np.maximum(np.abs(th) - 0.01, 0))
    track = np.sum((y - 2.5) ** 2) + np.sum(u**2) + 1e5 * sum(np.sum(b**2) for b in box)
    assert d.scalars["cost"] >= track * (1 - 1e-12)  # plus the keep-out slacks, if any
    if name == "mpc-elliptical":
        r = ref.solve_nlp(name, s, prob, u_guess=u)
        assert r.success and d.scalars["cost"] == pytest.approx(r.cost, rel=1e-6, abs=1e-6)
    elif name == "mpc-sloped":  # (the mixed-integer QP shares this code path)
        r = ref.solve_qp(name, s, prob)
        assert d.scalars["cost"] == pytest.approx(r.cost, rel=1e-7, abs=1e-7)
    calm = _call(make_mpc(name, MpcSettings(y_ref=7.5)), 0.0, 7.5, 0.0, 0.0, (40.0, 2.5, 20.0))
    assert calm.status == "ok" and calm.scalars["max_slack"] == 0.0


def test_the_elliptical_cost_is_eq_15_with_the_input_weight_at_its_plan():
    s = MpcSettings(R=50.0)
    d = _call(make_mpc("mpc-elliptical", s), 0.0, 2.5, 0.0, 0.0, (60.0, 2.5, 20.0))
    u = d.arrays["plan"]
    z = _eq10(s.N, s.T, s.v, s.l, (0.0, 2.5, 0.0), u)
    x, y, th = z.T
    dx = (x - (60.0 + 20.0 * s.T * np.arange(1, s.N + 1))) / s.x_safety
    slacks = np.concatenate([np.maximum(y - 8.5, 0) + np.maximum(1.5 - y, 0),
                             np.maximum(np.abs(th) - math.pi / 4, 0),
                             np.maximum(1.0 - dx**2 - ((y - 2.5) / 4.5) ** 2, 0)])
    cost = np.sum((y - 2.5) ** 2) + 50.0 * np.sum(u**2) + 1e5 * np.sum(slacks**2)
    assert 50.0 * np.sum(u**2) > 1e-5 * cost  # far above the tolerance below
    assert d.scalars["cost"] == pytest.approx(cost, rel=1e-9)
    assert d.scalars["max_slack"] == pytest.approx(slacks.max(), rel=1e-9, abs=1e-15)


def test_an_overflow_is_a_failed_call_not_a_warning():
    block = make_mpc("mpc", MpcSettings())
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a warning would surface as an error status
        block.step(0.0, np.array([0.0, 1e308, 0.0, 0.0]))
    assert block.diagnostics.status == "fallback-hold:non_finite"


def test_a_keep_out_mpc_called_without_the_lead_columns_plans_without_a_lead():
    s = MpcSettings()
    block = make_mpc("mpc-straight", s)
    block.step(0.0, np.array([0.0, 3.5, 0.02, 0.01]))
    plain = _call(make_mpc("mpc", s), 0.0, 3.5, 0.02, 0.01)
    assert block.diagnostics.status == "ok"
    np.testing.assert_allclose(block.diagnostics.arrays["plan"], plain.arrays["plan"], atol=1e-9)
