"""MPC settings, the factory and the block interface."""

import math

import numpy as np
import pytest

from controllers.mpc import FORMULATIONS, MpcSettings, greibe_distance, make_mpc
from testbench.core.blocks import DiscreteBlock, Diagnostics
from testbench.core.errors import ScenarioError


def test_greibe_takes_kmh():
    # eq. (1) with v in km/h: 108^2 / (250 * 0.8)
    assert greibe_distance(30.0, 0.8) == pytest.approx(58.32)
    assert MpcSettings().x_safety == pytest.approx(58.32)
    assert MpcSettings(x_s=40.0).x_safety == 40.0
    assert MpcSettings(friction=0.1).x_safety == pytest.approx(466.56)
    with pytest.raises(ScenarioError, match="friction"):
        greibe_distance(30.0, 0.0)


def test_defaults_are_the_overtake_of_fig_10():
    s = MpcSettings()
    assert (s.N, s.T, s.q, s.slack_weight, s.v, s.l, s.y_ref) == (15, 0.3, 1.0, 1e5, 30.0, 4.7, 2.5)
    assert s.delta_max == pytest.approx(math.pi / 8)
    assert s.delta_rate_max == 0.05
    assert (s.y_min, s.y_max) == (1.5, 8.5)
    assert s.theta_max == pytest.approx(math.pi / 4)
    assert (s.y_s, s.slope_deg, s.big_m) == (4.5, 22.5, 1000.0)
    assert s.call_period == 0.3
    lc = MpcSettings.lane_change()
    assert (lc.N, lc.T, lc.y_ref) == (10, 0.1, 7.5)
    assert lc.delta_rate_max is None and lc.y_min is None and lc.y_max is None
    assert lc.theta_max is None and lc.delta_max == pytest.approx(math.pi / 8)


@pytest.mark.parametrize("name", FORMULATIONS)
def test_blocks_satisfy_the_protocol(name):
    block = make_mpc(name, MpcSettings())
    assert isinstance(block, DiscreteBlock)
    assert block.name == name
    assert block.period == 0.3
    assert block.outputs == ("delta",)
    assert block.inputs[:4] == ("x", "y", "theta", "delta")
    if name != "mpc":
        assert block.inputs == ("x", "y", "theta", "delta", "lead_x", "lead_y", "lead_v")
    assert block.diagnostics is None
    out = block.step(0.0, np.array([0.0, 2.5, 0.0, 0.0, 50.0, 2.5, 20.0])[: len(block.inputs)])
    assert out.shape == (1,) and math.isfinite(out[0])
    d = block.diagnostics
    assert isinstance(d, Diagnostics)
    for key in ("solve_time", "iterations", "cost", "max_slack", "fallbacks"):
        assert key in d.scalars
    assert d.arrays["prediction"].shape == (16, 4)  # rows (t, x, y, theta)
    if name == "mpc":
        assert "keep_out" not in d.arrays
    else:
        assert d.arrays["keep_out"].shape[1] == 2  # rows (x, y)
    block.reset()
    assert block.diagnostics is None


def test_period_setting():
    assert make_mpc("mpc-sloped", MpcSettings(period=0.1)).period == 0.1


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"N": 0}, "N"),
        ({"N": 2.5}, "N"),
        ({"T": 0.0}, "T"),
        ({"T": -0.1}, "T"),
        ({"y_min": 9.0}, "y_min"),
        ({"slope_deg": 0.0}, "slope_deg"),
        ({"slope_deg": 120.0}, "slope_deg"),
        ({"delta_max": -1.0}, "delta_max"),
        ({"slack_weight": 0.0}, "slack_weight"),
        ({"q": float("nan")}, "q"),
        ({"period": 0.0}, "period"),
    ],
)
def test_bad_settings_name_the_field(changes, field):
    with pytest.raises(ScenarioError, match=field) as info:
        make_mpc("mpc-sloped", MpcSettings(**changes))
    assert "\n" not in str(info.value)


def test_unknown_name_lists_the_formulations():
    with pytest.raises(ScenarioError, match="mpc-elliptical"):
        make_mpc("mpc-eliptical", MpcSettings())


def test_each_formulation_gets_its_own_settings_from_the_shared_table():
    from controllers.mpc import SETTINGS
    from controllers.mpc.settings import DynamicSettings, EllipticalSettings, OcpSettings

    table = MpcSettings(N=12, sqp_tol=1e-6, slope_deg=30.0)
    assert not hasattr(make_mpc("mpc", table).settings, "x_s")
    sloped = make_mpc("mpc-sloped", table)
    assert type(sloped.settings) is DynamicSettings and sloped.settings.slope_deg == 30.0
    assert not hasattr(sloped.settings, "sqp_tol") and sloped.settings.N == 12
    assert make_mpc("mpc-elliptical", table).settings.sqp_tol == 1e-6
    assert SETTINGS["mpc"] is OcpSettings and SETTINGS["mpc-elliptical"] is EllipticalSettings
