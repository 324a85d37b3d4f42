"""mpc-elliptical: the sequential convex programme finds KKT points of the NLP of eq. (17).

Checked against ipopt on the same NLP (states as variables, explicit slacks): started at
the controller's answer, ipopt must stay there (a KKT point); started from the controller's
own warm start, it must reach the same local optimum.
"""


import numpy as np
import pytest

import controllers.mpc.qp as ocp
from controllers.mpc import MpcSettings, make_mpc
from oracles import mpc_reference as ref


def overtake_calls(s: MpcSettings, n_calls: int):
    """The controller stepped along an open-loop state sequence (its own linear model)."""
    block = make_mpc("mpc-elliptical", s)
    x, y, th, d, lead_x = 0.0, 2.5, 0.0, 0.0, 50.0
    for k in range(n_calls):
        t = k * s.T
        warm = block.shifted_plan(t)
        block.step(t, np.array([x, y, th, d, lead_x, 2.5, 20.0]))
        yield ref.Problem(x, y, th, d, (lead_x, 2.5, 20.0)), block.diagnostics, warm
        d = float(block.diagnostics.arrays["plan"][0])
        x, y, th = x + s.v * s.T, y + s.v * s.T * th, th + s.v / s.l * s.T * d
        lead_x += 20.0 * s.T


def test_answers_are_kkt_points_of_the_nlp():
    s = MpcSettings()
    for k, (prob, d, warm) in enumerate(overtake_calls(s, 40)):
        if k % 3:
            continue
        assert d.status in ("ok", "slack"), d.status
        r = ref.solve_nlp("mpc-elliptical", s, prob, u_guess=d.arrays["plan"])
        assert r.success
        assert d.scalars["cost"] == pytest.approx(r.cost, rel=1e-6, abs=1e-6)
        assert d.arrays["plan"][0] == pytest.approx(r.u[0], abs=1e-5)


def test_same_local_optimum_as_ipopt_from_the_warm_start():
    s = MpcSettings()
    for k, (prob, d, warm) in enumerate(overtake_calls(s, 40)):
        if k % 4 or warm is None:
            continue
        r = ref.solve_nlp("mpc-elliptical", s, prob, u_guess=warm)
        assert r.success
        assert d.scalars["cost"] == pytest.approx(r.cost, rel=1e-6, abs=1e-6)


def test_iterates_never_increase_the_cost(monkeypatch):
    """Majorise-minimise: the true eq. (15) cost of every iterate is non-increasing."""
    s = MpcSettings()
    block = make_mpc("mpc-elliptical", s)
    iterates = []
    original = ocp.HorizonQP.solve

    def spy(self, f, bu, bl, rho=None):
        result = original(self, f, bu, bl, rho)
        iterates.append(result.u.copy())
        return result

    monkeypatch.setattr(ocp.HorizonQP, "solve", spy)
    state = (0.0, 2.5, 0.0, 0.0, 50.0, 2.5, 20.0)
    block.step(0.0, np.array(state))
    m, x_s = block.model, block.x_s

    def true_cost(u):
        y = 2.5 + m.Gy @ u
        th = m.Gth @ u
        dx = (m.kvT - (50.0 + 20.0 * m.k * s.T)) / x_s
        slacks = block.box_slacks(y, th)
        slacks.append(np.maximum(1.0 - dx**2 - ((y - 2.5) / s.y_s) ** 2, 0.0))
        return block.paper_cost(y, slacks)[0]

    costs = [true_cost(u) for u in iterates]
    assert len(costs) >= 2
    assert all(b <= a * (1 + 1e-12) + 1e-9 for a, b in zip(costs, costs[1:]))
    assert costs[-1] == pytest.approx(block.diagnostics.scalars["cost"], rel=1e-9)


def test_passes_on_the_side_with_room():
    s = MpcSettings()
    block = make_mpc("mpc-elliptical", s)
    block.step(0.0, np.array([0.0, 2.5, 0.0, 0.0, 50.0, 2.5, 20.0]))
    y = block.diagnostics.arrays["prediction"][:, 2]
    assert y[-1] > 2.5 + 1.0  # moving left, away from the road edge
    # a lead in the left lane is passed on the right
    block.reset()
    block.step(0.0, np.array([0.0, 7.5, 0.0, 0.0, 50.0, 7.5, 20.0]))
    assert block.diagnostics.arrays["prediction"][-1, 2] < 7.5 - 1.0


def test_far_lead_is_the_plain_qp():
    s = MpcSettings()
    ell = make_mpc("mpc-elliptical", s)
    plain = make_mpc("mpc", s)
    state = np.array([0.0, 3.5, 0.02, 0.01, 500.0, 2.5, 20.0])
    ell.step(0.0, state)
    plain.step(0.0, state[:4])
    np.testing.assert_allclose(ell.diagnostics.arrays["plan"], plain.diagnostics.arrays["plan"],
                               atol=1e-9)
    assert ell.diagnostics.scalars["qp_solves"] <= 2
    assert np.isnan(ell.diagnostics.arrays["keep_out_bound"][:, 1]).all()
