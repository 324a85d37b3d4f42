"""A failing solve never raises out of step: shifted plan, else hold; counted and reported."""

import math

import numpy as np
import pytest

from controllers.mpc import FORMULATIONS, MpcSettings, make_mpc

NEAR = np.array([0.0, 2.5, 0.0, 0.0, 40.0, 2.5, 20.0])


def test_infeasible_then_shift_then_recover():
    s = MpcSettings(big_m=100.0)  # valid for |x - xL| up to about 40 m
    block = make_mpc("mpc-mixed-integer", s)
    block.step(0.0, NEAR)
    d = block.diagnostics
    assert d.status in ("ok", "slack") and d.scalars["fallbacks"] == 0
    plan = d.arrays["plan"].copy()
    far = NEAR.copy()
    far[4] = 400.0  # the lead jumps far ahead: no binary satisfies eq. (20)
    out = block.step(s.T, far)
    d = block.diagnostics
    assert d.status == "fallback-shift:infeasible"
    assert out[0] == pytest.approx(plan[1])
    assert d.scalars["fallbacks"] == 1
    assert math.isnan(d.scalars["cost"])
    np.testing.assert_allclose(d.arrays["plan"], np.append(plan[1:], plan[-1]))
    out = block.step(2 * s.T, far)
    assert out[0] == pytest.approx(plan[2])
    assert block.diagnostics.scalars["fallbacks"] == 2
    block.step(3 * s.T, NEAR)
    assert block.diagnostics.status in ("ok", "slack")
    assert block.diagnostics.scalars["fallbacks"] == 2
    block.reset()
    block.step(0.0, NEAR)
    assert block.diagnostics.scalars["fallbacks"] == 0


def test_shifted_plan_runs_out_into_its_last_input():
    s = MpcSettings(N=3, big_m=100.0)
    block = make_mpc("mpc-mixed-integer", s)
    block.step(0.0, NEAR)
    plan = block.diagnostics.arrays["plan"].copy()
    far = NEAR.copy()
    far[4] = 400.0
    assert block.step(10 * s.T, far)[0] == pytest.approx(plan[-1])


@pytest.mark.parametrize("name", FORMULATIONS)
def test_solver_exception_is_caught(name, monkeypatch):
    block = make_mpc(name, MpcSettings())
    inputs = NEAR[: len(block.inputs)].copy()
    inputs[3] = 0.5  # applied input beyond delta_max: the hold is clipped to the limit

    def broken(*args, **kwargs):
        raise RuntimeError("solver exploded")

    monkeypatch.setattr(block.qp, "solve", broken)
    out = block.step(0.0, inputs)
    d = block.diagnostics
    assert d.status == "fallback-hold:error:RuntimeError"
    assert out[0] == pytest.approx(math.pi / 8)
    assert d.scalars["fallbacks"] == 1


def test_iteration_limit_counts_as_failure():
    block = make_mpc("mpc-straight", MpcSettings(qp_iter_limit=1))
    block.step(0.0, NEAR)
    assert block.diagnostics.status == "fallback-hold:iteration_limit"
    assert block.diagnostics.scalars["fallbacks"] == 1


def test_bad_state_is_not_solved():
    block = make_mpc("mpc-sloped", MpcSettings())
    bad = NEAR.copy()
    bad[1] = math.nan
    out = block.step(0.0, bad)
    assert block.diagnostics.status == "fallback-hold:bad_input"
    assert out[0] == 0.0


def test_missing_lead_means_no_keep_out():
    s = MpcSettings()
    block = make_mpc("mpc-straight", s)
    plain = make_mpc("mpc", s)
    no_lead = NEAR.copy()
    no_lead[4:] = math.nan
    block.step(0.0, no_lead)
    plain.step(0.0, NEAR[:4])
    assert block.diagnostics.status == "ok"
    np.testing.assert_allclose(block.diagnostics.arrays["plan"], plain.diagnostics.arrays["plan"],
                               atol=1e-12)
    assert "keep_out" not in block.diagnostics.arrays
