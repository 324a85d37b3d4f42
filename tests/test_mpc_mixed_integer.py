"""mpc-mixed-integer returns the true optimum of the big-M MIQP of eqs. (18)-(22).

The controller solves one QP (the binaries are fixed by the predicted x, see
controllers/mpc/mixed_integer.py for the argument). Checked here against exhaustive
enumeration of all 3^N binary patterns (small N) and against bonmin on the full MIQP.
"""

import numpy as np
import pytest

from controllers.mpc import MpcSettings, make_mpc
from oracles import mpc_reference as ref
from controllers.mpc.mixed_integer import allowed_modes, choose_modes, mode_bounds


def run_once(block, prob: ref.Problem):
    block.reset()
    block.step(0.0, np.array([prob.x, prob.y, prob.theta, prob.delta_applied, *prob.lead]))
    return block.diagnostics


def crossing_problems(s: MpcSettings, seed: int, n: int):
    """States whose horizon crosses phi1 or phi2 (where the binaries switch), and others."""
    rng = np.random.default_rng(seed)
    x_s = s.x_safety
    horizon = s.N * s.T * 10.0  # relative motion over the horizon at 30 vs 20 m/s
    out = []
    for i in range(n):
        edge = [-x_s, x_s, 0.0][i % 3]
        gap = edge - rng.uniform(0.0, horizon)  # x0 - xL, crossing x - xL = edge
        out.append(ref.Problem(0.0, rng.uniform(1.0, 9.0), rng.uniform(-0.1, 0.1),
                               rng.uniform(-0.1, 0.1), (-gap, 2.5, 20.0)))
    return out


@pytest.mark.parametrize("N, T", [(6, 0.3), (5, 0.9)])
def test_optimum_equals_exhaustive_enumeration(N, T):
    s = MpcSettings(N=N, T=T)
    block = make_mpc("mpc-mixed-integer", s)
    for prob in crossing_problems(s, seed=N, n=6):
        d = run_once(block, prob)
        best, modes = ref.solve_miqp_enumerate(s, prob)
        assert d.status in ("ok", "slack")
        assert d.scalars["cost"] == pytest.approx(best.cost, rel=1e-7, abs=1e-7)
        assert d.arrays["plan"][0] == pytest.approx(best.u[0], abs=1e-6)
        # (the optimal pattern need not be unique: where the keep-out row is slack either
        # choice costs the same, so only the optimal cost is compared)


def test_optimum_matches_bonmin():
    s = MpcSettings()
    block = make_mpc("mpc-mixed-integer", s)
    for prob in crossing_problems(s, seed=3, n=2):
        d = run_once(block, prob)
        b = ref.solve_miqp_bonmin(s, prob, u_guess=d.arrays["plan"])
        assert b.success and b.max_violation < 1e-7
        # bonmin (ipopt inside) meets constraints to ~1e-8 only, and violating the hard
        # rate limit by that much is worth ~1e-6 of the cost on badly violated problems
        assert d.scalars["cost"] == pytest.approx(b.cost, rel=1e-5)
        # bonmin's rounded pattern, solved exactly, cannot beat ours
        modes = 1 + np.argmin(np.round(b.binaries), axis=0)
        exact = ref.solve_qp("mpc-mixed-integer", s, prob, modes=modes)
        assert exact.cost >= d.scalars["cost"] * (1 - 1e-9) - 1e-9


@pytest.mark.slow
def test_optimum_matches_bonmin_many():
    s = MpcSettings()
    block = make_mpc("mpc-mixed-integer", s)
    for prob in crossing_problems(s, seed=4, n=12):
        d = run_once(block, prob)
        b = ref.solve_miqp_bonmin(s, prob)
        assert b.success
        assert d.scalars["cost"] == pytest.approx(b.cost, rel=1e-5)
        modes = 1 + np.argmin(np.round(b.binaries), axis=0)
        exact = ref.solve_qp("mpc-mixed-integer", s, prob, modes=modes)
        assert exact.cost >= d.scalars["cost"] * (1 - 1e-9) - 1e-9


def test_mode_rules_follow_eq_20():
    x_s, c = 58.32, 1000.0
    xL = np.zeros(7)
    x = np.array([-2000.0, -100.0, -x_s, 0.0, x_s - 1e-6, x_s, 100.0])
    allowed = allowed_modes(x, xL, x_s, c)
    # behind (mode 1), alongside (2), ahead (2 or 3) -- eq. (20b) does not bound x above
    np.testing.assert_array_equal(allowed[0], [False, True, True, False, False, False, False])
    np.testing.assert_array_equal(allowed[1], [False, False, True, True, True, True, True])
    np.testing.assert_array_equal(allowed[2], [False, False, False, False, False, True, True])
    modes = choose_modes(allowed, 1.5, 7.0)
    np.testing.assert_array_equal(modes, [0, 1, 1, 2, 2, 3, 3])
    # with gamma1 above gamma2 the alongside mode is the cheaper one where allowed
    np.testing.assert_array_equal(choose_modes(allowed, 8.0, 7.0), [0, 1, 2, 2, 2, 2, 2])
    lo = mode_bounds(np.array([1, 2, 3]), 1.5, 7.0, c)
    np.testing.assert_allclose(lo[0], [1.5, 1.5 - c, 1.5 - c])
    np.testing.assert_allclose(lo[1], [7.0 - c, 7.0, 7.0 - c])
    np.testing.assert_allclose(lo[2], [1.5 - c, 1.5 - c, 1.5])


@pytest.mark.parametrize("gamma1, gamma2", [(1.5, 7.0), (8.0, 7.0), (7.0, 7.0)])
@pytest.mark.parametrize("allowed", [(1, 1, 1), (0, 1, 1), (1, 1, 0), (0, 1, 0), (1, 0, 1)])
def test_the_chosen_mode_has_the_least_slack_cost_at_every_y(gamma1, gamma2, allowed):
    """The reduction of the MIQP to one QP: for each step, the mode choose_modes picks has
    a squared-slack cost of its rows (22a-c) (mode_bounds) no larger than any other allowed
    mode's, whatever y the solver ends at; so fixing it loses no optimum."""
    c = 1000.0
    (mode,) = choose_modes(np.array(allowed, dtype=bool)[:, None], gamma1, gamma2)
    y = np.linspace(-1500.0, 20.0, 20001)

    def slack_cost(m: int) -> np.ndarray:
        bounds = mode_bounds(np.array([m]), gamma1, gamma2, c)
        return sum(np.maximum(b[0] - y, 0.0) ** 2 for b in bounds)

    assert allowed[mode - 1]
    for other in (m for m in (1, 2, 3) if allowed[m - 1]):
        assert np.all(slack_cost(mode) <= slack_cost(other) + 1e-9), (mode, other)


def test_big_m_too_small_is_infeasible_and_falls_back():
    s = MpcSettings(big_m=50.0)
    block = make_mpc("mpc-mixed-integer", s)
    # lead 300 m ahead: no mode satisfies eq. (20) with c = 50
    out = block.step(0.0, np.array([0.0, 2.5, 0.0, 0.02, 300.0, 2.5, 20.0]))
    d = block.diagnostics
    assert d.status == "fallback-hold:infeasible"
    assert out[0] == pytest.approx(0.02)
    assert d.scalars["fallbacks"] == 1
