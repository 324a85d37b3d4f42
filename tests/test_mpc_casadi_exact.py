"""mpc.solver = "ipopt" / "bonmin": the uncondensed problem and the block, against the paper.

The CasADi formulations (``controllers.mpc.casadi_solvers``) state the paper's problem as
YALMIP does: states z(1..N) tied by eq. (10) as equality rows, one slack per soft row. Here
each piece is checked against the equations written out by hand for N = 2 (the objective
and every constraint row evaluated at chosen numbers, every bound, which variables are
binary), and the block against what a user reads of a call: the plan and its cost, the
keep-out it planned around, the solver's status, time and iterations, the warm start, the
one-line errors. tests/test_mpc_casadi.py compares the answers with DAQP's on whole runs.
"""

from __future__ import annotations

import contextlib
import math
import sys

import numpy as np
import pytest

from controllers.mpc import MpcSettings, make_mpc
from controllers.mpc.casadi_solvers import KEEP_OUT, CasadiMpc, formulate

# N = 2, every number distinct, so that a row or weight swapped for another shows.
HAND = dict(N=2, T=0.2, period=0.1, v=10.0, l=2.5, q=2.0, R=1.0, slack_weight=50.0,
            r_last=0.01, y_ref=3.0, y_min=1.0, y_max=8.0, theta_max=0.4, delta_max=0.3,
            delta_rate_max=0.1, x_s=20.0, y_s=4.0, gamma1=1.5, big_m=100.0)
P = (1.0, 2.0, 0.05, 0.02, 30.0, 2.5, 20.0)  # x0, y0, theta0, u_prev, lead x, y, v
INF = math.inf


def _evaluate(formulation, solver, w, settings=None):
    problem = formulate(formulation, settings or MpcSettings(**HAND), solver)
    f, g = problem.solver.oracle()(w, P if formulation in KEEP_OUT else P[:4])  # lane keeping: no lead
    return problem, float(f), np.array(g).ravel()


def _base_rows(z, u):
    """Eq. (10) as equality rows (z(k+1) - A z(k) - B u(k) - K) and the rate rows of eq.
    (25c) (the first over the call period 0.1 s, from the applied 0.02 rad), N = 2."""
    x0, y0, th0, u_prev = P[:4]
    (x1, y1, th1), (x2, y2, th2) = z[0:3], z[3:6]
    dynamics = [x1 - (x0 + 10 * 0.2), y1 - (y0 + 10 * 0.2 * th0), th1 - (th0 + 10 / 2.5 * 0.2 * u[0]),
                x2 - (x1 + 10 * 0.2), y2 - (y1 + 10 * 0.2 * th1), th2 - (th1 + 10 / 2.5 * 0.2 * u[1])]
    rate = [(u[0] - u_prev) / 0.1, (u[1] - u[0]) / 0.2]
    return dynamics + rate


def _box_rows(z, s):
    """Eq. (25b)/(25d) soft: y + s >= 1, 8 + s - y >= 0, theta + s + 0.4 >= 0, 0.4 + s - theta >= 0."""
    y, th = z[1::3], z[2::3]
    s_ylo, s_yhi, s_thlo, s_thhi = s[0:2], s[2:4], s[4:6], s[6:8]
    return list(y + s_ylo - 1.0) + list(8.0 + s_yhi - y) + list(th + s_thlo + 0.4) \
        + list(0.4 + s_thhi - th)


def _cost(z, u, slacks):
    """Eq. (15) with eq. (11)'s R ||u||^2 and the r_last regulariser: q = 2, W = 50, R = 1."""
    y = z[1::3]
    return (2.0 * np.sum((y - 3.0) ** 2) + 50.0 * np.sum(np.asarray(slacks) ** 2)
            + 1.0 * np.sum(u ** 2) + 0.01 * u[1] ** 2)


BASE_BOUNDS = ([0.0] * 6 + [-0.1] * 2 + [0.0] * 8, [0.0] * 6 + [0.1] * 2 + [INF] * 8)
"""lbg, ubg of the dynamics (equalities), rate (+-0.1 rad/s) and box rows (>= 0)."""


@pytest.mark.parametrize("formulation", ["mpc", "mpc-straight", "mpc-sloped"])
def test_the_qp_formulations_rows_and_cost_by_hand(formulation):
    w = np.linspace(-0.9, 1.3, 18 if formulation != "mpc" else 16) ** 3 + 0.1
    problem, f, g = _evaluate(formulation, "ipopt", w)
    z, u, s = w[0:6], w[6:8], w[8:]
    keep_out = formulation != "mpc"
    expected = _base_rows(z, u) + _box_rows(z, s) + (list(z[1::3] + s[8:10]) if keep_out else [])
    np.testing.assert_allclose(g, expected, rtol=1e-14, atol=1e-14)
    assert f == pytest.approx(_cost(z, u, s), rel=1e-14)
    n_ko = 2 if keep_out else 0
    # the keep-out row y + s >= ymin (eq. (24)) gets its ymin per call: free until then
    np.testing.assert_array_equal(problem.lbg, BASE_BOUNDS[0] + [-INF] * n_ko)
    np.testing.assert_array_equal(problem.ubg, BASE_BOUNDS[1] + [INF] * n_ko)
    np.testing.assert_array_equal(problem.lbw, [-INF] * 6 + [-0.3] * 2 + [0.0] * (8 + n_ko))
    np.testing.assert_array_equal(problem.ubw, [INF] * 6 + [0.3] * 2 + [INF] * (8 + n_ko))
    assert problem.discrete == [False] * (16 + n_ko)
    assert (problem.n_w, problem.z, problem.u, problem.binaries) == \
        (16 + n_ko, slice(0, 6), slice(6, 8), None)
    np.testing.assert_array_equal(problem.slacks, np.arange(8, 16 + n_ko))
    rows = {"dynamics": slice(0, 6), "rate": slice(6, 8), "y_min": slice(8, 10),
            "y_max": slice(10, 12), "theta_min": slice(12, 14), "theta_max": slice(14, 16)}
    assert problem.rows == ({**rows, "keep_out": slice(16, 18)} if keep_out else rows)


def test_the_elliptical_rows_and_cost_by_hand():
    """Eq. (17): ((x - xL)/x_s)^2 + ((y - yL)/y_s)^2 + s >= 1, the lead predicted at
    constant speed: xL(k) = 30 + 20 * 0.2 k."""
    w = np.linspace(-0.9, 1.3, 18) ** 3 + 0.1
    w[0], w[3] = 31.0, 40.0  # x(1), x(2): near the lead, so the row's value is not ~1
    problem, f, g = _evaluate("mpc-elliptical", "ipopt", w)
    z, u, s = w[0:6], w[6:8], w[8:]
    x, y = z[0::3], z[1::3]
    ellipse = ((x - np.array([34.0, 38.0])) / 20.0) ** 2 + ((y - 2.5) / 4.0) ** 2 + s[8:10]
    np.testing.assert_allclose(g, _base_rows(z, u) + _box_rows(z, s) + list(ellipse),
                               rtol=1e-14, atol=1e-14)
    assert f == pytest.approx(_cost(z, u, s), rel=1e-14)
    np.testing.assert_array_equal(problem.lbg, BASE_BOUNDS[0] + [1.0] * 2)
    np.testing.assert_array_equal(problem.ubg, BASE_BOUNDS[1] + [INF] * 2)
    np.testing.assert_array_equal(problem.slacks, np.arange(8, 18))
    assert problem.rows["keep_out"] == slice(16, 18) and problem.binaries is None


def test_the_mixed_integer_rows_and_cost_by_hand():
    """Eqs. (19)-(22) with c = 100, phi1/2 = xL -+ 20, gamma1 = 1.5, gamma2 = yL + 4 = 6.5;
    three binaries per step (f1, f2, f3 of step 1, then of step 2), one slack per
    keep-out row."""
    w = np.linspace(-0.9, 1.3, 28) ** 3 + 0.1
    problem, f, g = _evaluate("mpc-mixed-integer", "bonmin", w)
    z, u, s, fb, s123 = w[0:6], w[6:8], w[8:16], w[16:22], w[22:28]
    x, y = z[0::3], z[1::3]
    f1, f2, f3 = fb[0::3], fb[1::3], fb[2::3]
    s1, s2, s3 = s123[0:2], s123[2:4], s123[4:6]
    phi1, phi2 = np.array([34.0, 38.0]) - 20.0, np.array([34.0, 38.0]) + 20.0
    eq20 = list(phi1 - x + 100 * f1) + list(x - phi1 + 100 * f2) + list(x - phi2 + 100 * f3)
    eq19 = list(f1 + f2 + f3)
    eq22 = list(y - 1.5 + 100 * f1 + s1) + list(y - 6.5 + 100 * f2 + s2) \
        + list(y - 1.5 + 100 * f3 + s3)
    np.testing.assert_allclose(g, _base_rows(z, u) + _box_rows(z, s) + eq20 + eq19 + eq22,
                               rtol=1e-14, atol=1e-13)
    assert f == pytest.approx(_cost(z, u, np.r_[s, s123]), rel=1e-14)
    np.testing.assert_array_equal(problem.lbg, BASE_BOUNDS[0] + [0.0] * 6 + [2.0] * 2 + [0.0] * 6)
    np.testing.assert_array_equal(problem.ubg, BASE_BOUNDS[1] + [INF] * 6 + [2.0] * 2 + [INF] * 6)
    np.testing.assert_array_equal(problem.lbw, [-INF] * 6 + [-0.3] * 2 + [0.0] * 20)
    np.testing.assert_array_equal(problem.ubw, [INF] * 6 + [0.3] * 2 + [INF] * 8 + [1.0] * 6
                                  + [INF] * 6)
    assert problem.discrete == [False] * 16 + [True] * 6 + [False] * 6
    assert problem.binaries == slice(16, 22)
    np.testing.assert_array_equal(problem.slacks, np.r_[np.arange(8, 16), np.arange(22, 28)])
    assert problem.rows == {"dynamics": slice(0, 6), "rate": slice(6, 8), "y_min": slice(8, 10),
                            "y_max": slice(10, 12), "theta_min": slice(12, 14),
                            "theta_max": slice(14, 16), "eq20": slice(16, 22),
                            "eq19": slice(22, 24), "keep_out": slice(24, 30)}


@pytest.mark.parametrize("formulation, solver, keep_out", [
    ("mpc-straight", "ipopt", "s_ko_0, s_ko_1"),
    ("mpc-elliptical", "ipopt", "s_e_0, s_e_1"),
    ("mpc-mixed-integer", "bonmin", "f_0, f_1, f_2, f_3, f_4, f_5, s1_0, s1_1, s2_0, s2_1, s3_0, s3_1"),
])
def test_the_problem_printed_names_each_variable_by_its_role(formulation, solver, keep_out):
    """What CasADi shows of the problem (printing it, or its inputs): the states z, the
    inputs u, one slack per soft row and side, the binaries f, the call's data p; the
    solver under the formulation's name (CasADi's warnings quote it)."""
    problem = formulate(formulation, MpcSettings(**HAND), solver)
    oracle = problem.solver.oracle()
    assert str(oracle.sx_in(0)) == (
        "[z_0, z_1, z_2, z_3, z_4, z_5, u_0, u_1, s_ylo_0, s_ylo_1, s_yhi_0, s_yhi_1, "
        f"s_thlo_0, s_thlo_1, s_thhi_0, s_thhi_1, {keep_out}]")
    assert str(oracle.sx_in(1)) == "[p_0, p_1, p_2, p_3, p_4, p_5, p_6]"
    assert problem.solver.name() == formulation.replace("-", "_")


def test_absent_limits_leave_only_the_dynamics_and_the_tracking_cost():
    """With every limit None and R = 0 the problem is eq. (10) and eq. (12) alone: no
    rate, box or slack rows, the inputs unbounded, no ||u||^2 term but r_last's."""
    s = MpcSettings(**{**HAND, "R": 0.0, "y_min": None, "y_max": None, "theta_max": None,
                       "delta_max": None, "delta_rate_max": None})
    w = np.linspace(-0.9, 1.3, 8) ** 3 + 0.1
    problem, f, g = _evaluate("mpc", "ipopt", w, s)
    z, u = w[0:6], w[6:8]
    np.testing.assert_allclose(g, _base_rows(z, u)[:6], rtol=1e-14, atol=1e-14)
    assert f == pytest.approx(2.0 * np.sum((z[1::3] - 3.0) ** 2) + 0.01 * u[1] ** 2, rel=1e-14)
    np.testing.assert_array_equal(problem.lbw, [-INF] * 8)
    np.testing.assert_array_equal(problem.ubw, [INF] * 8)
    assert problem.rows == {"dynamics": slice(0, 6)} and problem.slacks.size == 0
    assert problem.slacks.dtype.kind == "i"


# -- the block: what a call reports ---------------------------------------------------------

# A lead 12 m ahead at 15 m/s, the ego at 25 m/s: relative x -8, -4, 0, 4, 8 m at the
# predicted steps (k T = 0.4 k s), inside x_s = 5 m at steps 2-4; no rate limit, so the
# plan is the cost's and not the limits'.
KEEP = dict(N=4, T=0.4, v=25.0, x_s=5.0, y_s=4.5, delta_rate_max=None)
CALL = np.array([0.0, 2.5, 0.0, 0.0, 12.0, 2.5, 15.0])
CASES = {  # formulation: (solver, own settings)
    "mpc-straight": ("ipopt", {}),
    "mpc-sloped": ("ipopt", {"slope_deg": 45.0}),
    "mpc-elliptical": ("ipopt", {"R": 1.0}),
    "mpc-mixed-integer": ("bonmin", {"N": 5}),
}


def _block(formulation, solver=None, **extra):
    own_solver, own = CASES.get(formulation, ("ipopt", {}))
    block = make_mpc(formulation, MpcSettings(**{**KEEP, **own, **extra,
                                                 "solver": solver or own_solver}))
    block.reset()
    return block


def _eq15(s, y, th, u, keep_out_slack):
    """Eq. (15) by hand: q (y - y_ref)^2 + W s^2 over every soft row (the boxes' slack is
    their violation), + R u^2 (eq. (11)); the largest slack."""
    slacks = np.r_[np.maximum(s.y_min - y, 0), np.maximum(y - s.y_max, 0),
                   np.maximum(np.abs(th) - s.theta_max, 0), keep_out_slack]
    cost = s.q * np.sum((y - s.y_ref) ** 2) + s.slack_weight * np.sum(slacks ** 2) \
        + s.R * np.sum(u ** 2)
    return cost, slacks.max()


def _keep_out_slack(formulation, s, x, y):
    """The least slack each keep-out row needs at the planned x, y (hand geometry)."""
    rel = x - (12.0 + 15.0 * 0.4 * np.arange(1, s.N + 1))  # x - xL(k)
    if formulation == "mpc-elliptical":  # eq. (17)
        return np.maximum(1.0 - (rel / 5.0) ** 2 - ((y - 2.5) / 4.5) ** 2, 0.0)
    if formulation == "mpc-mixed-integer":  # eq. (18): behind, alongside, ahead
        gamma = np.where(np.abs(rel) <= 5.0, 2.5 + 4.5, s.gamma1_value)
        return np.maximum(gamma - y, 0.0)
    ymin = {"mpc-straight": np.where(np.abs(rel) <= 5.0, 7.0, -np.inf),  # eq. (23), 90 deg
            "mpc-sloped": np.minimum(7.0, 7.0 + 1.0 * (5.0 - np.abs(rel)))}[formulation]  # S = 1
    return np.maximum(ymin - y, 0.0)


@pytest.mark.parametrize("formulation", list(CASES))
def test_a_call_plans_around_the_lead_and_reports_the_paper_cost(formulation):
    """The plan keeps out of the lead's region as DAQP's formulation does (pinned by hand
    in tests/test_mpc_exact.py); the reported cost and largest slack are eq. (15) at the
    plan; the solver's status, time and iteration count are its own."""
    block = _block(formulation)
    out = block.step(0.0, CALL)
    d = block.diagnostics
    s = block.settings
    daqp = _block(formulation, solver="daqp")
    daqp.step(0.0, CALL)
    expected = daqp.diagnostics
    pred = d.arrays["prediction"][1:]
    x, y, th, u = pred[:, 1], pred[:, 2], pred[:, 3], d.arrays["plan"]
    assert out[0] == u[0]
    # ipopt stops at residuals of NLP_TOL = 1e-9; the rows' curvature amplifies it little
    np.testing.assert_allclose(y, expected.arrays["prediction"][1:, 2], rtol=0, atol=1e-7)
    assert u[0] == pytest.approx(expected.arrays["plan"][0], abs=1e-8)
    cost, max_slack = _eq15(s, y, th, u, _keep_out_slack(formulation, s, x, y))
    assert d.scalars["cost"] == pytest.approx(cost, rel=1e-8)
    assert d.scalars["max_slack"] == pytest.approx(max_slack, abs=1e-8)
    assert d.status == ("slack" if max_slack > 1e-3 else "ok") == expected.status
    stats = block._problems[True].solver.stats()
    assert d.scalars["solve_time"] == stats["t_wall_total"] > 0.0
    assert d.scalars["build_time"] == 0.0  # built once, in the constructor
    if formulation == "mpc-mixed-integer":  # bonmin counts no iterations of its own
        assert stats["iter_count"] == 0 and d.scalars["iterations"] == 0.0
        assert math.isnan(d.scalars["solver_iterations"])
    else:
        assert d.scalars["iterations"] == d.scalars["solver_iterations"] == stats["iter_count"] > 0
    assert d.scalars["fallbacks"] == 0.0


def test_the_keep_out_each_formulation_reports_is_the_one_it_planned_around():
    """What the recording draws: the straight and sloped ymin of eq. (23) at the predicted
    x (NaN where absent), the ellipse of eq. (17) around the lead now, the mixed-integer
    mode per step of eq. (18)."""
    arrays = {}
    for formulation in CASES:
        block = _block(formulation)
        block.step(0.0, CALL)
        arrays[formulation] = block.diagnostics.arrays
    np.testing.assert_array_equal(arrays["mpc-straight"]["keep_out_bound"],
                                  [[10.0, np.nan], [20.0, 7.0], [30.0, 7.0], [40.0, 7.0]])
    # 45 degrees: 7 + (5 - |x - xL|), at most 7; 8 m away at step 1
    np.testing.assert_array_equal(arrays["mpc-sloped"]["keep_out_bound"],
                                  [[10.0, 4.0], [20.0, 7.0], [30.0, 7.0], [40.0, 7.0]])
    ellipse = arrays["mpc-elliptical"]["keep_out"]
    assert ellipse.shape == (49, 2)
    np.testing.assert_allclose(ellipse[[0, 12, 24, 36, 48]],
                               [[17.0, 2.5], [12.0, 7.0], [7.0, 2.5], [12.0, -2.0], [17.0, 2.5]],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(((ellipse[:, 0] - 12.0) / 5.0) ** 2
                               + ((ellipse[:, 1] - 2.5) / 4.5) ** 2, 1.0, rtol=1e-12)
    # relative x -8, -4, 0, 4, 8: behind, alongside three times, ahead
    np.testing.assert_array_equal(arrays["mpc-mixed-integer"]["modes"], [1.0, 2.0, 2.0, 2.0, 3.0])
    assert "keep_out" not in arrays["mpc-straight"] and "modes" not in arrays["mpc-elliptical"]


@pytest.mark.parametrize("formulation", list(CASES))
def test_without_a_lead_the_call_plans_the_lane_keeping_and_draws_no_keep_out(formulation):
    """Lead inputs missing (NaN): the keep-out rows are dropped (the mixed-integer's mode
    rows too), so the plan is the plain tracking one, DAQP's, and nothing is drawn."""
    call = np.array([0.0, 3.5, 0.0, 0.0, np.nan, np.nan, np.nan])
    block, daqp = _block(formulation), _block(formulation, solver="daqp")
    block.step(0.0, call)
    daqp.step(0.0, call)
    d = block.diagnostics
    assert d.status == "ok" and d.scalars["fallbacks"] == 0.0
    assert set(d.arrays) == {"prediction", "prediction_nonlinear", "plan"}
    np.testing.assert_allclose(d.arrays["prediction"][1:, 2],
                               daqp.diagnostics.arrays["prediction"][1:, 2], rtol=0, atol=1e-7)
    assert 0.0 <= d.scalars["max_slack"] < 1e-6  # no row is active: interior-point slacks


@pytest.mark.parametrize("formulation", list(CASES))
def test_without_a_lead_the_block_solves_the_lane_keeping_problem_itself(formulation):
    """A call without the lead solves a problem with no keep-out in it at all (no rows,
    slacks, binaries or lead parameters, so no stand-in lead values): the plain "mpc"
    problem with the same settings, to the bit. It is built when a call first lacks the
    lead, and that call reports its set-up time."""
    solver = CASES[formulation][0]
    lead_less = formulate(formulation, MpcSettings(**{**HAND, "solver": solver}), solver, lead=False)
    oracle = lead_less.solver.oracle()
    assert str(oracle.sx_in(0)) == ("[z_0, z_1, z_2, z_3, z_4, z_5, u_0, u_1, s_ylo_0, s_ylo_1, "
                                    "s_yhi_0, s_yhi_1, s_thlo_0, s_thlo_1, s_thhi_0, s_thhi_1]")
    assert str(oracle.sx_in(1)) == "[p_0, p_1, p_2, p_3]"
    assert set(lead_less.rows) == {"dynamics", "rate", "y_min", "y_max", "theta_min", "theta_max"}
    assert lead_less.binaries is None and not any(lead_less.discrete)
    block = _block(formulation)
    plain = CasadiMpc("mpc", block.settings, "mpc")  # (make_mpc gives bonmin MIQPs only)
    plain.reset()
    assert set(block._problems) == {True}  # built with the block: the lead's problem only
    for t, call in ((0.0, [0.0, 3.5, 0.0, 0.0]), (0.1, [1.0, 3.4, 0.01, 0.02])):
        block.step(t, np.array(call + [np.nan] * 3))
        plain.step(t, np.array(call))
        np.testing.assert_array_equal(block.diagnostics.arrays["plan"], plain.diagnostics.arrays["plan"])
        assert block.diagnostics.scalars["cost"] == plain.diagnostics.scalars["cost"]
        built = block.diagnostics.scalars["build_time"]
        assert (0.0 < built < block.diagnostics.scalars["step_time"]) if t == 0.0 else built == 0.0
    assert set(block._problems) == {True, False}


@pytest.mark.parametrize("formulation", list(CASES))
def test_rebuilt_every_call_plans_as_built_once(formulation):
    """mpc.rebuild: the same problem formulated anew per call, so the same plan to the bit;
    the call reports the set-up time it paid (0 when built once)."""
    once, every = _block(formulation), _block(formulation, rebuild=True)
    assert every._problems == {}
    for t, call in ((0.0, CALL), (0.4, CALL + [10.0, 0.5, 0.02, 0.1, 40.0, 0.0, 0.0])):
        once.step(t, call)
        every.step(t, call)
        np.testing.assert_array_equal(every.diagnostics.arrays["plan"], once.diagnostics.arrays["plan"])
        assert every.diagnostics.status == once.diagnostics.status
        assert every.diagnostics.scalars["cost"] == once.diagnostics.scalars["cost"]
        assert once.diagnostics.scalars["build_time"] == 0.0
        assert 0.0 < every.diagnostics.scalars["build_time"] < every.diagnostics.scalars["step_time"]


# -- failures: the solver's own word, the fallback, one-line set-up errors -------------------

def test_a_failed_solve_falls_back_and_reports_ipopts_status(capfd):
    """A measured y of 1e300 overflows the NLP: ipopt stops (Invalid_Number_Detected), the
    block keeps the previous plan shifted by one step and says so; without a previous plan
    it holds the applied input."""
    block = _block("mpc-straight")
    block.step(0.0, CALL)
    plan = block.diagnostics.arrays["plan"].copy()
    bad = CALL.copy()
    bad[1] = 1e300
    out = block.step(0.4, bad)
    d = block.diagnostics
    assert d.status == "fallback-shift:ipopt:Invalid_Number_Detected"
    assert out[0] == plan[1]
    np.testing.assert_array_equal(d.arrays["plan"], np.r_[plan[1:], plan[-1]])
    assert math.isnan(d.scalars["cost"]) and math.isnan(d.scalars["max_slack"])
    assert d.scalars["fallbacks"] == 1.0 and d.scalars["iterations"] == 0.0
    assert d.scalars["solve_time"] == block._problems[True].solver.stats()["t_wall_total"] > 0.0
    assert math.isnan(d.scalars["solver_iterations"])  # it stopped before its first iteration
    # CasADi's own warning ("mpc_straight:nlp_f failed: Inf detected") is not printed: the
    # status above is the word (a search may meet thousands of such points)
    assert capfd.readouterr() == ("", "")
    fresh = _block("mpc-straight")
    bad[3] = 0.5  # the applied input, held inside |delta| <= delta_max = pi/8
    assert fresh.step(0.0, bad)[0] == math.pi / 8
    assert fresh.diagnostics.status == "fallback-hold:ipopt:Invalid_Number_Detected"


def test_ipopt_stops_at_its_iteration_limit_of_3000():
    """A heading of 1e10 rad leaves the elliptical NLP without a solution ipopt can reach:
    it stops at its limit, and the block reports it (not an endless call)."""
    block = _block("mpc-elliptical", N=1)
    bad = CALL.copy()
    bad[2] = 1e10
    block.step(0.0, bad)
    d = block.diagnostics
    assert d.status == "fallback-hold:ipopt:Maximum_Iterations_Exceeded"
    assert d.scalars["solver_iterations"] == 3000.0


class _Fails:
    """A solver that answers with non-finite numbers and the given stats (fault injection)."""

    def __init__(self, n_w, stats):
        self.n_w, self._stats = n_w, stats

    def __call__(self, **_):
        return {"x": np.full(self.n_w, np.nan)}

    def stats(self):
        return self._stats


@pytest.mark.parametrize("stats, status", [
    ({"success": True, "return_status": "Solve_Succeeded", "iter_count": 7,
      "t_wall_total": 0.25}, "ipopt:Solve_Succeeded"),  # "success", yet NaN: not a plan
    ({}, "ipopt:failed"),  # a solver that says nothing
])
def test_a_plan_that_is_not_finite_is_a_failed_solve(stats, status):
    block = _block("mpc-straight")
    block._problems[True].solver = _Fails(block._problems[True].n_w, stats)
    assert block.step(0.0, CALL)[0] == 0.0  # the applied input held
    d = block.diagnostics
    assert d.status == f"fallback-hold:{status}"
    for key in ("solve_time", "solver_iterations"):
        want = {"solve_time": "t_wall_total", "solver_iterations": "iter_count"}[key]
        assert d.scalars[key] == stats[want] if stats else math.isnan(d.scalars[key])


@pytest.mark.parametrize("message, shown", [
    ("Error in Function::Function for 'mpc_straight' [IpoptInterface] at ...\n"
     "  casadi_nlpsol_ipopt.so: cannot open shared object file\n"
     "Plugin 'ipopt' is not found.", "Plugin 'ipopt' is not found."),  # the last line
    ("  \n", "no message"),
])
def test_casadi_that_cannot_set_up_the_solver_is_a_one_line_scenario_error(monkeypatch, message,
                                                                          shown):
    import controllers.mpc.casadi_solvers as module
    from testbench.core.errors import ScenarioError

    def broken(*args, **kwargs):
        raise RuntimeError(message)

    monkeypatch.setattr(module.ca, "nlpsol", broken)
    with pytest.raises(ScenarioError) as caught:
        make_mpc("mpc-straight", MpcSettings(solver="ipopt"))
    assert str(caught.value) == (f"mpc setting solver = 'ipopt': CasADi cannot set up "
                                 f"mpc-straight ({shown}); use solver = 'daqp'")
    assert caught.value.__cause__ is None and caught.value.__suppress_context__


# -- the warm start -------------------------------------------------------------------------

def _eq10_states(x0, y0, th0, u, v=25.0, T=0.4, l=None):
    """z(1..N) of eq. (10) stepped by hand, as the solver's (x, y, theta) triples."""
    l = l if l is not None else MpcSettings().l
    x, y, th, out = x0, y0, th0, []
    for uk in u:
        x, y, th = x + v * T, y + v * T * th, th + v / l * T * uk
        out += [x, y, th]
    return np.array(out)


def test_the_first_warm_start_is_no_steering_and_then_the_previous_plan_shifted():
    """Each call starts the solver from the previous plan shifted to now (held on its last
    input), zeros on the first call, with the states that plan gives by eq. (10) and every
    slack at 0; the mixed-integer's binaries at 2/3 (the relaxation's centre of eq. (19))."""
    from controllers.mpc.ocp import Lead

    lead = Lead(12.0, 2.5, 15.0)
    block = _block("mpc-mixed-integer", N=4)
    problem = block._problems[True]
    w0 = block._guess(problem, 0.0, 1.0, 3.0, 0.05, lead)
    np.testing.assert_allclose(w0[problem.z], _eq10_states(1.0, 3.0, 0.05, np.zeros(4)),
                               rtol=1e-15, atol=1e-15)
    assert np.all(w0[problem.u] == 0.0) and np.all(w0[problem.slacks] == 0.0)
    np.testing.assert_array_equal(w0[problem.binaries], np.full(12, 2.0 / 3.0))
    block.step(0.0, CALL)
    plan = block.diagnostics.arrays["plan"]
    w1 = block._guess(problem, 0.4, 11.0, 2.6, 0.02, lead)
    shifted = np.r_[plan[1:], plan[-1]]
    np.testing.assert_array_equal(w1[problem.u], shifted)
    np.testing.assert_allclose(w1[problem.z], _eq10_states(11.0, 2.6, 0.02, shifted),
                               rtol=1e-14, atol=1e-14)
    assert w1.size == problem.n_w == 4 * 3 + 4 + 4 * 4 + 12 + 3 * 4


@pytest.mark.parametrize("lead_y, side", [(2.5, 1.0), (7.5, -1.0)])
def test_the_elliptical_warm_start_leaves_the_lead_centre_line_on_the_side_it_passes(lead_y, side):
    """On the lead's centre line the gradient of eq. (17) in y vanishes: the start moves
    those points onto the ellipse, on the side with more room in [y_min, y_max] (the left
    behind a lead in the right lane, the right behind one in the left lane), and ipopt
    passes there as DAQP does."""
    from controllers.mpc.ocp import Lead

    block = _block("mpc-elliptical", R=0.0)
    w0 = block._guess(block._problems[True], 0.0, 0.0, lead_y, 0.0, Lead(12.0, lead_y, 15.0))
    # relative x -8, -4, 0, 4 m: outside x_s = 5 m at step 1, then 1 - (x/5)^2 = .36, 1, .36
    np.testing.assert_allclose(w0[block._problems[True].z][1::3],
                               lead_y + side * 4.5 * np.array([0.0, 0.6, 1.0, 0.6]),
                               rtol=0, atol=1e-14)
    call = CALL.copy()
    call[1] = call[5] = lead_y
    daqp = _block("mpc-elliptical", solver="daqp", R=0.0)
    spy = block._problems[True].solver = _Spy(block._problems[True].solver)
    block.step(0.0, call)
    daqp.step(0.0, call)
    np.testing.assert_array_equal(np.array(spy.calls[0][0]["x0"]).ravel(), w0)  # what it starts from
    y = block.diagnostics.arrays["prediction"][1:, 2]
    assert np.all(side * (y[1:] - lead_y) > 2.0)
    np.testing.assert_allclose(y, daqp.diagnostics.arrays["prediction"][1:, 2], rtol=0, atol=1e-7)


# -- the solvers' own printing --------------------------------------------------------------

def _flush_c_stdout():
    import ctypes

    ctypes.CDLL(None).fflush(None)


def test_bonmin_and_ipopt_print_nothing_on_the_runs_stdout(capfd):
    """Bonmin's branch-and-bound log (NLP0012I ...) and ipopt's banner are the C
    libraries' own printing: a run's stdout is the testbench's alone."""
    for formulation in ("mpc-mixed-integer", "mpc-elliptical"):
        block = _block(formulation)
        block.step(0.0, CALL)
        assert block.diagnostics.status in ("ok", "slack")
    print("after")
    _flush_c_stdout()
    assert capfd.readouterr().out == "after\n"


def _open_fds():
    import os

    return sorted(os.listdir("/proc/self/fd"))


_C_BUFFER = __import__("ctypes").create_string_buffer(8192)


@contextlib.contextmanager
def _c_stdout_buffered():
    """C's stdout fully buffered, as it is for a run whose stdout is a file or a pipe
    (PYTHONUNBUFFERED, as under some runners, makes it unbuffered); then as it was."""
    import ctypes
    import os

    libc = ctypes.CDLL(None)
    stdout = ctypes.c_void_p.in_dll(libc, "stdout")
    libc.fflush(None)
    # glibc keeps an unbuffered stream's 1-byte buffer unless given one; this one lives
    # as long as the module (the stream may keep it after the test)
    libc.setvbuf(stdout, _C_BUFFER, 0, len(_C_BUFFER))  # _IOFBF
    try:
        yield
    finally:
        libc.fflush(None)
        unbuffered = bool(os.environ.get("PYTHONUNBUFFERED"))  # as python -u sets it
        mode = 2 if unbuffered else (1 if os.isatty(1) else 0)  # _IONBF, _IOLBF, _IOFBF
        libc.setvbuf(stdout, None, mode, 8192)


def test_quiet_silences_python_and_c_printing_and_gives_stdout_back(capfd):
    """Also what the C side left in its buffer: flushed while stdout is still /dev/null."""
    import ctypes
    import os

    from controllers.mpc.casadi_solvers import quiet

    before = _open_fds()
    with _c_stdout_buffered():
        with quiet():
            print("python")
            os.write(1, b"fd 1\n")
            ctypes.CDLL(None).printf(b"C buffered\n")
        print("after", flush=True)
        os.write(1, b"fd 1 after\n")
    assert capfd.readouterr().out == "after\nfd 1 after\n"
    assert _open_fds() == before  # the saved stdout and /dev/null closed again


def test_quiet_without_a_real_stdout_silences_python_only(capfd):
    """Embedded interpreters may have no file descriptor 1 to save (os.dup fails)."""
    import os

    from controllers.mpc.casadi_solvers import quiet

    def no_fd(fd):
        raise OSError(9, "Bad file descriptor")

    dup = os.dup
    os.dup = no_fd  # only around the call: pytest's own capture needs os.dup
    try:
        with quiet():
            print("python")
    finally:
        os.dup = dup
    print("after")
    assert capfd.readouterr().out == "after\n"


@pytest.mark.parametrize("error", [OSError, AttributeError])
def test_quiet_without_a_c_runtime_to_flush_still_gives_stdout_back(capfd, monkeypatch, error):
    """Where ctypes cannot open the C runtime (or it has no fflush), quiet still restores
    the real stdout."""
    import ctypes

    from controllers.mpc.casadi_solvers import quiet

    def no_runtime(name):
        raise error("no C runtime")

    monkeypatch.setattr(ctypes, "CDLL", no_runtime)
    before = _open_fds()
    with quiet():
        print("python")
    print("after")
    assert capfd.readouterr().out == "after\n"
    assert _open_fds() == before


def test_without_a_lead_far_down_the_road_the_mode_rows_are_dropped_too():
    """Eq. (20) with c = 1000 cannot hold for any binaries once |x - phi| > c: without a
    lead (its inputs NaN, taken as at x = 0) the mode rows must go with the keep-out rows,
    or the MIQP of an ego 2 km down the road is infeasible."""
    block = _block("mpc-mixed-integer")
    block.step(0.0, np.array([2000.0, 3.5, 0.0, 0.0, np.nan, np.nan, np.nan]))
    assert block.diagnostics.status == "ok"


def test_the_lane_change_of_fig_8_saturates_the_steering_as_daqp_does():
    """mpc.solver = ipopt on the lane change (y_ref 7.5, only |delta| <= pi/8): the plan
    steers at the limit and back as DAQP's; no soft row, so no slack at all; the block
    reads no lead inputs (the master wires only these four)."""
    block = make_mpc("mpc", MpcSettings.lane_change(solver="ipopt"))
    daqp = make_mpc("mpc", MpcSettings.lane_change())
    assert block.inputs == ("x", "y", "theta", "delta") and block.outputs == ("delta",)
    assert block.name == "mpc" and block.period == 0.1  # T: no period of its own
    assert make_mpc("mpc-straight", MpcSettings(solver="ipopt")).inputs == \
        ("x", "y", "theta", "delta", "lead_x", "lead_y", "lead_v")
    call = np.array([0.0, 2.5, 0.0, 0.0])
    block.step(0.0, call)
    daqp.step(0.0, call)
    d, s = block.diagnostics, block.settings
    u = d.arrays["plan"]
    np.testing.assert_allclose(u[[0, 1, 3, 4]], [math.pi / 8, math.pi / 8, -math.pi / 8, -math.pi / 8],
                               rtol=0, atol=2e-9)  # the bound, relaxed by NLP_TOL
    np.testing.assert_allclose(u, daqp.diagnostics.arrays["plan"], rtol=0, atol=1e-7)
    y = d.arrays["prediction"][1:, 2]
    assert d.scalars["max_slack"] == 0.0 and d.status == "ok"
    assert d.scalars["cost"] == pytest.approx(1.0 * np.sum((y - 7.5) ** 2), rel=1e-12)
    assert s.y_min is None and s.delta_rate_max is None  # (what made it slack-free)


@pytest.mark.parametrize("formulation", list(CASES))
def test_a_call_without_the_lead_leaves_the_next_calls_keep_out_in_place(formulation):
    """The keep-out rows are dropped for the call that lacks the lead only: the next call
    with the lead plans as a block that never lost it."""
    block, fresh = _block(formulation), _block(formulation)
    block.step(0.0, np.array([0.0, 2.5, 0.0, 0.0, np.nan, np.nan, np.nan]))
    block.reset()  # the same start for both (no previous plan to warm-start from)
    block.step(0.0, CALL)
    fresh.step(0.0, CALL)
    np.testing.assert_array_equal(block.diagnostics.arrays["plan"], fresh.diagnostics.arrays["plan"])


class _Mute:
    """The real solver, whose stats say only that it succeeded (fault injection)."""

    def __init__(self, solver):
        self._solver = solver

    def __call__(self, **kwargs):
        return self._solver(**kwargs)

    def stats(self):
        return {"success": True}


def test_a_solver_that_reports_no_counts_gives_the_plan_with_nan_time_and_no_iterations():
    block, reference = _block("mpc-straight"), _block("mpc-straight")
    block._problems[True].solver = _Mute(block._problems[True].solver)
    block.step(0.0, CALL)
    reference.step(0.0, CALL)
    d = block.diagnostics
    assert d.status == reference.diagnostics.status
    np.testing.assert_array_equal(d.arrays["plan"], reference.diagnostics.arrays["plan"])
    assert d.scalars["iterations"] == 0.0
    assert math.isnan(d.scalars["solve_time"]) and math.isnan(d.scalars["solver_iterations"])


def test_the_warm_start_moves_only_the_elliptical_points_on_the_lead_centre_line():
    """The push of the elliptical warm start applies to the points within 1e-6 m of the
    lead's line, and to that formulation only (the QPs' keep-outs have no such point)."""
    from controllers.mpc.ocp import Lead

    straight = _block("mpc-straight")
    w0 = straight._guess(straight._problems[True], 0.0, 0.0, 2.5, 0.0, Lead(12.0, 2.5, 15.0))
    np.testing.assert_array_equal(w0[straight._problems[True].z][1::3], np.full(4, 2.5))
    ellipse = _block("mpc-elliptical")
    z = ellipse._problems[True].z
    w0 = ellipse._guess(ellipse._problems[True], 0.0, 0.0, 0.5, 0.0, Lead(12.0, 0.0, 15.0))
    np.testing.assert_array_equal(w0[z][1::3], np.full(4, 0.5))  # 0.5 m off the line: kept
    w0 = ellipse._guess(ellipse._problems[True], 0.0, 0.0, 1e-6, 0.0, Lead(12.0, 0.0, 15.0))
    # 1e-6 m off, the edge of "on the line": moved (y_min 1.5 and y_max 8.5: more room left)
    np.testing.assert_allclose(w0[z][1::3], [1e-6, 4.5 * 0.6, 4.5, 4.5 * 0.6], rtol=0, atol=1e-14)
    # as much room on both sides (lead at 5 m: 8.5 - 9.5 = 0.5 - 1.5): the side the ego is on
    w0 = ellipse._guess(ellipse._problems[True], 0.0, 0.0, 5.0, 0.0, Lead(12.0, 5.0, 15.0))
    np.testing.assert_allclose(w0[z][1::3], 5.0 + 4.5 * np.array([0.0, 0.6, 1.0, 0.6]),
                               rtol=0, atol=1e-14)
    # a point on the ellipse's x-edge (|x - xL| = x_s exactly: 10 k - (6 + 4 k) = 6 at step
    # 2) is not inside it: left where it is
    edge = _block("mpc-elliptical", T=0.5, v=20.0, x_s=6.0)
    w0 = edge._guess(edge._problems[True], 0.0, 0.0, 5e-7, 0.0, Lead(6.0, 0.0, 8.0))
    np.testing.assert_array_equal(w0[edge._problems[True].z][1::3], [4.5, 5e-7, 5e-7, 5e-7])


def test_without_a_python_stdout_the_solvers_still_answer():
    """sys.stdout is None under pythonw and some embedded interpreters: a call still
    plans (it used to fail on flushing it, so every call fell back)."""
    block = _block("mpc-mixed-integer")
    with contextlib.redirect_stdout(None):
        block.step(0.0, CALL)
    assert block.diagnostics.status in ("ok", "slack")
    assert sys.stdout is not None  # given back


def test_what_python_printed_before_a_solver_call_comes_out_before_what_follows(capfd,
                                                                             monkeypatch):
    """A run's stdout to a file or pipe is block-buffered: quiet sends Python's pending
    text out before it points file descriptor 1 at /dev/null, so the output keeps its order."""
    import io
    import os

    from controllers.mpc.casadi_solvers import quiet

    buffered = io.TextIOWrapper(open(1, "wb", buffering=8192, closefd=False), write_through=False)
    monkeypatch.setattr(sys, "stdout", buffered)
    print("before")
    with quiet():
        pass
    os.write(1, b"after\n")
    buffered.flush()
    assert capfd.readouterr().out == "before\nafter\n"


class _Spy:
    """The real solver, keeping what each call handed it and what it answered."""

    def __init__(self, solver):
        self._solver, self.calls = solver, []

    def __call__(self, **kwargs):
        answer = self._solver(**kwargs)
        self.calls.append((kwargs, np.array(answer["x"]).ravel()))
        return answer

    def stats(self):
        return self._solver.stats()


def test_the_solver_gets_the_calls_data_and_the_call_reports_its_answer():
    """Second call of a straight keep-out: the solver is handed the measured state and the
    lead as its parameters, the warm start of eq. (10) from the plan shifted by one step,
    the keep-out's ymin of eq. (23) on its rows; the call reports the solver's own states
    as the prediction, bit for bit."""
    block = _block("mpc-straight")
    spy = block._problems[True].solver = _Spy(block._problems[True].solver)
    block.step(0.0, CALL)
    plan = block.diagnostics.arrays["plan"].copy()
    call = np.array([10.0, 2.6, 0.03, 0.04, 18.0, 2.5, 15.0])
    block.step(0.4, call)
    kwargs, w = spy.calls[1]
    problem = block._problems[True]
    np.testing.assert_array_equal(np.array(kwargs["p"]).ravel(), call)
    shifted = np.r_[plan[1:], plan[-1]]
    np.testing.assert_allclose(np.array(kwargs["x0"]).ravel()[problem.z],
                               _eq10_states(10.0, 2.6, 0.03, shifted), rtol=1e-14, atol=1e-14)
    np.testing.assert_array_equal(np.array(kwargs["x0"]).ravel()[problem.u], shifted)
    np.testing.assert_array_equal(kwargs["lbx"], problem.lbw)
    np.testing.assert_array_equal(kwargs["ubx"], problem.ubw)
    # x(k) = 10 + 10 k, xL(k) = 18 + 6 k: 4, 0, 4, 8 m apart, within x_s = 5 m at steps 1-3
    np.testing.assert_array_equal(np.array(kwargs["lbg"])[problem.rows["keep_out"]],
                                  [7.0, 7.0, 7.0, -INF])
    np.testing.assert_array_equal(np.array(kwargs["lbg"])[:16], problem.lbg[:16])
    np.testing.assert_array_equal(kwargs["ubg"], problem.ubg)
    d = block.diagnostics
    np.testing.assert_array_equal(d.arrays["plan"], w[problem.u])
    np.testing.assert_array_equal(d.arrays["prediction"][1:, 2], w[problem.z][1::3])
    np.testing.assert_array_equal(d.arrays["prediction"][1:, 3], w[problem.z][2::3])


def test_bonmin_searches_to_the_optimum_even_when_every_pattern_costs_less_than_one():
    """bonmin stops at no gap, absolute or relative: with q = 1e-3 and W = 1e-2 every mode
    pattern of this call costs < 1, and the optimum is still found: alongside the lead
    (|x - xL| <= 5 m, relative x 0 and 4 m) mode 2, then ahead of it mode 3 (eq. (18)),
    the plan DAQP's exact reduction gives."""
    own = dict(q=1e-3, slack_weight=1e-2)
    call = np.array([0.0, 2.5, 0.0, 0.0, 4.0, 2.5, 15.0])
    block, daqp = _block("mpc-mixed-integer", **own), _block("mpc-mixed-integer", "daqp", **own)
    block.step(0.0, call)
    daqp.step(0.0, call)
    d = block.diagnostics
    np.testing.assert_array_equal(d.arrays["modes"], [2.0, 2.0, 3.0, 3.0, 3.0])
    np.testing.assert_array_equal(daqp.diagnostics.arrays["modes"], d.arrays["modes"])
    assert d.scalars["cost"] < 1.0
    np.testing.assert_allclose(d.arrays["prediction"][1:, 2],
                               daqp.diagnostics.arrays["prediction"][1:, 2], rtol=0, atol=1e-6)
