"""End to end: a closed-loop run of the built-in FMU under PID, its recording and summary."""

import json

import numpy as np
import pytest

import testbench
from testbench.recording import read_recording


@pytest.fixture(scope="module")
def overtake(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "overtake-pid.rrd"
    return testbench.run(controller="pid", scenario="overtake", out=out)


def test_pid_overtakes_the_lead_car_and_comes_back(overtake):
    r = overtake
    assert r.ok and r.plant == "kinematic-bicycle (FMU, FMI 3.0)"
    y, x, lead_x = r.signals["y"], r.signals["x"], r.signals["lead_x"]
    # at the start the lead car is 50 m ahead, closer than x_s = 58.3 m: PID is sent left at once
    assert r.signals["y_ref"][0] == 7.5
    beside = np.flatnonzero(np.abs(x - lead_x) < 4.7)
    assert len(beside) and np.all(y[beside] > 6.5)  # in the left lane while alongside
    assert not r.summary.collision and r.summary.min_clearance > 2.0
    # once 58.3 m ahead it returns to the right lane
    assert r.signals["y_ref"][-1] == 2.5 and abs(y[-1] - 2.5) < 0.5
    assert r.summary.controller_timing.calls == 120
    assert np.all(np.abs(r.signals["delta"]) <= np.pi / 8 + 1e-12)


def test_recording_holds_every_signal_on_every_tick(overtake):
    data = read_recording(overtake.recording)
    for name in ("x", "y", "theta", "delta", "y_ref", "lead_x", "lead_y"):
        times, values = data[f"signals/{name}"]
        assert len(times) == 1201
        np.testing.assert_array_equal(values, overtake.signals[name])
        np.testing.assert_allclose(times, overtake.times)


def test_summary_json_sits_beside_the_recording(overtake):
    saved = json.loads(overtake.summary_path.read_text())
    assert overtake.summary_path.name == "overtake-pid.summary.json"
    assert saved["collision"] is False and saved["completed"] is True
    assert saved["min_clearance"] == pytest.approx(overtake.summary.min_clearance)
    assert saved["controller_timing"]["calls"] == 120


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_fmu_and_python_twin_agree_over_a_closed_loop_run(fmi_version):
    fmu = testbench.run(controller="pid", scenario="overtake", record=False,
                        overrides=[f"plant.fmi_version={fmi_version}"])
    twin = testbench.run(controller="pid", scenario="overtake", record=False,
                         overrides=["plant.implementation=\"python\""])
    assert fmu.plant.startswith("kinematic-bicycle (FMU") and twin.plant.endswith("(Python twin)")
    for name in ("x", "y", "theta", "delta"):
        np.testing.assert_allclose(fmu.signals[name], twin.signals[name], rtol=0, atol=1e-9)


def test_plant_parameters_and_duration_are_set_from_the_command_line():
    r = testbench.run(controller="pid", scenario="lane-change", record=False,
                      overrides=["plant.v=25"], duration=1.0)
    assert r.times[-1] == 1.0 and len(r.times) == 101
    assert r.signals["x"][-1] == pytest.approx(25.0 * 1.0, rel=0.05)


def test_pid_lane_change_reaches_the_left_lane():
    r = testbench.run(controller="pid", scenario="lane-change", record=False)
    assert r.summary.lane_change_time is not None and r.summary.lane_change_time < 1.0
    assert abs(r.signals["y"][-1] - 7.5) < 0.25
    assert r.summary.overshoot < 0.5


def test_open_loop_plays_back_its_signal():
    r = testbench.run(controller="none", scenario="lane-change", record=False,
                      overrides=["open_loop.times=[0.0, 1.0]", "open_loop.values=[0.0, 0.01]"])
    expected = np.interp(r.times[:-1], [0.0, 1.0], [0.0, 0.01])
    np.testing.assert_allclose(r.signals["delta"][:-1], expected, atol=1e-15)
    assert r.signals["y"][-1] > 2.5  # a left turn moves the car left


def test_a_plant_failure_midway_keeps_recording_and_summary(tmp_path):
    out = tmp_path / "fail.rrd"
    r = testbench.run(controller="pid", scenario="overtake", out=out,
                      overrides=["plant.fail_at_time=7.3"])
    assert not r.ok and "t = 7.3" in r.failure
    assert r.times[-1] == pytest.approx(7.3)
    saved = json.loads(r.summary_path.read_text())
    assert saved["completed"] is False and "7.3" in saved["failure"]
    times, _ = read_recording(out)["signals/y"]
    assert len(times) == 731 and times[-1] == pytest.approx(7.3)


def test_a_steering_actuator_from_the_scenario_lags_the_command():
    r = testbench.run(controller="pid", scenario="lane-change", record=False,
                      overrides=["plant.actuator.tau=0.1", "plant.actuator.dead_time=0.05"])
    command, actual = r.signals["delta"], r.signals["delta_actual"]
    assert np.all(actual[:5] == 0.0) and command[0] > 0.3  # dead time: nothing for 0.05 s
    assert 0 < actual[10] < command[0]  # then a first-order lag towards the command
    ideal = testbench.run(controller="pid", scenario="lane-change", record=False)
    assert r.summary.lane_change_time > ideal.summary.lane_change_time


@pytest.mark.parametrize("solver, tolerance", [("rk4", 1e-9), ("cvode", 1e-4)])
def test_model_exchange_through_the_scenario_matches_co_simulation(solver, tolerance):
    cs = testbench.run(controller="pid", scenario="lane-change", record=False)
    me = testbench.run(controller="pid", scenario="lane-change", record=False,
                       overrides=['plant.interface="me"', f'plant.solver="{solver}"'])
    assert me.plant.endswith(f"model exchange, {solver})")
    np.testing.assert_allclose(me.signals["y"], cs.signals["y"], rtol=0, atol=tolerance)


def test_an_fmu_reused_across_runs_gives_the_same_numbers_as_a_fresh_one():
    from testbench.assembly import plants

    def overtake(*overrides):
        return testbench.run(controller="pid", scenario="overtake", record=False,
                             overrides=list(overrides))

    plants.FMU_POOL.clear()
    fresh = overtake()
    assert plants.FMU_POOL.idle_count() == 1  # kept for the next run
    slower = overtake("plant.v=25", "plant.y0=3.0")  # the same instance, other parameters
    again = overtake()  # back to the defaults: reset restores every start value
    assert slower.signals["y"][0] == 3.0 and slower.signals["x"][-1] < fresh.signals["x"][-1]
    for name in ("x", "y", "theta", "delta"):
        np.testing.assert_array_equal(again.signals[name], fresh.signals[name])
    with pytest.raises(testbench.ScenarioError, match="unknown parameter 'vv'"):
        overtake("plant.vv=3")
    failed = overtake("plant.fail_at_time=1.0")
    assert not failed.ok and plants.FMU_POOL.idle_count() == 0  # not kept
    np.testing.assert_array_equal(overtake().signals["y"], fresh.signals["y"])
