"""commonroad-vehicle-models as plants, and our dynamic single-track FMU against its
single-track model on the same manoeuvre.

The agreement claim: with the same vehicle (parameter set 2, BMW 320i) at mu = 1, a 5 m
lane change in 3 s at 30 m/s (a one-period sine steer of 0.01 rad, up to 0.32 g) gives
the same lateral position within 0.05 m over 5 s (measured: 0.018 m), heading within
2e-3 rad (measured: 8e-4) and lateral acceleration within 0.1 m/s^2 (measured: 0.035).
What remains is model structure, not parameters: commonroad's single-track tyres are linear
(F = mu C_S Fz alpha, no saturation), ours the magic formula with the same slope at zero
slip, whose force bends below the line as slip grows (about 1 % at 0.3 g); and its wheel
angle follows ours through a 10 ms steering servo. At mu = 0.3 the same kind of manoeuvre
needs more than the road gives: ours slides (lateral acceleration capped at mu g), theirs
keeps turning at up to 1.35 mu g, and the paths part by metres.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import testbench
from models import BUILTIN_MODELS
from models.commonroad import TYRE_MU, CommonRoadKS, CommonRoadMB, CommonRoadST
from testbench.core.blocks import Plant
from testbench.core.errors import RunError, ScenarioError
from testbench.fmi.build import find_c_compiler
from testbench.assembly.plants import load_plant

DT = 0.01
A, B = 1.1561957064, 1.4227170936  # vehicle 2: centre of gravity to front / rear axle
G = 9.81


def _lane_change(amplitude: float, period: float):
    """One period of a sine steer: a lane change of about 500 * amplitude m at 30 m/s."""
    return lambda k: amplitude * math.sin(2 * math.pi * k * DT / period) if k * DT < period \
        else 0.0


def _run(plant: Plant, n: int, steering) -> np.ndarray:
    plant.reset()
    rows = [plant.get_outputs()]
    for k in range(n):
        plant.set_inputs(np.array([steering(k)]))
        plant.do_step(k * DT, DT)
        rows.append(plant.get_outputs())
    return np.array(rows)


def _column(plant: Plant, rows: np.ndarray, name: str) -> np.ndarray:
    return rows[:, plant.outputs.index(name)]


needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")


# --- the agreement test ------------------------------------------------------------------

@needs_cc
def test_dynamic_single_track_fmu_agrees_with_commonroad_st_in_the_linear_range():
    steer = _lane_change(0.01, 3.0)
    ours = load_plant("dynamic-single-track", {"mu": 1.0})
    theirs = load_plant("commonroad-st", {"mu": 1.0, "vehicle": 2})
    assert type(ours).__name__ == "FmuPlant"
    a, b = _run(ours, 500, steer), _run(theirs, 500, steer)
    y = _column(ours, a, "y")
    assert y[-1] == pytest.approx(7.5, abs=0.05)  # it is a lane change, 2.5 -> 7.5 m
    for name, tolerance in (("y", 0.05), ("x", 0.01), ("theta", 2e-3), ("beta", 1e-3),
                            ("r", 5e-3), ("ay", 0.1)):
        deviation = np.max(np.abs(_column(ours, a, name) - _column(theirs, b, name)))
        assert deviation <= tolerance, (name, deviation)
    assert np.max(np.abs(_column(ours, a, "ay"))) > 3.0


@needs_cc
def test_at_low_mu_ours_saturates_and_commonroad_st_does_not():
    """A 0.03 rad, 2 s sine steer at mu = 0.3: beyond what the road gives."""
    mu, steer = 0.3, _lane_change(0.03, 2.0)
    ours = load_plant("dynamic-single-track", {"mu": mu})
    theirs = load_plant("commonroad-st", {"mu": mu})
    a, b = _run(ours, 500, steer), _run(theirs, 500, steer)
    ay_ours = np.abs(_column(ours, a, "ay")).max()
    ay_theirs = np.abs(_column(theirs, b, "ay")).max()
    assert 0.9 * mu * G <= ay_ours <= mu * G
    assert ay_theirs > 1.3 * mu * G  # linear tyres: no friction limit
    assert np.max(np.abs(_column(ours, a, "y") - _column(theirs, b, "y"))) > 5.0
    assert np.abs(_column(ours, a, "beta")).max() > np.abs(_column(theirs, b, "beta")).max()


# --- the plants --------------------------------------------------------------------------

def test_registry_entries_are_python_plants_with_their_parameters():
    for name, cls in (("commonroad-ks", CommonRoadKS), ("commonroad-st", CommonRoadST),
                      ("commonroad-mb", CommonRoadMB)):
        spec = BUILTIN_MODELS[name]
        assert spec.twin is cls and not spec.has_fmu and spec.inputs == ("delta",)
        assert spec.outputs[:3] == ("x", "y", "theta")
        assert spec.parameters["vehicle"] == 2.0 and spec.parameters["v"] == 30.0
        plant = load_plant(name, {"l": 4.7, "y0": 1.0})  # l is the scenario's, left out
        assert isinstance(plant, cls) and plant.get_outputs()[1] == 1.0


def test_kinematic_single_track_turns_on_the_kinematic_circle():
    plant = CommonRoadKS({"v": 20.0})
    rows = _run(plant, 300, lambda k: 0.05)
    assert np.all(_column(plant, rows, "v") == 20.0)
    wheel = _column(plant, rows, "delta_wheel")
    assert wheel[-1] == pytest.approx(0.05, abs=1e-12)
    np.testing.assert_allclose(_column(plant, rows, "r")[50:], 20.0 * math.tan(0.05) / (A + B),
                               rtol=1e-9)


def test_steering_servo_is_clipped_to_the_vehicle_rate_limit():
    plant = CommonRoadST()
    wheel = _column(plant, _run(plant, 100, lambda k: 0.3), "delta_wheel")
    rate = np.diff(wheel) / DT
    assert rate.max() == pytest.approx(0.4, rel=1e-9)  # vehicle 2: v_max = 0.4 rad/s
    assert wheel[-1] == pytest.approx(0.3, abs=1e-6)


def test_single_track_switches_to_kinematic_below_0_1_m_s():
    plant = CommonRoadST({"v": 0.05})
    rows = _run(plant, 100, lambda k: 0.1)
    assert np.all(np.isfinite(rows))
    assert _column(plant, rows, "beta")[-1] == pytest.approx(
        math.atan(math.tan(0.1) * B / (A + B)), abs=1e-3)


def test_mu_sets_the_tyre_friction_and_keeps_the_stiffness_per_unit_friction():
    plant = CommonRoadST({"mu": 0.3})
    tyre = plant.vehicle.tire
    assert tyre.p_dy1 == 0.3
    assert -tyre.p_ky1 / tyre.p_dy1 == pytest.approx(21.92 / TYRE_MU, rel=1e-12)
    assert CommonRoadST().vehicle.tire.p_dy1 == TYRE_MU


def test_vehicle_sets_differ_and_bad_choices_are_refused():
    steer = _lane_change(0.01, 3.0)
    ends = {v: _run(CommonRoadST({"vehicle": v}), 300, steer)[-1, 1] for v in (1, 2, 3)}
    assert len({round(e, 3) for e in ends.values()}) == 3
    assert CommonRoadKS({"vehicle": 4}).vehicle.l == 5.1
    with pytest.raises(ScenarioError, match="vehicle 4 has only kinematic parameters"):
        CommonRoadST({"vehicle": 4})
    with pytest.raises(ScenarioError, match="vehicle = 2.5"):
        CommonRoadMB({"vehicle": 2.5})
    with pytest.raises(ScenarioError, match="'mu'"):
        CommonRoadKS({"mu": 0.5})
    with pytest.raises(ScenarioError, match="too long for steer_time_constant"):
        CommonRoadST({"integration_step": 0.01, "steer_time_constant": 0.002})


def test_multi_body_holds_its_speed_rolls_and_agrees_with_the_single_track():
    steer = _lane_change(0.01, 3.0)
    mb, st = CommonRoadMB(), CommonRoadST()
    a, b = _run(mb, 400, steer), _run(st, 400, steer)
    assert np.max(np.abs(_column(mb, a, "v") - 30.0)) < 0.05
    assert 0.01 < np.abs(_column(mb, a, "roll")).max() < 0.1
    assert np.max(np.abs(_column(mb, a, "y") - _column(st, b, "y"))) < 0.4


def test_model_failures_are_run_errors():
    """The multi-body model divides by a wheel speed that reaches zero in a spin."""
    with pytest.raises(RunError, match="commonroad-mb model failed"):
        _run(CommonRoadMB({"mu": 0.3}), 400, lambda k: 0.3)
    with pytest.raises(RunError, match="injected failure"):
        _run(CommonRoadKS({"fail_at_time": 0.1}), 20, lambda k: 0.0)


def test_a_closed_loop_run_on_commonroad_st():
    result = testbench.run(plant="commonroad-st", controller="pid", scenario="lane-change",
                           duration=3.0, record=False)
    assert result.ok and "commonroad-st (Python twin)" in result.plant
    assert {"beta", "r", "ay", "delta_wheel"} <= set(result.signals)
