"""The master clock: exact tick counts, multi-rate calls, zero-order hold, latency, order."""

import math

import numpy as np
import pytest

from controllers.open_loop import OpenLoop, OpenLoopSettings
from controllers.pid import Pid, PidSettings
from controllers.reference import LaneReference
from models.kinematic_bicycle import KinematicBicycle
from models.lead_vehicle import LeadVehicle
from testbench.core.errors import ScenarioError
from testbench.master.algorithm import simulate
from testbench.master.connections import PlantConnection, Wiring
from testbench.core.latency import Latency


class CountingBicycle(KinematicBicycle):
    """The real twin, counting its steps (instrumentation, not a mock)."""

    def reset(self):
        super().reset()
        self.steps = []

    def do_step(self, t, dt):
        self.steps.append((t, dt))
        super().do_step(t, dt)


def _pid_blocks(y_ref=7.5, period=0.1):
    return [LaneReference(y_ref, period), Pid(PidSettings(period=period))]


def test_a_12_s_run_is_1200_plant_steps_and_120_controller_calls():
    plant = CountingBicycle()
    trace = simulate([plant, LeadVehicle()], _pid_blocks(), duration=12.0, base_step=0.01)
    assert len(plant.steps) == 1200
    assert trace.last_tick == 1200 and trace.values.shape[0] == 1201
    assert np.array_equal(trace.times, np.arange(1201) / 100)
    ticks = trace.calls["pid"].ticks
    assert ticks == list(range(0, 1200, 10))
    assert [trace.times[k] for k in ticks[:3]] == [0.0, 0.1, 0.2]
    # plant step times are exact multiples, not accumulated floats
    assert plant.steps[-1] == (11.99, 0.01)


def test_controller_output_is_held_between_calls():
    trace = simulate([KinematicBicycle()], _pid_blocks(), duration=1.0, base_step=0.01)
    delta = trace.signal("delta")
    for start in range(0, 100, 10):
        assert np.all(delta[start:start + 10] == delta[start])
    assert len(np.unique(delta[:100])) > 5  # it does change at the calls


def test_periods_that_are_not_multiples_of_the_base_step_are_refused_before_the_run():
    plant = CountingBicycle()
    with pytest.raises(ScenarioError, match=r"period = 0.015 s is not a whole multiple"):
        simulate([plant], _pid_blocks(period=0.015), duration=1.0, base_step=0.01)
    with pytest.raises(ScenarioError, match="duration"):
        simulate([plant], _pid_blocks(), duration=1.005, base_step=0.01)
    assert plant.steps == []  # nothing ran


def test_a_block_reading_a_signal_nobody_writes_is_refused():
    with pytest.raises(ScenarioError, match="'pid' reads signal 'y_ref' but no block provides it"):
        simulate([KinematicBicycle()], [Pid(PidSettings())], duration=1.0, base_step=0.01)


def test_a_connection_into_no_plant_input_is_refused():
    wiring = Wiring([PlantConnection("delta", "plant", "steer")])
    with pytest.raises(ScenarioError, match="delta -> plant.steer: no plant 'plant' with input"):
        simulate([KinematicBicycle()], _pid_blocks(), 1.0, 0.01, wiring=wiring)


def test_blocks_run_in_order_within_a_tick():
    trace = simulate([KinematicBicycle()], _pid_blocks(), duration=0.5, base_step=0.01)
    # the PID saw the reference written in the same tick: its first error is 7.5 - 2.5
    assert trace.signal("y_ref")[0] == 7.5
    assert math.isclose(trace.signal("delta")[0], min(0.13 * 5.0 + 0.001 * 0.5, math.pi / 8))


@pytest.mark.parametrize("seconds, ticks", [(0.05, 5), (0.031, 4), (0.0, 0)])
def test_fixed_latency_delays_the_input_by_whole_base_steps(seconds, ticks):
    step = OpenLoop(OpenLoopSettings(times=[0.0, 0.199, 0.2], values=[0.0, 0.0, 0.1], period=0.1))
    trace = simulate([KinematicBicycle()], [step], duration=0.5, base_step=0.01,
                     latency=Latency.parse(seconds))
    delta = trace.signal("delta")
    first = int(np.flatnonzero(delta > 0)[0])
    assert first == 20 + ticks
    assert trace.calls["open-loop"].delay_ticks == [ticks] * 5


class ScriptedClock:
    """``time.perf_counter`` for the master, giving each call the wall time of a script: the
    machine's clock is noise, the delay rule is not (the injected fault is the compute time)."""

    def __init__(self, walls):
        self.readings = iter([r for w in walls for r in (0.0, w)])

    def perf_counter(self):
        return next(self.readings)


def test_measured_latency_delivers_each_output_its_wall_time_later_in_whole_ticks(monkeypatch):
    """Calls at ticks 0, 10, ..., 40 taking 5 ms, 10.1 ms, 20 ms, 0 and 31 ms arrive 1, 2, 2,
    0 and 4 ticks of 10 ms later (rounded up): by hand, delta is 0 at tick 0, call 0's 0.01
    from tick 1, call 1's 0.02 from tick 12, 0.03 from 22, 0.04 from 30, 0.05 from 44."""
    from testbench.master import algorithm

    monkeypatch.setattr(algorithm, "time", ScriptedClock([0.005, 0.0101, 0.02, 0.0, 0.031]))
    ramp = OpenLoop(OpenLoopSettings(times=[0.0, 0.4], values=[0.01, 0.05], period=0.1))
    trace = simulate([KinematicBicycle()], [ramp], duration=0.5, base_step=0.01,
                     latency=Latency.parse("measured"))
    assert trace.calls["open-loop"].delay_ticks == [1, 2, 2, 0, 4]
    expected = np.zeros(51)
    for value, tick in ((0.01, 1), (0.02, 12), (0.03, 22), (0.04, 30), (0.05, 44)):
        expected[tick:] = value
    np.testing.assert_allclose(trace.signal("delta"), expected, rtol=0, atol=1e-15)


def test_measured_latency_applies_only_to_blocks_that_drive_a_plant(monkeypatch):
    from testbench.master import algorithm

    monkeypatch.setattr(algorithm, "time", ScriptedClock([0.015] * 20))
    trace = simulate([KinematicBicycle()], _pid_blocks(), duration=1.0, base_step=0.01,
                     latency=Latency.parse("measured"))
    assert trace.calls["pid"].delay_ticks == [2] * 10
    assert trace.calls["reference"].delay_ticks == [0] * 10  # it drives no plant input
    delta = trace.signal("delta")
    assert delta[0] == delta[1] == 0.0 and delta[2] != 0.0  # the first output at tick 2


def test_latency_text_is_checked():
    with pytest.raises(ScenarioError, match="use 'zero', 'measured' or a delay in seconds"):
        Latency.parse("soon")
    with pytest.raises(ScenarioError, match=">= 0"):
        Latency.parse(-0.1)


def test_same_run_twice_gives_identical_arrays():
    runs = [simulate([KinematicBicycle(), LeadVehicle()], _pid_blocks(), 3.0, 0.01).values
            for _ in range(2)]
    assert np.array_equal(runs[0], runs[1])
