"""The PID and the overtake reference call by call, against sequences computed by hand.

Gains chosen so the sums are short: kc = 1, ki = 0.5, kd = 0.2, 0.1 s, |delta| <= 0.5.
delta = kc e + ki (I + e T) - kd (y - y_prev) / T, saturated; I += e T unless the output
saturates and the error drives it further into saturation (conditional integration).
"""

import math

import numpy as np
import pytest

from controllers.pid import Pid, PidSettings
from controllers.reference import LaneReference, OvertakeReference
from testbench.core.errors import ScenarioError


def _pid():
    return Pid(PidSettings(kc=1.0, ki=0.5, kd=0.2, period=0.1, delta_max=0.5))


def _call(block, y, y_ref, t=0.0):
    return float(block.step(t, np.array([y, y_ref]))[0])


# (y, y_ref) -> (delta, integral after the call, unsaturated, status), by hand:
HAND = [
    # e = 0.3, no rate yet: 0.3 + 0.5 (0 + 0.03) = 0.315; integrates
    ((0.0, 0.3), (0.315, 0.03, 0.315, "ok")),
    # e = 0.9, rate 1: 0.9 + 0.5 (0.03 + 0.09) - 0.2 = 0.76 -> 0.5; e drives it further: holds
    ((0.1, 1.0), (0.5, 0.03, 0.76, "saturated")),
    # e = 0.9, rate 0: 0.9 + 0.06 = 0.96 -> 0.5; holds again (without anti-windup I = 0.21)
    ((0.1, 1.0), (0.5, 0.03, 0.96, "saturated")),
    # e = 0.2, rate 7: 0.2 + 0.5 (0.03 + 0.02) - 1.4 = -1.175 -> -0.5; e > 0 pulls back out
    # of the (negative) saturation: integrates
    ((0.8, 1.0), (-0.5, 0.05, -1.175, "saturated")),
    # e = 0.2, rate 0: 0.2 + 0.5 (0.05 + 0.02) = 0.235; integrates
    ((0.8, 1.0), (0.235, 0.07, 0.235, "ok")),
    # e = -0.9, rate 11: -0.9 + 0.5 (0.07 - 0.09) - 2.2 = -3.11 -> -0.5; e < 0 drives it
    # further: holds
    ((1.9, 1.0), (-0.5, 0.07, -3.11, "saturated")),
]


def test_the_pid_follows_the_hand_computed_sequence_with_anti_windup():
    pid = _pid()
    for (y, y_ref), (delta, integral, unsat, status) in HAND:
        assert _call(pid, y, y_ref) == pytest.approx(delta, abs=1e-12)
        d = pid.diagnostics
        assert d.status == status
        assert d.scalars["integral"] == pytest.approx(integral, abs=1e-12)
        assert d.scalars["error"] == pytest.approx(y_ref - y, abs=1e-12)
        assert d.scalars["unsaturated"] == pytest.approx(unsat, abs=1e-12)


def test_the_derivative_acts_on_the_measurement_not_on_a_reference_step():
    pid = _pid()
    _call(pid, 2.5, 2.5)
    # the reference steps by 0.1 m, y stays: only kc and ki act, no derivative kick
    assert _call(pid, 2.5, 2.6) == pytest.approx(0.1 + 0.5 * 0.01, abs=1e-12)
    # y moves by 0.05 m in 0.1 s: -kd * 0.5 on top of e = 0.05
    assert _call(pid, 2.55, 2.6) == pytest.approx(0.05 + 0.5 * (0.01 + 0.005) - 0.1, abs=1e-12)


def test_reset_forgets_the_integral_and_the_last_measurement():
    pid = _pid()
    _call(pid, 0.0, 0.3)
    _call(pid, 0.2, 0.3)
    pid.reset()
    assert pid.diagnostics is None
    assert _call(pid, 5.0, 5.3) == pytest.approx(0.315, abs=1e-12)  # as the first call


def test_the_paper_gains_saturate_at_pi_over_8():
    pid = Pid(PidSettings())
    assert _call(pid, 2.5, 7.5) == math.pi / 8  # 0.13 * 5 + 0.001 * 0.5 = 0.6505 > 0.3927
    assert pid.diagnostics.scalars["unsaturated"] == pytest.approx(0.6505, abs=1e-12)
    assert _call(pid, 2.5, -2.5) == -math.pi / 8
    assert Pid(PidSettings()).diagnostics is None  # no call yet
    assert pid.period == 0.1 and pid.inputs == ("y", "y_ref") and pid.outputs == ("delta",)


@pytest.mark.parametrize("settings, words", [
    (PidSettings(delta_max=0.0), "pid.delta_max = 0.0: must be > 0 rad"),
    (PidSettings(delta_max=math.nan), "pid.delta_max = nan: must be > 0 rad"),
    (PidSettings(kc=math.inf), "pid.kc: must be a finite number"),
    (PidSettings(ki=math.nan), "pid.ki: must be a finite number"),
    (PidSettings(kd=-math.inf), "pid.kd: must be a finite number"),
])
def test_bad_pid_settings_are_refused_with_the_field(settings, words):
    with pytest.raises(ScenarioError) as caught:
        Pid(settings)
    assert str(caught.value) == words


def test_the_lane_reference_is_constant():
    ref = LaneReference(7.5, 0.1, name="ref")
    ref.reset()
    assert ref.diagnostics is None  # nothing to report, not an empty report
    assert ref.step(3.0, np.array([]))[0] == 7.5 and ref.name == "ref" and ref.period == 0.1


def test_the_overtake_reference_switches_at_x_s_ahead_and_back_at_x_s_behind():
    ref = OvertakeReference(travel_y=2.5, passing_y=7.5, x_s=20.0, period=0.1)
    assert ref.diagnostics is None  # no call yet

    def aim(x, lead_x):
        return float(ref.step(0.0, np.array([x, lead_x]))[0]), ref.diagnostics.status

    assert aim(0.0, 20.0) == (2.5, "travelling")  # gap 20: not closer than x_s
    assert ref.diagnostics.scalars == {"gap": 20.0}
    assert aim(0.5, 20.0) == (7.5, "passing")  # gap 19.5 < 20
    assert aim(40.0, 20.0) == (7.5, "passing")  # 20 m ahead: not yet beyond x_s
    assert aim(40.5, 20.0) == (2.5, "travelling")  # 20.5 m ahead: back
    assert aim(40.5, 20.0) == (2.5, "travelling")  # a lead car behind does not trigger it
    ref.reset()
    assert aim(10.0, 10.0) == (7.5, "passing")  # gap 0 counts as ahead
