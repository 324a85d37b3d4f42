"""The PID of eq. (3) call by call against a sequence computed by hand, saturation and
anti-windup included: the integral does not grow while the output is saturated and the
error drives it further in, and grows again when the error pulls it out."""

import numpy as np
import pytest

from controllers.pid import Pid, PidSettings

# kc = 0.1, ki = 0.5, kd = 1, T = 1 s, |delta| <= 0.2: unsat = 0.1 e + 0.5 (I + e) - (y - y_prev)
CALLS = [  # (y, y_ref, delta, integral I after the call, status), by hand
    (0.0, 1.0, 0.2, 0.0, "saturated"),    # unsat 0.6: saturated, e > 0 drives it: I held
    (0.0, 1.0, 0.2, 0.0, "saturated"),    # the same (without anti-windup I = 2 here)
    (0.0, -0.1, -0.06, -0.1, "ok"),       # unsat -0.01 - 0.05 (without: 0.94, saturated)
    (0.0, -1.0, -0.2, -0.1, "saturated"),  # unsat -0.1 - 0.55 = -0.65: I held
    (0.0, 0.5, 0.2, -0.1, "saturated"),   # unsat 0.05 + 0.2 = 0.25: I held
    (0.0, 0.1, 0.01, 0.0, "ok"),          # unsat 0.01 + 0.5 (-0.1 + 0.1)
    (-1.0, -1.5, 0.2, -0.5, "saturated"),  # unsat -0.05 - 0.25 + 1 = 0.7, but e < 0 pulls
                                           # it out: I integrates
    (-1.0, -0.8, -0.13, -0.3, "ok"),      # unsat 0.02 + 0.5 (-0.5 + 0.2) - 0
]


def test_commands_and_integral_follow_the_hand_computed_sequence():
    pid = Pid(PidSettings(kc=0.1, ki=0.5, kd=1.0, period=1.0, delta_max=0.2))
    for k, (y, y_ref, delta, integral, status) in enumerate(CALLS):
        out = pid.step(float(k), np.array([y, y_ref]))
        assert out.shape == (1,)
        assert out[0] == pytest.approx(delta, abs=1e-15), f"call {k}"
        assert pid.diagnostics.scalars["integral"] == pytest.approx(integral, abs=1e-15), k
        assert pid.diagnostics.status == status, k


def test_reset_forgets_the_integral_and_the_last_measurement():
    pid = Pid(PidSettings(kc=0.1, ki=0.5, kd=1.0, period=1.0, delta_max=0.2))
    for k, (y, y_ref, *_) in enumerate(CALLS):
        pid.step(float(k), np.array([y, y_ref]))
    pid.reset()
    # as a first call: no rate from the last y (-1.0), no integral: 0.1 * 0.1 + 0.5 * 0.1
    assert pid.step(0.0, np.array([0.0, 0.1]))[0] == pytest.approx(0.06, abs=1e-15)
