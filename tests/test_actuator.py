"""The steering actuator: ideal when zero, exact dead time, rate limit and lag, their order."""

from __future__ import annotations

import math

import numpy as np
import pytest

from models.actuator import ActuatorSettings, SteeringActuator, wrap_with_actuator
from models.dynamic_single_track import DynamicSingleTrack
from models.kinematic_bicycle import KinematicBicycle
from models.lead_vehicle import LeadVehicle
from testbench.core.blocks import Plant
from testbench.core.errors import ScenarioError
from testbench.fmi.build import find_c_compiler
from testbench.assembly.plants import load_plant

DT = 0.01


class Recorder:
    """A Plant that only remembers the inputs it was stepped with."""

    name = "probe"
    period = DT
    inputs = ("delta", "other")
    outputs = ("seen",)

    def __init__(self) -> None:
        self.seen: list[tuple[float, ...]] = []

    def reset(self) -> None:
        self.seen = []

    def set_inputs(self, values: np.ndarray) -> None:
        self._values = tuple(float(v) for v in values)

    def do_step(self, t: float, dt: float) -> None:
        self.seen.append(self._values)

    def get_outputs(self) -> np.ndarray:
        return np.array([self.seen[-1][0] if self.seen else 0.0])

    def close(self) -> None:
        pass


def _drive(plant: Plant, commands, other: float = 7.0) -> np.ndarray:
    """Step ``plant`` with the command sequence; rows of outputs after each step."""
    plant.reset()
    rows = []
    for k, command in enumerate(commands):
        plant.set_inputs(np.array([command, other]))
        plant.do_step(k * DT, DT)
        rows.append(plant.get_outputs())
    return np.array(rows)


def _wheel_seen(settings: ActuatorSettings, commands) -> tuple[np.ndarray, np.ndarray]:
    probe = Recorder()
    act = SteeringActuator(probe, settings)
    rows = _drive(act, commands)
    return np.array([s[0] for s in probe.seen]), rows[:, -1]


def test_ideal_actuator_is_transparent():
    commands = 0.05 * np.sin(np.arange(300) * 0.07)
    seen, actual = _wheel_seen(ActuatorSettings(), commands)
    assert np.array_equal(seen, commands) and np.array_equal(actual, commands)
    wrapped = wrap_with_actuator(KinematicBicycle(), ActuatorSettings())
    assert wrapped.outputs == ("x", "y", "theta", "delta_actual")
    bare = _drive_single(KinematicBicycle(), commands)
    assert np.array_equal(bare, _drive_single(wrapped, commands)[:, :3])


def _drive_single(plant: Plant, commands) -> np.ndarray:
    plant.reset()
    rows = []
    for k, command in enumerate(commands):
        plant.set_inputs(np.array([command]))
        plant.do_step(k * DT, DT)
        rows.append(plant.get_outputs())
    return np.array(rows)


def test_dead_time_delays_by_whole_steps_and_other_inputs_pass():
    commands = np.arange(1, 21, dtype=float)
    probe = Recorder()
    act = SteeringActuator(probe, ActuatorSettings(dead_time=0.03))
    _drive(act, commands)
    seen = np.array(probe.seen)
    assert np.array_equal(seen[:3, 0], [0.0, 0.0, 0.0])
    assert np.array_equal(seen[3:, 0], commands[:-3])
    assert np.all(seen[:, 1] == 7.0)


def test_rate_limit_ramps_at_rate_max():
    seen, actual = _wheel_seen(ActuatorSettings(rate_max=0.5), [0.1] * 30 + [-0.1] * 50)
    np.testing.assert_allclose(seen[:20], 0.005 * np.arange(1, 21), rtol=0, atol=1e-15)
    assert np.all(seen[19:30] == pytest.approx(0.1))
    np.testing.assert_allclose(np.diff(seen[30:70]), -0.005, rtol=0, atol=1e-15)
    assert seen[-1] == pytest.approx(-0.1) and np.array_equal(seen, actual)


def test_lag_is_the_exact_first_order_step_response():
    tau = 0.2
    seen, actual = _wheel_seen(ActuatorSettings(tau=tau), [0.1] * 100)
    t_end = DT * np.arange(1, 101)
    np.testing.assert_allclose(actual, 0.1 * (1 - np.exp(-t_end / tau)), rtol=1e-13, atol=0)
    # The plant sees the mean over each step: the integral of the response divided by dt.
    integral = 0.1 * (t_end - tau * (1 - np.exp(-t_end / tau)))
    mean = np.diff(np.concatenate([[0.0], integral])) / DT
    np.testing.assert_allclose(seen, mean, rtol=1e-11, atol=1e-16)


def test_order_is_dead_time_then_rate_limit_then_lag():
    """Dead time 0.05 s, rate 0.5 rad/s, lag 0.1 s on a step of 0.1 rad at t = 0."""
    settings = ActuatorSettings(tau=0.1, rate_max=0.5, dead_time=0.05)
    commands = [0.1] * 80
    _, actual = _wheel_seen(settings, commands)
    # By hand: nothing for 5 steps, then the lag of the ramp 0.005, 0.010, ... 0.1.
    step, decay = 0.5 * DT, math.exp(-DT / 0.1)
    wheel, limited, expected = 0.0, 0.0, []
    for delayed in [0.0] * 5 + commands[:-5]:
        limited += max(-step, min(step, delayed - limited))
        wheel = limited + (wheel - limited) * decay
        expected.append(wheel)
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-17)
    assert np.all(actual[:5] == 0.0) and actual[5] > 0.0
    # The rate limit is nonlinear, so the order matters: lag first gives another response.
    lagged, limited, swapped = 0.0, 0.0, []
    for delayed in [0.0] * 5 + commands[:-5]:
        lagged = delayed + (lagged - delayed) * decay
        limited += max(-step, min(step, lagged - limited))
        swapped.append(limited)
    assert np.max(np.abs(np.array(swapped) - actual)) > 1e-2


def test_reset_empties_the_queue_and_straightens_the_wheel():
    act = SteeringActuator(Recorder(), ActuatorSettings(tau=0.05, rate_max=2.0, dead_time=0.02))
    first = _drive(act, [0.1] * 40)
    again = _drive(act, [0.1] * 40)
    assert np.array_equal(first, again)


@pytest.mark.parametrize("table, words", [
    ({"tau": -0.1}, "plant.actuator.tau = -0.1"),
    ({"rate_max": 0.0}, "rate_max = 0.0"),
    ({"rate_max": "fast"}, "expected a number"),
    ({"dead_time": math.inf}, "dead_time = inf"),
    ({"dead_time": 0.015}, "whole multiple of the plant period 0.01 s"),
    ({"tua": 0.1}, "did you mean 'tau'"),
    ({"tau": True}, "expected a number"),
])
def test_bad_settings_are_one_line_scenario_errors(table, words):
    with pytest.raises(ScenarioError) as info:
        wrap_with_actuator(KinematicBicycle(), table)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_table_form_and_none_rate():
    wrapped = wrap_with_actuator(KinematicBicycle(), {"tau": 0.05, "rate_max": "none",
                                                      "dead_time": 0.02})
    assert wrapped.settings == ActuatorSettings(tau=0.05, rate_max=None, dead_time=0.02)
    assert not wrapped.settings.ideal and ActuatorSettings().ideal


def test_a_plant_without_delta_cannot_take_an_actuator():
    with pytest.raises(ScenarioError, match="no input 'delta'"):
        wrap_with_actuator(LeadVehicle(), ActuatorSettings())
    with pytest.raises(ScenarioError, match="already has an output 'delta_actual'"):
        wrap_with_actuator(wrap_with_actuator(KinematicBicycle(), {}), {})


@pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")
def test_a_slow_actuator_changes_the_dynamic_fmu_response():
    """Around the dynamic single-track FMU: lag and dead time delay the yaw response."""
    commands = [0.01] * 200
    fmu = load_plant("dynamic-single-track")
    ideal = _drive_single(wrap_with_actuator(fmu, ActuatorSettings()), commands)
    slow = _drive_single(wrap_with_actuator(load_plant("dynamic-single-track"),
                                            ActuatorSettings(tau=0.1, dead_time=0.1)),
                         commands)
    twin = _drive_single(wrap_with_actuator(DynamicSingleTrack(),
                                            ActuatorSettings(tau=0.1, dead_time=0.1)),
                         commands)
    r = DynamicSingleTrack.outputs.index("r")
    assert np.all(slow[:10, r] == 0.0) and ideal[0, r] > 0.0
    assert slow[-1, -1] == pytest.approx(0.01, rel=1e-6)
    assert slow[-1, r] == pytest.approx(ideal[-1, r], rel=1e-4)
    assert np.max(np.abs(slow - twin)) <= 1e-9
    assert wrap_with_actuator(load_plant("dynamic-single-track"), {}).info is not None
