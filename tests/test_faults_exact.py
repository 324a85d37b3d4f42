"""Each fault's exact effect on its signal, tick by tick, against a hand computation.

The manipulators of ``testbench.config.faults`` are what the scheduler hands one value per
tick; these tests drive them directly (no run) so that every figure can be worked out by
hand: the window's edges, the noise's draws, the dropout's held value, the delay's ticks,
the saturation's bounds and where ``stuck`` lets go.
"""

import math

import numpy as np
import pytest

from testbench.config.faults import (
    BiasFault, DelayFault, DropoutFault, FaultWindow, LeadBrakeFault, LeadLaneChangeFault,
    NoiseFault, SaturationFault, StuckFault, lead_manoeuvres, make_manipulators, parse_faults,
)
from testbench.core.errors import ScenarioError

DT = 0.01


def _drive(fault, values, base_step=DT):
    """The manipulator of one fault, fed ``values`` at t = 0, DT, 2 DT, ..."""
    (m,) = make_manipulators([fault], base_step)
    m.reset()
    return [m.apply(k, k * base_step, v) for k, v in enumerate(values)]


def test_the_window_includes_its_start_and_excludes_its_end():
    w = FaultWindow(start=0.5, end=1.0)
    assert [w.active(t) for t in (0.49, 0.5, 0.99, 1.0)] == [False, True, True, False]
    assert FaultWindow(start=0.5).active(1e9)  # no end: to the end of the run


def test_bias_adds_its_value_only_inside_the_window():
    out = _drive(BiasFault(signal="y", value=0.5, start=0.02, end=0.04), [1.0] * 6)
    assert out == [1.0, 1.0, 1.5, 1.5, 1.0, 1.0]


def test_noise_is_std_times_the_seeded_standard_normal_draws():
    out = _drive(NoiseFault(signal="y", std=0.2, seed=7, start=0.02), [3.0] * 5)
    draws = np.random.default_rng(7).standard_normal(3)  # drawn only inside the window
    assert out[:2] == [3.0, 3.0]
    assert out[2:] == [3.0 + 0.2 * float(d) for d in draws]


def test_noise_restarts_its_draws_at_every_run():
    (m,) = make_manipulators([NoiseFault(std=1.0, seed=3)], DT)
    m.reset()
    first = [m.apply(k, k * DT, 0.0) for k in range(3)]
    m.reset()
    assert [m.apply(k, k * DT, 0.0) for k in range(3)] == first


def test_dropout_holds_the_last_delivered_value():
    # probability 1 from t = 0.02: the value delivered at t = 0.01 is seen from then on
    out = _drive(DropoutFault(signal="y", probability=1.0, start=0.02, end=0.05),
                 [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0])
    assert out == [1.0, 2.0, 2.0, 2.0, 2.0, 6.0, 7.0]


def test_dropout_before_any_delivery_passes_the_value():
    assert _drive(DropoutFault(probability=1.0), [4.0, 5.0, 6.0]) == [4.0, 4.0, 4.0]


def test_dropout_drops_where_the_seeded_draw_is_below_the_probability():
    n, p = 50, 0.3
    out = _drive(DropoutFault(probability=p, seed=11), list(range(n)))
    draws = np.random.default_rng(11).random(n)
    expected, last = [], None
    for k in range(n):
        if draws[k] < p and last is not None:
            expected.append(last)
        else:
            last = float(k)
            expected.append(float(k))
    assert out == expected
    assert 0 < sum(a != b for a, b in zip(out, range(n))) < n  # some dropped, not all


def test_delay_is_whole_base_steps_rounded_up():
    # 0.025 s at 10 ms: 3 ticks late (ceil 2.5); the history starts with the first value
    out = _drive(DelayFault(signal="y", delay=0.025), [0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    assert out == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0]
    # an exact multiple is that many ticks, not one more (0.03 / 0.01 = 2.9999999999999996)
    assert _drive(DelayFault(delay=0.03), [0.0, 1.0, 2.0, 3.0, 4.0]) == [0.0, 0.0, 0.0, 0.0, 1.0]


def test_a_delay_within_1e_9_ticks_of_a_whole_number_is_that_number():
    # 0.020000000003 s / 0.01 s = 2.0000000003 ticks: rounding noise, 2 ticks, not 3
    out = _drive(DelayFault(delay=0.020000000003), [0.0, 1.0, 2.0, 3.0])
    assert out == [0.0, 0.0, 0.0, 1.0]


def test_delay_outside_its_window_passes_the_value_but_keeps_the_history():
    out = _drive(DelayFault(delay=0.02, start=0.03, end=0.05), [0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    assert out == [0.0, 1.0, 2.0, 1.0, 2.0, 5.0]


def test_saturation_clips_to_its_bounds():
    out = _drive(SaturationFault(signal="delta", min=-0.1, max=0.2),
                 [-0.3, -0.1, 0.0, 0.2, 0.5])
    assert out == [-0.1, -0.1, 0.0, 0.2, 0.2]


def test_stuck_holds_the_value_it_had_when_it_began_and_lets_go_at_the_end():
    out = _drive(StuckFault(signal="delta", start=0.02, end=0.05),
                 [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7])
    assert out == [0.1, 0.2, 0.3, 0.3, 0.3, 0.6, 0.7]


def test_stuck_at_a_given_value_and_again_at_every_run():
    fault = StuckFault(value=-0.05, start=0.01, end=0.03)
    assert _drive(fault, [0.1, 0.2, 0.3, 0.4]) == [0.1, -0.05, -0.05, 0.4]
    (m,) = make_manipulators([StuckFault(start=0.0)], DT)
    m.reset()
    assert [m.apply(k, k * DT, v) for k, v in enumerate([0.4, 0.9])] == [0.4, 0.4]
    m.reset()  # a new run sticks at its own first value, not the last run's
    assert [m.apply(k, k * DT, v) for k, v in enumerate([-0.2, 0.9])] == [-0.2, -0.2]


def test_manipulators_are_named_by_their_entry_and_act_where_they_should():
    faults = [LeadBrakeFault(), BiasFault(signal="x"), SaturationFault(), StuckFault(),
              NoiseFault(), DropoutFault(), DelayFault()]
    ms = make_manipulators(faults, DT)
    assert [m.name for m in ms] == [f"faults[{i}]" for i in range(1, 7)]  # lead: no manipulator
    assert [m.stage for m in ms] == ["measure", "actuate", "actuate", "measure", "measure",
                                     "measure"]
    assert [m.signal for m in ms] == ["x", "delta", "delta", "y", "y", "y"]


def test_parse_faults_fills_every_kind():
    faults = parse_faults([
        {"kind": "noise", "std": 0.3, "seed": 2},
        {"kind": "stuck", "value": 0.1, "start": 1.0, "end": 2.0},
        {"kind": "lead-brake", "at": 3.0, "decel": 6.0},
        {"kind": "lead-lane-change", "y": 2.5},
    ], "s.toml")
    assert faults[0] == NoiseFault(std=0.3, seed=2)
    assert faults[1] == StuckFault(value=0.1, start=1.0, end=2.0)
    lead = lead_manoeuvres(faults)
    assert lead.brake == LeadBrakeFault(at=3.0, decel=6.0) and lead.any
    assert lead.lane_change == LeadLaneChangeFault(y=2.5)
    assert lead_manoeuvres(faults[:2]).any is False


@pytest.mark.parametrize("entry, words", [
    ({"kind": "bias", "start": -1.0}, "(bias): need 0 <= start < end (got start = -1.0, end = None)"),
    ({"kind": "bias", "start": 2.0, "end": 2.0}, "(bias): need 0 <= start < end (got start = 2.0, end = 2.0)"),
    ({"kind": "noise", "std": -0.1}, "(noise): std = -0.1: must be >= 0"),
    ({"kind": "dropout", "probability": 1.5}, "(dropout): probability = 1.5: must be in [0, 1]"),
    ({"kind": "dropout", "probability": -0.5}, "(dropout): probability = -0.5: must be in [0, 1]"),
    ({"kind": "delay", "delay": -0.1}, "(delay): delay = -0.1: must be >= 0 s"),
    ({"kind": "saturation", "min": 0.2, "max": 0.1}, "(saturation): min = 0.2 is above max = 0.1: swap them"),
    ({"kind": "lead-brake", "decel": 0.0}, "(lead-brake): need decel > 0, min_speed >= 0 and at >= 0"),
    ({"kind": "lead-brake", "min_speed": -1.0}, "(lead-brake): need decel > 0, min_speed >= 0 and at >= 0"),
    ({"kind": "lead-brake", "at": -1.0}, "(lead-brake): need decel > 0, min_speed >= 0 and at >= 0"),
    ({"kind": "lead-lane-change", "duration": 0.0}, "(lead-lane-change): need duration > 0 and at >= 0"),
    ({"kind": "lead-lane-change", "at": -0.5}, "(lead-lane-change): need duration > 0 and at >= 0"),
])
def test_bad_fault_settings_name_the_entry_and_what_to_do(entry, words):
    with pytest.raises(ScenarioError) as caught:
        parse_faults([{"kind": "bias"}, entry], "s.toml")
    assert str(caught.value) == f"s.toml: faults[1] {words}"


@pytest.mark.parametrize("entry, words", [
    ({"kind": "noise", "std": math.nan}, "s.toml: faults[0].std = nan: expected a finite number"),
    ({"kind": "bias", "value": "big"}, "s.toml: faults[0].value = 'big': expected a number"),
    ({"kind": "bias", "vlaue": 1.0}, "s.toml: unknown key 'faults[0].vlaue': did you mean "
                                     "'faults[0].value'?"),
    ({"std": 1.0}, "s.toml: faults[0].kind = None: use one of noise, bias, dropout, delay, "
                   "saturation, stuck, lead-brake, lead-lane-change"),
])
def test_a_wrong_key_or_type_names_the_file_and_the_entry(entry, words):
    with pytest.raises(ScenarioError) as caught:
        parse_faults([entry], "s.toml")
    assert str(caught.value) == words


@pytest.mark.parametrize("boundary", [
    {"kind": "bias", "start": 0.0, "end": 0.1},
    {"kind": "noise", "std": 0.0},
    {"kind": "dropout", "probability": 0.0},
    {"kind": "dropout", "probability": 1.0},
    {"kind": "delay", "delay": 0.0},
    {"kind": "saturation", "min": 0.1, "max": 0.1},
    {"kind": "lead-brake", "at": 0.0, "min_speed": 0.0, "decel": 0.5},
    {"kind": "lead-lane-change", "at": 0.0, "duration": 0.5},
])
def test_settings_on_the_boundary_are_accepted(boundary):
    assert len(parse_faults([boundary], "s.toml")) == 1


@pytest.mark.parametrize("raw", [{"kind": "bias"}, [{"kind": "bias"}, "stuck"], "bias"])
def test_faults_must_be_a_list_of_tables(raw):
    with pytest.raises(ScenarioError, match=r"^s.toml: 'faults' must be a list of tables \(\[\[faults\]\]\)$"):
        parse_faults(raw, "s.toml")


@pytest.mark.parametrize("kind", ["lead-brake", "lead-lane-change"])
def test_at_most_one_of_each_lead_manoeuvre(kind):
    with pytest.raises(ScenarioError, match="at most one lead-brake and one lead-lane-change"):
        parse_faults([{"kind": kind}, {"kind": kind}], "s.toml")
    parse_faults([{"kind": "lead-brake"}, {"kind": "lead-lane-change"}], "s.toml")
