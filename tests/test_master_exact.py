"""The master's tick, row by row, on parts small enough to compute by hand.

An integrator plant (x' = u, exact in one step), blocks whose outputs are a function of the
tick, faults from ``testbench.config.faults``: every trace value below is worked out from
the module order of ``testbench.master.algorithm`` (read the plants, deliver delayed
outputs, sensor faults, call the blocks in order, actuator faults and the feedthrough
pass, record the row, step the plants).
"""

import math
import time

import numpy as np
import pytest

from testbench.config.faults import BiasFault, SaturationFault, make_manipulators
from testbench.core.blocks import SimulationEnded
from testbench.core.errors import RunError, ScenarioError
from testbench.core.latency import Latency
from testbench.core.observers import Geometry
from testbench.master.algorithm import FixedStepAlgorithm, simulate
from testbench.master.connections import PlantConnection, Wiring
from testbench.master.feedthrough import feedthrough_order

DT = 0.01


class Integrator:
    """x(t + dt) = x(t) + u dt: exact, so every row is a hand sum."""

    outputs = ("x",)

    def __init__(self, name="plant", period=DT, x0=0.0, input_name="u"):
        self.name, self.period, self.x0 = name, period, x0
        self.inputs = (input_name,)

    def reset(self):
        self.x, self.u, self.steps, self.reads = self.x0, 0.0, [], 0

    def get_outputs(self):
        self.reads += 1
        return np.array([self.x])

    def set_inputs(self, values):
        self.u = float(values[0])

    def do_step(self, t, dt):
        self.steps.append((round(t, 9), dt, self.u))
        self.x += self.u * dt


class Limiter:
    """A direct-feedthrough plant: out = clip(u, -lim, lim) within the tick."""

    inputs, outputs, feedthrough = ("u",), ("u_lim",), {"u_lim": ("u",)}

    def __init__(self, lim=0.5):
        self.name, self.period, self.lim, self.u = "limiter", DT, lim, 0.0

    def reset(self):
        self.u = 0.0

    def get_outputs(self):
        return np.array([min(max(self.u, -self.lim), self.lim)])

    def set_inputs(self, values):
        self.u = float(values[0])

    def do_step(self, t, dt):
        pass


class Block:
    """Outputs f(t, inputs); keeps what it was called with."""

    diagnostics = None

    def __init__(self, name, f, inputs=(), outputs=("u",), period=DT):
        self.name, self.f, self.inputs, self.outputs, self.period = name, f, inputs, outputs, period

    def reset(self):
        self.seen = []

    def step(self, t, inputs):
        self.seen.append((round(t, 9), tuple(float(v) for v in inputs)))
        return self.f(t, inputs)


def _u_is_the_tick(t, inputs):
    return np.array([round(t / DT)])


def test_rows_hold_the_outputs_at_t_and_the_input_held_over_the_step():
    plant = Integrator()
    trace = simulate([plant], [Block("ctrl", _u_is_the_tick)], duration=0.05, base_step=DT)
    # row k: x(t_k) = sum_{j<k} j dt, u = k for k < 5; the last row keeps the last command
    assert trace.signal("x").tolist() == pytest.approx([0.0, 0.0, 0.01, 0.03, 0.06, 0.10])
    assert trace.signal("u").tolist() == [0.0, 1.0, 2.0, 3.0, 4.0, 4.0]
    assert [s[2] for s in plant.steps] == [0.0, 1.0, 2.0, 3.0, 4.0]  # 5 steps, none at t = 0.05
    assert trace.calls["ctrl"].ticks == [0, 1, 2, 3, 4]  # no call at the last tick
    assert trace.last_tick == 5 and trace.failure is None and trace.ended is None
    assert trace.error is None


def test_a_slower_block_is_held_and_a_slower_plant_is_read_and_stepped_at_its_rate():
    plant = Integrator(period=0.02)
    ctrl = Block("ctrl", _u_is_the_tick, period=0.03)
    trace = simulate([plant], [ctrl], duration=0.08, base_step=DT)
    assert trace.calls["ctrl"].ticks == [0, 3, 6]
    assert trace.signal("u").tolist() == [0, 0, 0, 3, 3, 3, 6, 6, 6]
    assert plant.steps == [(0.0, 0.02, 0.0), (0.02, 0.02, 0.0), (0.04, 0.02, 3.0),
                           (0.06, 0.02, 6.0)]
    assert plant.reads == 5  # ticks 0, 2, 4, 6, 8
    # x is read at even ticks and held in between: 0, 0, 0, 0, 0.06 (after 3 * 0.02)
    assert trace.signal("x").tolist() == pytest.approx([0, 0, 0, 0, 0, 0, 0.06, 0.06, 0.18])


def test_a_block_listed_first_feeds_the_next_in_the_same_tick_even_under_a_sensor_fault():
    ref = Block("ref", lambda t, i: np.array([10.0 + round(t / DT)]), outputs=("r",))
    ctrl = Block("ctrl", lambda t, i: np.array([i[0] - i[1]]), inputs=("r", "x"))
    bias = make_manipulators([BiasFault(signal="x", value=0.5)], DT)
    trace = simulate([Integrator()], [ref, ctrl], 0.03, DT, manipulators=bias)
    # the controller sees this tick's r (not the last tick's) and the biased x
    assert [s[1][0] for s in ctrl.seen] == [10.0, 11.0, 12.0]
    x = trace.signal("x")
    assert [s[1][1] for s in ctrl.seen] == pytest.approx((x[:3] + 0.5).tolist())
    assert trace.signal("x.measured")[:3] == pytest.approx((x[:3] + 0.5).tolist())
    # u0 = 10 - 0.5; x1 = 0.095, u1 = 11 - 0.595; x2 = 0.095 + 0.10405, u2 = 12 - 0.69905
    assert trace.signal("u")[:3] == pytest.approx([9.5, 10.405, 11.30095])


def test_each_changed_signal_has_its_own_column_in_the_order_of_the_faults():
    ctrl = Block("ctrl", lambda t, i: np.array([2.0]), inputs=("x",))
    faults = make_manipulators([SaturationFault(signal="u", min=-1.0, max=1.0),
                                BiasFault(signal="x", value=0.5),
                                BiasFault(signal="x", value=0.25)], DT)
    trace = simulate([Integrator()], [ctrl], 0.02, DT, manipulators=faults)
    assert trace.signal_names == ("x", "u", "u.applied", "x.measured")
    assert trace.signal("u.applied").tolist() == [1.0, 1.0, 1.0]
    # two faults on x act one after the other on the same column: x + 0.5 + 0.25
    assert trace.signal("x.measured").tolist() == pytest.approx([0.75, 0.76, 0.77])
    assert ctrl.seen[1] == (0.01, (pytest.approx(0.76),))


class OddStage:
    name, stage, signal = "odd", "sense", "x"

    def reset(self):
        pass


def test_a_manipulator_of_no_known_stage_is_refused():
    with pytest.raises(ScenarioError) as caught:
        simulate([Integrator()], [Block("ctrl", _u_is_the_tick)], 0.02, DT,
                 manipulators=[OddStage()])
    assert str(caught.value) == "fault 'odd': stage 'sense' is not 'measure' or 'actuate'"


def test_an_actuator_fault_changes_what_the_plant_gets_not_the_bus():
    ctrl = Block("ctrl", lambda t, i: np.array([2.0 * round(t / DT) - 3.0]))
    sat = make_manipulators([SaturationFault(signal="u", min=-1.0, max=1.0)], DT)
    plant = Integrator()
    trace = simulate([plant], [ctrl], 0.04, DT, manipulators=sat)
    assert trace.signal("u").tolist() == [-3.0, -1.0, 1.0, 3.0, 3.0]
    assert trace.signal("u.applied").tolist() == [-1.0, -1.0, 1.0, 1.0, 1.0]
    assert [s[2] for s in plant.steps] == [-1.0, -1.0, 1.0, 1.0]
    assert trace.signal_names == ("x", "u", "u.applied")


def test_a_fixed_latency_delivers_after_whole_base_steps_rounded_up():
    ctrl = Block("ctrl", lambda t, i: np.array([1.0 + round(t / DT)]), period=0.02)
    plant = Integrator()
    trace = simulate([plant], [ctrl], 0.08, DT, latency=Latency("fixed", 0.025))
    # 0.025 s -> 3 ticks: the command of tick 0 reaches the plant at tick 3, of tick 2 at 5
    assert trace.signal("u").tolist() == [0, 0, 0, 1, 1, 3, 3, 5, 5]
    assert trace.calls["ctrl"].delay_ticks == [3, 3, 3, 3]
    assert [s[2] for s in plant.steps] == [0, 0, 0, 1, 1, 3, 3, 5]


def test_latency_applies_only_to_blocks_that_drive_a_plant():
    ref = Block("ref", lambda t, i: np.array([5.0]), outputs=("r",))
    ctrl = Block("ctrl", lambda t, i: np.array([i[0]]), inputs=("r",))
    trace = simulate([Integrator()], [ref, ctrl], 0.03, DT, latency=Latency("fixed", 0.01))
    assert trace.calls["ref"].delay_ticks == [0, 0, 0]
    assert trace.calls["ctrl"].delay_ticks == [1, 1, 1]
    assert [s[1] for s in ctrl.seen] == [(5.0,)] * 3  # r reached ctrl in the same tick
    assert trace.signal("u").tolist() == [0.0, 5.0, 5.0, 5.0]


def test_measured_latency_is_the_call_time_in_base_steps_rounded_up():
    def slow(t, inputs):
        time.sleep(0.015)
        return np.array([1.0])

    trace = simulate([Integrator()], [Block("ctrl", slow, period=0.05)], 0.1, DT,
                     latency=Latency("measured"))
    log = trace.calls["ctrl"]
    assert log.delay_ticks == [math.ceil(w / DT) for w in log.wall_times]
    assert all(d >= 2 for d in log.delay_ticks)
    first = log.delay_ticks[0]
    assert trace.signal("u")[first - 1] == 0.0 and trace.signal("u")[first] == 1.0
    assert log.overruns == 0  # 15 ms calls, 50 ms period


def test_a_call_longer_than_its_period_is_an_overrun():
    def slow(t, inputs):
        time.sleep(0.012)
        return np.array([0.0])

    trace = simulate([Integrator()], [Block("ctrl", slow)], 0.03, DT)
    assert trace.calls["ctrl"].overruns == 3


def test_a_feedthrough_plant_passes_the_command_within_the_tick():
    ctrl = Block("ctrl", lambda t, i: np.array([2.0 if t < 0.015 else -2.0]))
    vehicle = Integrator(input_name="u_lim")
    trace = simulate([Limiter(0.5), vehicle], [ctrl], 0.04, DT)
    assert trace.signal("u_lim").tolist() == [0.5, 0.5, -0.5, -0.5, -0.5]
    assert [s[2] for s in vehicle.steps] == [0.5, 0.5, -0.5, -0.5]


def test_an_actuator_fault_on_a_feedthrough_output_acts_once_it_is_read():
    ctrl = Block("ctrl", lambda t, i: np.array([0.4]))
    vehicle = Integrator(input_name="u_lim")
    sat = make_manipulators([SaturationFault(signal="u_lim", min=-0.1, max=0.1)], DT)
    trace = simulate([Limiter(0.5), vehicle], [ctrl], 0.02, DT, manipulators=sat)
    assert trace.signal("u_lim").tolist() == [0.4, 0.4, 0.4]
    assert trace.signal("u_lim.applied").tolist() == [0.1, 0.1, 0.1]
    assert [s[2] for s in vehicle.steps] == [0.1, 0.1]


def test_a_connection_feeds_a_plant_input_from_another_signal():
    ctrl = Block("ctrl", lambda t, i: np.array([3.0]), outputs=("cmd",))
    plant = Integrator()
    wiring = Wiring([PlantConnection("cmd", "plant", "u")])
    trace = simulate([plant], [ctrl], 0.02, DT, wiring=wiring)
    assert [s[2] for s in plant.steps] == [3.0, 3.0]
    assert trace.signal("x").tolist() == pytest.approx([0.0, 0.03, 0.06])


def test_a_raising_block_keeps_its_outputs_and_the_run_goes_on():
    def flaky(t, inputs):
        if 0.015 < t < 0.035:
            raise ZeroDivisionError("division by zero")
        return np.array([round(t / DT)])

    ctrl = Block("ctrl", flaky)
    trace = simulate([Integrator()], [ctrl], 0.05, DT)
    assert trace.signal("u").tolist() == [0, 1, 1, 1, 4, 4]
    log = trace.calls["ctrl"]
    assert log.errors == 2 and log.ticks == [0, 1, 2, 3, 4]
    assert log.last_error == "t = 0.03 s: ZeroDivisionError: division by zero"
    assert ctrl.diagnostics.status == "error" and ctrl.diagnostics.scalars == {"errors": 2.0}
    assert trace.failure is None


def test_a_block_returning_the_wrong_number_of_values_is_a_block_error():
    trace = simulate([Integrator()], [Block("ctrl", lambda t, i: np.array([1.0, 2.0]))], 0.01, DT)
    assert trace.calls["ctrl"].last_error == \
        "t = 0 s: ValueError: returned 2 values for outputs u"
    scalar = simulate([Integrator()], [Block("ctrl", lambda t, i: 1.0)], 0.01, DT)
    assert scalar.calls["ctrl"].last_error == \
        "t = 0 s: ValueError: returned a scalar values for outputs u"
    two = Block("ctrl", lambda t, i: np.array([1.0]), outputs=("u", "w"))
    assert simulate([Integrator()], [two], 0.01, DT).calls["ctrl"].last_error == \
        "t = 0 s: ValueError: returned 1 values for outputs u, w"
    # a value that is no number is the block's error, not a crash of the run
    words = simulate([Integrator()], [Block("ctrl", lambda t, i: ["fast"])], 0.01, DT)
    assert words.calls["ctrl"].last_error == \
        "t = 0 s: ValueError: could not convert string to float: 'fast'"
    assert words.failure is None


class Exploding(Integrator):
    def get_outputs(self):
        return np.array([math.inf if self.x > 0.015 else self.x])


def test_a_non_finite_plant_output_ends_the_run_at_that_tick_with_its_name():
    trace = simulate([Exploding()], [Block("ctrl", lambda t, i: np.array([1.0]))], 0.1, DT)
    assert trace.failure == "t = 0.02 s: output x of 'plant' is not finite (NaN or infinite)"
    assert isinstance(trace.error, RunError)
    assert trace.last_tick == 1 and len(trace.signal("x")) == 2


class Stopping(Integrator):
    """Asks to end the run in the step from ``at``; stops at ``stop`` (s)."""

    def __init__(self, at, stop):
        super().__init__()
        self.at, self.stop = at, stop

    def do_step(self, t, dt):
        super().do_step(t, dt)
        if t >= self.at - 1e-12:
            raise SimulationEnded(self.name, self.stop, "the FMU asked to end the simulation")


def test_a_plant_that_ends_at_its_step_end_makes_that_tick_the_last_row():
    ctrl = Block("ctrl", lambda t, i: np.array([1.0]))
    trace = simulate([Stopping(at=0.02, stop=0.03)], [ctrl], 0.1, DT)
    assert trace.last_tick == 3 and trace.failure is None
    assert trace.ended.time == 0.03 and trace.ended.plant == "plant"
    assert trace.calls["ctrl"].ticks == [0, 1, 2]  # the last row calls no block
    assert trace.signal("x").tolist() == pytest.approx([0.0, 0.01, 0.02, 0.03])


def test_a_plant_that_stops_short_of_its_step_end_makes_the_tick_it_left_the_last():
    trace = simulate([Stopping(at=0.02, stop=0.025)], [Block("ctrl", _u_is_the_tick)], 0.1, DT)
    assert trace.last_tick == 2 and trace.ended.time == 0.025 and trace.failure is None


def test_ctrl_c_ends_the_run_with_the_rows_so_far():
    def interrupt(t, inputs):
        if t > 0.025:
            raise KeyboardInterrupt
        return np.array([1.0])

    trace = simulate([Integrator()], [Block("ctrl", interrupt)], 0.1, DT)
    assert trace.failure == "interrupted by the user after t = 0.02 s"
    assert isinstance(trace.error, KeyboardInterrupt) and trace.last_tick == 2


class Observer:
    def start(self, info):
        self.events = [("start", info.n_ticks, info.signal_names)]

    def step_complete(self, tick):
        self.events.append(("row", tick))

    def block_stepped(self, tick, block, wall):
        self.events.append(("call", tick, block.name))
        self.walls = getattr(self, "walls", []) + [wall]

    def finish(self, last_tick, failure):
        self.events.append(("finish", last_tick, failure))


def test_observers_hear_the_calls_before_the_row_and_the_finish_last():
    seen = Observer()
    trace = simulate([Integrator()], [Block("ctrl", _u_is_the_tick, period=0.02)], 0.03, DT,
                     observers=[seen])
    assert seen.walls == trace.calls["ctrl"].wall_times and all(w > 0 for w in seen.walls)
    assert seen.events == [("start", 3, ("x", "u")), ("call", 0, "ctrl"), ("row", 0), ("row", 1),
                           ("call", 2, "ctrl"), ("row", 2), ("row", 3), ("finish", 3, None)]


def test_observers_are_finished_with_the_failure():
    seen = Observer()
    simulate([Exploding()], [Block("ctrl", lambda t, i: np.array([1.0]))], 0.1, DT,
             observers=[seen])
    assert seen.events[-1] == ("finish", 1, "t = 0.02 s: output x of 'plant' is not finite "
                                            "(NaN or infinite)")


def test_setup_refuses_a_fault_on_a_signal_nobody_provides_and_steps_nothing():
    plant = Integrator()
    bias = make_manipulators([BiasFault(signal="y")], DT)
    algorithm = FixedStepAlgorithm([plant], [Block("ctrl", _u_is_the_tick)], DT,
                                   manipulators=bias)
    with pytest.raises(ScenarioError, match=r"fault 'faults\[0\]' acts on signal 'y', which no "
                                            r"block provides \(signals: x, u\)"):
        algorithm.setup(0.05)
    assert not hasattr(plant, "steps")  # never reset, never stepped


def test_a_second_run_of_the_same_algorithm_starts_from_scratch():
    plant = Integrator(x0=1.0)
    algorithm = FixedStepAlgorithm([plant], [Block("ctrl", _u_is_the_tick)], DT)
    algorithm.setup(0.03)
    algorithm.initialize()
    first = algorithm.run().signal("x").copy()
    algorithm.initialize()
    second = algorithm.run().signal("x")
    assert first.tolist() == second.tolist() == pytest.approx([1.0, 1.0, 1.01, 1.03])


def test_a_plant_that_stops_within_1e_9_of_its_step_end_got_there():
    # within 1e-9 (relative beyond 1 s) of the step end: that tick is the last row
    def last_tick(stop):
        return simulate([Stopping(at=0.02, stop=stop)], [Block("ctrl", _u_is_the_tick)],
                        0.1, DT).last_tick

    assert last_tick(0.03 - 1e-9) == 3  # exactly 1e-9 short still counts
    assert last_tick(0.03 - 1.1e-9) == 2
    # at t = 100 s the tolerance is 1e-7 s: 5e-8 short counts as there
    late = Stopping(at=99.0, stop=100.0 - 5e-8)
    late.period = 1.0
    trace = simulate([late], [Block("ctrl", _u_is_the_tick, period=1.0)], 200.0, 1.0)
    assert trace.last_tick == 100 and trace.ended.time == 100.0 - 5e-8


class TwoOutputs(Integrator):
    outputs = ("x", "y")

    def get_outputs(self):
        return np.array([math.nan, -math.inf]) if self.x > 0 else np.array([0.0, 0.0])


def test_every_output_that_is_not_finite_is_named():
    trace = simulate([TwoOutputs()], [Block("ctrl", lambda t, i: np.array([1.0]))], 0.1, DT)
    assert trace.failure == "t = 0.01 s: output x, y of 'plant' is not finite (NaN or infinite)"


def test_ctrl_c_at_the_first_call_says_t_0():
    def interrupt(t, inputs):
        raise KeyboardInterrupt

    trace = simulate([Integrator()], [Block("ctrl", interrupt)], 0.1, DT)
    assert trace.failure == "interrupted by the user after t = 0 s" and trace.last_tick == -1


class Gain(Limiter):
    """out = k * in within the tick; its names chosen by the test."""

    def __init__(self, name, inp, out, k=2.0, declare=True):
        super().__init__()
        self.name, self.inputs, self.outputs, self.k = name, (inp,), (out,), k
        self.feedthrough = {out: (inp,)} if declare else None

    def get_outputs(self):
        return np.array([self.k * self.u])


def test_feedthrough_plants_are_evaluated_in_dependency_order_whatever_their_listing():
    first, second = Gain("first", "u", "a", k=2.0), Gain("second", "a", "b", k=3.0)
    vehicle = Integrator(input_name="b")
    trace = simulate([second, vehicle, first], [Block("ctrl", lambda t, i: np.array([1.0]))],
                     0.02, DT)
    assert trace.signal("a").tolist() == [2.0, 2.0, 2.0]
    assert trace.signal("b").tolist() == [6.0, 6.0, 6.0]  # 3 * (2 * 1) within the tick
    assert [s[2] for s in vehicle.steps] == [6.0, 6.0]


def test_the_wiring_can_declare_feedthrough_for_a_plant_that_does_not():
    gain = Gain("gain", "u", "a", k=2.0, declare=False)
    vehicle = Integrator(input_name="a")
    ctrl = Block("ctrl", lambda t, i: np.array([1.0]))
    simulate([gain, vehicle], [ctrl], 0.02, DT)
    assert [s[2] for s in vehicle.steps] == [0.0, 2.0]  # a is read before the plant gets u
    declared = simulate([gain, vehicle], [ctrl], 0.02, DT,
                        wiring=Wiring(feedthrough={"gain": {"a": ("u",)}}))
    assert declared.signal("a").tolist() == [2.0, 2.0, 2.0]
    assert [s[2] for s in vehicle.steps] == [2.0, 2.0]


def test_an_algebraic_loop_is_refused_with_its_path():
    a, b = Gain("a", "in_a", "out_a"), Gain("b", "in_b", "out_b")
    wiring = Wiring([PlantConnection("out_b", "a", "in_a"), PlantConnection("out_a", "b", "in_b")])
    with pytest.raises(ScenarioError) as caught:
        simulate([a, b], [], 0.02, DT, wiring=wiring)
    assert str(caught.value) == (
        "algebraic loop: out_b -> [a] -> out_a -> [b] -> out_b; break it with a block with no "
        "direct feedthrough (a delay or a lag, e.g. steering-actuator with tau > 0) or remove "
        "a connection")
    selfish = Gain("s", "in_s", "out_s")
    with pytest.raises(ScenarioError, match=r"^algebraic loop: out_s -> \[s\] -> out_s; "):
        simulate([selfish], [], 0.02, DT, wiring=Wiring([PlantConnection("out_s", "s", "in_s")]))


@pytest.mark.parametrize("plants, blocks, connections, words", [
    (lambda: [Integrator()], lambda: [Block("c", _u_is_the_tick), Block("d", _u_is_the_tick)], (),
     "signal 'u' is written by both 'c' and 'd': map one of them to another name"),
    (lambda: [Integrator(), Integrator("other")], lambda: [Block("c", _u_is_the_tick)], (),
     "signal 'x' is written by both 'plant' and 'other': map one of them to another name"),
    (lambda: [Integrator()], lambda: [Block("c", _u_is_the_tick, inputs=("x", "v"))], (),
     "'c' reads signal 'v' but no block provides it (signals: x, u)"),
    (lambda: [Integrator()], lambda: [Block("c", _u_is_the_tick, outputs=("w",))], (),
     "'plant' reads signal 'u' but no block provides it (signals: x, w)"),
    (lambda: [Integrator()], lambda: [Block("c", _u_is_the_tick)],
     (PlantConnection("u", "plant", "u"), PlantConnection("x", "plant", "u")),
     "connection x -> plant.u: plant.u is already fed by another connection; an input takes "
     "one connection"),
    (lambda: [Integrator()], lambda: [Block("c", _u_is_the_tick)],
     (PlantConnection("u", "car", "u"),), "connection u -> car.u: no plant 'car' with input 'u'"),
])
def test_a_bus_that_cannot_be_wired_is_refused_naming_the_signal(plants, blocks, connections,
                                                                  words):
    with pytest.raises(ScenarioError) as caught:
        simulate(plants(), blocks(), 0.02, DT, wiring=Wiring(connections))
    assert str(caught.value) == words


class TickFault:
    """A user's manipulator that adds the tick it is handed (the protocol passes it)."""

    def __init__(self, stage, signal):
        self.name, self.stage, self.signal = "tick", stage, signal

    def reset(self):
        pass

    def apply(self, tick, t, value):
        return value + 100.0 * tick


@pytest.mark.parametrize("stage, signal, column", [("measure", "x", "x.measured"),
                                                   ("actuate", "u", "u.applied"),
                                                   ("actuate", "a", "a.applied")])
def test_a_manipulator_is_handed_the_tick(stage, signal, column):
    plants = [Gain("gain", "u", "a", k=1.0), Integrator(input_name="a")]
    trace = simulate(plants, [Block("ctrl", lambda t, i: np.array([0.0]))], 0.02, DT,
                     manipulators=[TickFault(stage, signal)])
    assert trace.signal(column).tolist() == [0.0, 100.0, 200.0]


def test_a_block_not_due_does_not_keep_a_later_one_from_its_call():
    slow = Block("slow", _u_is_the_tick, outputs=("s",), period=0.02)
    fast = Block("fast", _u_is_the_tick)
    trace = simulate([Integrator()], [slow, fast], 0.04, DT)
    assert trace.calls["slow"].ticks == [0, 2] and trace.calls["fast"].ticks == [0, 1, 2, 3]


def test_plants_that_end_the_run_at_its_last_tick_the_first_is_named():
    a, b = Stopping(at=0.02, stop=0.03), Stopping(at=0.02, stop=0.03)
    a.name, b.name = "a", "b"
    b.outputs = ("xb",)
    trace = simulate([a, b], [Block("ctrl", _u_is_the_tick)], 0.03, DT)
    assert trace.last_tick == 3 and trace.failure is None
    assert trace.ended.plant == "a"
    earlier = Stopping(at=0.01, stop=0.02)
    earlier.name, earlier.outputs = "early", ("xe",)
    trace = simulate([a, earlier], [Block("ctrl", _u_is_the_tick)], 0.1, DT)
    assert trace.ended.plant == "early" and trace.last_tick == 2


class Blowing(Gain):
    def get_outputs(self):
        return np.array([math.inf if self.u > 0 else 0.0])


def test_a_feedthrough_output_that_is_not_finite_ends_the_run_with_its_name():
    plants = [Blowing("gain", "u", "a"), Integrator(input_name="a")]
    trace = simulate(plants, [Block("ctrl", lambda t, i: np.array([1.0]))], 0.1, DT)
    assert trace.failure == "t = 0 s: output a of 'gain' is not finite (NaN or infinite)"


def test_observers_get_the_run_as_the_master_sees_it():
    class Reader(Observer):
        def start(self, info):
            super().start(info)
            self.info, self.rows = info, []

        def step_complete(self, tick):
            super().step_complete(tick)
            self.rows.append(self.info.trace[tick].tolist())

    seen = Reader()
    geometry = Geometry(lane_width=4.0)
    algorithm = FixedStepAlgorithm([Integrator()], [Block("ctrl", _u_is_the_tick)], DT,
                                   observers=[seen])
    algorithm.setup(0.02)
    algorithm.initialize("my-scenario", "my-controller", geometry)
    algorithm.run()
    info = seen.info
    assert (info.scenario, info.controller, info.base_step, info.n_ticks) == \
        ("my-scenario", "my-controller", 0.01, 2)
    assert info.geometry is geometry and info.times.tolist() == [0.0, 0.01, 0.02]
    assert seen.rows == [[0.0, 0.0], [0.0, 1.0], [0.01, 1.0]]  # each row as it was completed
    plain = Reader()
    algorithm = FixedStepAlgorithm([Integrator()], [Block("ctrl", _u_is_the_tick)], DT,
                                   observers=[plain])
    algorithm.setup(0.01)
    algorithm.initialize()
    assert (plain.info.scenario, plain.info.controller, plain.info.geometry) == ("", "", Geometry())



class Keeper(Observer):
    """An observer that keeps the RunInfo it was started with."""

    def start(self, info):
        super().start(info)
        self.info = info


def test_simulate_hands_the_observers_the_scenario_controller_and_geometry():
    # the recorder titles the recording with them and draws the road and cars from geometry
    kept = Keeper()
    geometry = Geometry(lane_width=4.0, car_length=5.0, car_width=2.2)
    simulate([Integrator()], [Block("ctrl", _u_is_the_tick)], 0.02, DT, observers=[kept],
             scenario="my-scenario", controller="my-controller", geometry=geometry)
    assert (kept.info.scenario, kept.info.controller) == ("my-scenario", "my-controller")
    assert kept.info.geometry is geometry
    plain = Keeper()
    simulate([Integrator()], [Block("ctrl", _u_is_the_tick)], 0.02, DT, observers=[plain])
    assert (plain.info.scenario, plain.info.controller, plain.info.geometry) == \
        ("", "", Geometry())


def test_no_row_is_complete_before_the_run():
    algorithm = FixedStepAlgorithm([Integrator()], [Block("ctrl", _u_is_the_tick)], DT)
    assert algorithm.last_tick == -1  # documented: the last tick whose row is complete
    algorithm.setup(0.02)
    assert algorithm.last_tick == -1


def test_a_duration_or_plant_period_off_the_base_step_is_refused_naming_it():
    with pytest.raises(ScenarioError) as caught:
        simulate([Integrator()], [Block("ctrl", _u_is_the_tick)], 0.025, DT)
    assert str(caught.value) == ("duration = 0.025 s is not a whole multiple of the base step "
                                 "0.01 s: use a multiple such as 0.02 s")
    with pytest.raises(ScenarioError) as caught:
        simulate([Integrator("car", period=0.015)], [Block("ctrl", _u_is_the_tick)], 0.03, DT)
    assert str(caught.value) == ("car.period = 0.015 s is not a whole multiple of the base step "
                                 "0.01 s: use a multiple such as 0.01 s")


def test_zero_latency_is_at_once_whatever_seconds_it_holds():
    # the mode decides; a stray seconds value (Latency("zero", 0.05) in Python) delays nothing
    trace = simulate([Integrator()], [Block("ctrl", _u_is_the_tick)], 0.03, DT,
                     latency=Latency("zero", 0.05))
    assert trace.signal("u").tolist() == [0.0, 1.0, 2.0, 2.0]
    assert trace.calls["ctrl"].delay_ticks == [0, 0, 0]


class CountingLimiter(Limiter):
    def reset(self):
        super().reset()
        self.handed = []

    def set_inputs(self, values):
        super().set_inputs(values)
        self.handed.append(float(values[0]))


def test_a_feedthrough_plant_is_handed_its_inputs_once_a_tick():
    # in the feedthrough pass (step 4), not again before its step: an FMU input is set once
    limiter = CountingLimiter(0.5)
    ctrl = Block("ctrl", lambda t, i: np.array([0.1 * (1 + round(t / DT))]))
    simulate([limiter, Integrator(input_name="u_lim")], [ctrl], 0.03, DT)
    assert limiter.handed == pytest.approx([0.1, 0.2, 0.3, 0.3])  # ticks 0 to 3, the last too


class Node(Limiter):
    """A feedthrough plant of any inputs and outputs (each declared on some inputs); 0 out."""

    def __init__(self, name, inputs, feedthrough):
        super().__init__()
        self.name, self.inputs, self.feedthrough = name, tuple(inputs), feedthrough
        self.outputs = tuple(feedthrough)

    def get_outputs(self):
        return np.zeros(len(self.outputs))

    def set_inputs(self, values):
        pass


def test_feedthrough_order_lists_each_plant_once_after_what_it_reads():
    a = Node("a", ["u"], {"a": ("u",)})
    b = Node("b", ["a"], {"b": ("a",)})
    c = Node("c", ["a", "b"], {"c": ("a", "b")})
    order = feedthrough_order([c, b, a])
    assert [p.name for p in order] == ["a", "b", "c"]
    assert [p.name for p in feedthrough_order([b, c, a])] == ["a", "b", "c"]


def test_a_loop_behind_many_dead_ends_and_joins_is_named_at_once():
    # 24 stages that split a signal in two and join it again (2^24 paths, no loop), then
    # the loop: its message must name it without walking every path
    plants, last = [], "t0"
    for i in range(1, 25):
        plants.append(Node(f"split{i}", [last], {f"p{i}": (last,), f"q{i}": (last,)}))
        plants.append(Node(f"join{i}", [f"p{i}", f"q{i}"], {f"t{i}": (f"p{i}", f"q{i}")}))
        last = f"t{i}"
    plants += [Node("a", ["in_a"], {"out_a": ("in_a",)}),
               Node("b", ["in_b"], {"out_b": ("in_b",)})]
    wiring = Wiring([PlantConnection("out_b", "a", "in_a"), PlantConnection("out_a", "b", "in_b")])
    source = Block("source", lambda t, i: np.array([0.0]), outputs=("t0",))
    with pytest.raises(ScenarioError) as caught:
        simulate(plants, [source], 0.02, DT, wiring=wiring)
    assert str(caught.value).startswith("algebraic loop: out_b -> [a] -> out_a -> [b] -> out_b; "
                                        "break it with a block with no direct feedthrough")


def test_plants_that_need_each_others_outputs_without_a_signal_loop_are_named():
    # a's output depends on u only, but a also reads b's feedthrough output (input w), and b
    # reads a's: no signal depends on itself, yet neither can be evaluated first
    a = Node("a", ["u", "w"], {"a": ("u",)})
    b = Node("b", ["a"], {"b": ("a",)})
    ctrl = Block("ctrl", lambda t, i: np.array([0.0]))
    with pytest.raises(ScenarioError) as caught:
        simulate([a, b], [ctrl], 0.02, DT, wiring=Wiring([PlantConnection("b", "a", "w")]))
    assert str(caught.value) == (
        "algebraic loop: plants a, b each need another's feedthrough output first; break it "
        "with a block with no direct feedthrough (a delay or a lag, e.g. steering-actuator "
        "with tau > 0) or remove a connection")
