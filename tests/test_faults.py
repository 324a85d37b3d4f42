"""Faults on purpose: each acts as documented, the same seed gives the same run, and a
controller that raises does not stop the run."""

import math

import numpy as np
import pytest

import testbench
from controllers.pid import Pid, PidSettings
from controllers.reference import LaneReference
from models.kinematic_bicycle import KinematicBicycle
from testbench.core.errors import ScenarioError
from testbench.config.scenario import load_scenario


def _run(faults, controller="pid", scenario="overtake", duration=None, **scenario_changes):
    spec = load_scenario(scenario, duration=duration, values={"faults": faults})
    for key, value in scenario_changes.items():
        setattr(spec, key, value)
    return testbench.run(controller=controller, scenario=spec, record=False)


def test_sensor_noise_is_seeded_and_only_the_controller_sees_it():
    faults = [{"kind": "noise", "signal": "y", "std": 0.2, "seed": 7}]
    a, b = _run(faults), _run(faults)
    other = _run([{**faults[0], "seed": 8}])
    np.testing.assert_array_equal(a.signals["y.measured"], b.signals["y.measured"])
    np.testing.assert_array_equal(a.signals["y"], b.signals["y"])
    assert not np.array_equal(a.signals["y.measured"], other.signals["y.measured"])
    noise = a.signals["y.measured"] - a.signals["y"]
    assert abs(np.std(noise) - 0.2) < 0.02
    assert a.ok and not a.summary.collision


def test_bias_acts_only_inside_its_window():
    r = _run([{"kind": "bias", "signal": "y", "value": 0.5, "start": 2.0, "end": 4.0}])
    t, diff = r.times, r.signals["y.measured"] - r.signals["y"]
    inside = (t >= 2.0) & (t < 4.0)
    np.testing.assert_allclose(diff[inside], 0.5, atol=1e-12)
    assert np.all(diff[~inside] == 0.0)


def test_dropout_holds_the_last_delivered_measurement():
    r = _run([{"kind": "dropout", "signal": "y", "start": 1.0, "end": 2.0}])
    t, seen, y = r.times, r.signals["y.measured"], r.signals["y"]
    window = (t >= 1.0) & (t < 2.0)
    assert np.all(seen[window] == y[np.flatnonzero(t < 1.0)[-1]])
    assert np.all(seen[~window] == y[~window])


def test_measurement_delay_is_whole_base_steps():
    r = _run([{"kind": "delay", "signal": "x", "delay": 0.1}])
    seen, x = r.signals["x.measured"], r.signals["x"]
    np.testing.assert_array_equal(seen[10:], x[:-10])


def test_actuator_saturation_and_stuck_actuator_change_what_the_plant_gets():
    sat = _run([{"kind": "saturation", "signal": "delta", "min": -0.05, "max": 0.05}])
    applied, command = sat.signals["delta.applied"], sat.signals["delta"]
    assert np.all(np.abs(applied) <= 0.05) and np.abs(command).max() > 0.3
    free = _run([])
    assert sat.summary.lane_change_time > free.summary.lane_change_time  # slower on a weak actuator
    stuck = _run([{"kind": "stuck", "signal": "delta", "start": 0.5}])
    held = stuck.signals["delta.applied"][stuck.times >= 0.5]
    assert np.all(held == held[0])
    assert stuck.ok  # the run survives even though the car cannot steer


def test_lead_car_brakes_and_changes_lane():
    r = _run([{"kind": "lead-brake", "at": 3.0, "decel": 4.0, "min_speed": 10.0},
              {"kind": "lead-lane-change", "at": 1.0, "y": 7.5, "duration": 2.0}])
    t, v, y = r.times, r.signals["lead_v"], r.signals["lead_y"]
    assert v[t <= 3.0].min() == 20.0 and v[-1] == 10.0
    i = int(np.flatnonzero(np.isclose(t, 4.0))[0])
    assert r.signals["lead_x"][i] == pytest.approx(50 + 20 * 3 + 20 * 1 - 0.5 * 4 * 1)
    assert y[t <= 1.0].max() == 2.5 and y[-1] == pytest.approx(7.5)


@pytest.mark.parametrize(
    "faults, words",
    [
        ([{"kind": "nosie"}], "faults[0].kind = 'nosie': use one of noise"),
        ([{"kind": "noise", "stdd": 1}], "unknown key 'faults[0].stdd': did you mean 'faults[0].std'?"),
        ([{"kind": "saturation", "min": 1.0, "max": -1.0}], "min = 1.0 is above max = -1.0"),
        ([{"kind": "bias", "start": 3.0, "end": 2.0}], "need 0 <= start < end"),
        ([{"kind": "noise", "signal": "z"}], "acts on signal 'z', which no block provides"),
        ("noise", "must be a list of tables"),
    ],
)
def test_bad_faults_are_refused_before_the_run(faults, words):
    with pytest.raises(ScenarioError) as error:
        _run(faults)
    assert words in str(error.value)


def test_lead_faults_need_a_lead_car():
    with pytest.raises(ScenarioError, match="a lead-car fault needs a lead car"):
        _run([{"kind": "lead-brake"}], scenario="lane-change")


class FailingPid(Pid):
    """The real PID, made to raise between 0.3 and 0.6 s (an injected fault)."""

    def step(self, t, inputs):
        if 0.3 <= t < 0.6:
            raise ZeroDivisionError("injected")
        return super().step(t, inputs)


def test_a_controller_that_raises_is_counted_and_its_output_held():
    from testbench.master.algorithm import simulate

    blocks = [LaneReference(7.5, 0.1), FailingPid(PidSettings())]
    trace = simulate([KinematicBicycle()], blocks, duration=1.0, base_step=0.01)
    assert trace.failure is None and trace.last_tick == 100
    calls = trace.calls["pid"]
    assert calls.errors == 3 and "ZeroDivisionError: injected" in calls.last_error
    delta = trace.signal("delta")
    assert np.all(delta[20:60] == delta[20])  # held from the last good call at 0.2 s
    assert delta[60] != delta[20]  # and back to work at 0.6 s
    assert math.isfinite(delta[-1])


CONTROLLERS = ["pid", "mpc-straight", "mpc-sloped", "mpc-mixed-integer", "mpc-elliptical"]
FAULTS = {
    "noise": {"kind": "noise", "signal": "y", "std": 0.05, "seed": 3},
    "bias": {"kind": "bias", "signal": "y", "value": 0.3},
    "dropout": {"kind": "dropout", "signal": "y", "probability": 0.5, "seed": 3},
    "delay": {"kind": "delay", "signal": "y", "delay": 0.1},
    "saturation": {"kind": "saturation", "signal": "delta", "min": -0.02, "max": 0.02},
    "stuck": {"kind": "stuck", "signal": "delta", "start": 3.0, "end": 3.5},
    "lead-brake": {"kind": "lead-brake", "at": 2.0, "decel": 3.0, "min_speed": 10.0},
    "lead-lane-change": {"kind": "lead-lane-change", "at": 1.0, "y": 4.0, "duration": 2.0},
}
MILD = {"noise", "bias", "dropout", "lead-brake"}


def expected_effect(fault: dict, t: np.ndarray, true: np.ndarray) -> np.ndarray:
    """What the fault makes of its signal, computed here from the fault's definition (the
    lead-car manoeuvres: the lead car's own column, from the lead car's start values)."""
    kind, n = fault["kind"], len(t)
    if kind == "noise":
        return true + fault["std"] * np.random.default_rng(fault["seed"]).standard_normal(n)
    if kind == "bias":
        return true + fault["value"]
    if kind == "dropout":
        lost = np.random.default_rng(fault["seed"]).random(n) < fault["probability"]
        seen = true.copy()
        for k in range(1, n):
            if lost[k]:
                seen[k] = seen[k - 1]
        return seen
    if kind == "delay":
        ticks = round(fault["delay"] / 0.01)
        return true[np.maximum(np.arange(n) - ticks, 0)]
    if kind == "saturation":
        return np.clip(true, fault["min"], fault["max"])
    if kind == "stuck":  # the value at its start, held until its end, then released
        window = (t >= fault["start"]) & (t < fault["end"])
        return np.where(window, true[np.flatnonzero(window)[0]], true)
    if kind == "lead-brake":  # the lead car's speed: 20 m/s, braking from `at` to min_speed
        return np.maximum(20.0 - fault["decel"] * np.maximum(t - fault["at"], 0.0),
                          fault["min_speed"])
    s = np.clip((t - fault["at"]) / fault["duration"], 0.0, 1.0)  # lead-lane-change: lead_y
    return 2.5 + (fault["y"] - 2.5) * 0.5 * (1.0 - np.cos(np.pi * s))


def faulted_column(fault: dict) -> tuple[str, str]:
    """The trace columns of the faulted value and of the true one."""
    if fault["kind"] == "lead-brake":
        return "lead_v", "lead_v"
    if fault["kind"] == "lead-lane-change":
        return "lead_y", "lead_y"
    stage = "applied" if fault["signal"] == "delta" else "measured"
    return f"{fault['signal']}.{stage}", fault["signal"]


@pytest.fixture(scope="module")
def fault_free():
    return {c: _run([], controller=c) for c in CONTROLLERS}


@pytest.mark.parametrize("fault", list(FAULTS))
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_every_fault_acts_exactly_as_defined_under_every_controller(controller, fault,
                                                                    fault_free):
    """The faulted column is the hand-computed function of the true one, the plant drives
    the applied angle, the run is the fault-free one until the fault first acts, and the
    run survives (no call raised, every signal finite)."""
    definition = FAULTS[fault]
    r = _run([definition], controller=controller)
    s = r.summary
    assert r.ok and s.controller_errors == 0, (s.failure, s.last_controller_error)
    assert all(np.isfinite(v).all() for v in r.signals.values())
    column, true = faulted_column(definition)
    np.testing.assert_allclose(r.signals[column], expected_effect(definition, r.times,
                                                                  r.signals[true]),
                               rtol=0, atol=1e-12)
    if definition.get("signal") == "delta":  # the plant steered by the applied angle
        _assert_the_plant_drove(r, r.signals["delta.applied"])
    base = fault_free[controller]
    first = int(np.flatnonzero(r.signals[column] != base.signals[true])[0])
    # until the fault first changes its value, the run is the fault-free one, bit for bit
    for name in ("x", "y", "theta"):
        np.testing.assert_array_equal(r.signals[name][:first + 1], base.signals[name][:first + 1])
    np.testing.assert_array_equal(r.signals["delta"][:first], base.signals["delta"][:first])
    if fault in MILD:  # small sensor errors, a braking lead car: still no collision
        assert not s.collision, s.min_clearance


def _assert_the_plant_drove(r, delta: np.ndarray) -> None:
    """The bicycle's path with ``delta`` as its input, from the analytic solution of each
    0.01 s step at constant steering: an arc turning by h = v tan(delta) / l * dt, whose
    chord v dt sinc(h / 2) points along the mean heading."""
    x, y, theta = r.signals["x"], r.signals["y"], r.signals["theta"]
    h = 30.0 * np.tan(delta[:-1]) / 4.7 * 0.01
    np.testing.assert_allclose(np.diff(theta), h, rtol=0, atol=1e-12)
    chord, heading = 30.0 * 0.01 * np.sinc(h / (2 * np.pi)), theta[:-1] + h / 2
    np.testing.assert_allclose(np.diff(x), chord * np.cos(heading), rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.diff(y), chord * np.sin(heading), rtol=0, atol=1e-9)


ZERO_SIZE = [  # each kind with nothing to do: the run must be the fault-free one
    {"kind": "noise", "signal": "y", "std": 0.0, "seed": 5},
    {"kind": "bias", "signal": "y", "value": 0.0},
    {"kind": "dropout", "signal": "y", "probability": 0.0, "seed": 5},
    {"kind": "delay", "signal": "y", "delay": 0.0},
    {"kind": "saturation", "signal": "delta", "min": -10.0, "max": 10.0},
    {"kind": "stuck", "signal": "delta", "start": 100.0},
    {"kind": "lead-brake", "at": 2.0, "decel": 3.0, "min_speed": 20.0},
    {"kind": "lead-lane-change", "at": 1.0, "y": 2.5, "duration": 2.0},
]


@pytest.mark.parametrize("controller", ["pid", "mpc-sloped"])
@pytest.mark.parametrize("fault", ZERO_SIZE, ids=[f["kind"] for f in ZERO_SIZE])
def test_a_zero_size_fault_reproduces_the_fault_free_run_bit_for_bit(fault, controller,
                                                                     fault_free):
    """A sensor fault makes the blocks read a copy of the bus: outputs of a block (the
    reference's y_ref) must reach the blocks after it in the same tick through that copy."""
    r, base = _run([fault], controller=controller), fault_free[controller]
    for name, values in base.signals.items():
        np.testing.assert_array_equal(r.signals[name], values, err_msg=name)
    if "signal" in fault:
        column, true = faulted_column(fault)
        np.testing.assert_array_equal(r.signals[column], r.signals[true])


FIRST_CALL = {  # (fault, y the PID measures at t = 0): the overtake starts at y = 2.5
    "none": ([], 2.5),
    "bias": ([{"kind": "bias", "signal": "y", "value": 4.0}], 6.5),
    "noise": ([{"kind": "noise", "signal": "y", "std": 1.0, "seed": 11}],
              2.5 + float(np.random.default_rng(11).standard_normal())),
}


@pytest.mark.parametrize("case", list(FIRST_CALL))
def test_the_pids_first_command_is_the_hand_computed_one_on_the_measured_y(case):
    """delta = kc e + ki e T at the first call (no derivative yet), e = y_ref - y measured,
    y_ref = 7.5 from the first tick (the lead car starts inside x_s), clipped to pi/8."""
    faults, y = FIRST_CALL[case]
    r = _run(faults)
    e = 7.5 - y
    expected = min(max(0.13 * e + 0.001 * e * 0.1, -math.pi / 8), math.pi / 8)
    assert r.signals["y_ref"][0] == 7.5
    assert r.signals["delta"][0] == pytest.approx(expected, rel=1e-12)
    assert r.signals["delta"][9] == r.signals["delta"][0]  # held until the next call


def test_a_measurement_delay_destabilises_the_papers_pid_but_not_the_mpc():
    """The paper's gains keep 24 degrees of phase margin in the 0.1 s loop (testbench tune
    pid); 0.1 s of delay costs about 46 degrees at their 8 rad/s crossover."""
    delay = [FAULTS["delay"]]
    pid = _run(delay, controller="pid")
    assert pid.ok and pid.summary.collision and pid.signals["y"].max() > 10.0  # off the road
    mpc = _run(delay, controller="mpc-sloped")
    assert mpc.ok and not mpc.summary.collision and mpc.summary.min_clearance > 1.0
