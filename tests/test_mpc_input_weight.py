"""mpc.R: eq. (11)'s input weight ||u||^2_R, which eq. (12) as printed drops.

Checked against the independent transcription (tests/oracles/mpc_reference.py: states as
variables, explicit slacks, qpOASES / ipopt), which carries the same R * sum u^2 term; and
on the command line, where it is what makes Fig. 8's q matter.
"""

import re
import subprocess
import sys

import numpy as np
import pytest

from controllers.mpc import MpcSettings, make_mpc
from oracles import mpc_reference as ref
from test_mpc_elliptical import overtake_calls
from test_mpc_qp import assert_matches, call, sample_problems


@pytest.mark.parametrize("settings", [MpcSettings.lane_change(R=1.0),
                                      MpcSettings.lane_change(q=0.01, R=1.0),
                                      MpcSettings.lane_change(q=10.0, N=20, T=0.05, R=0.3)])
def test_lane_change_with_R_matches_the_reference(settings):
    block = make_mpc("mpc", settings)
    for prob in sample_problems(3, 6, lead=False):
        assert_matches(call(block, prob), ref.solve_qp("mpc", settings, prob))


@pytest.mark.parametrize("name", ["mpc-straight", "mpc-sloped"])
def test_overtaking_qps_with_R_match_the_reference(name):
    s = MpcSettings(R=1.0)
    block = make_mpc(name, s)
    for prob in sample_problems(4, 8):
        assert_matches(call(block, prob), ref.solve_qp(name, s, prob))


def test_elliptical_with_R_is_a_kkt_point_of_the_nlp():
    s = MpcSettings(R=1.0)
    for k, (prob, d, _) in enumerate(overtake_calls(s, 30)):
        if k % 5:
            continue
        assert d.status in ("ok", "slack"), d.status
        r = ref.solve_nlp("mpc-elliptical", s, prob, u_guess=d.arrays["plan"])
        assert r.success
        assert d.scalars["cost"] == pytest.approx(r.cost, rel=1e-6, abs=1e-6)
        assert d.arrays["plan"][0] == pytest.approx(r.u[0], abs=1e-5)


def test_R_changes_the_plan_and_q_then_matters():
    """Under R = 0 q only scales the cost (same plan for every q); under R = 1 it does not."""
    prob = ref.Problem(0.0, 2.5, 0.0, 0.0)

    def plan(**changes):
        return call(make_mpc("mpc", MpcSettings.lane_change(**changes)), prob).arrays["plan"]

    np.testing.assert_allclose(plan(q=0.01)[:-1], plan(q=100.0)[:-1], atol=1e-9)
    assert np.max(np.abs(plan(q=0.01, R=1.0) - plan(q=100.0, R=1.0))) > 0.03


def _lane_change_time(*sets: str) -> float:
    args = [a for s in sets for a in ("--set", s)]
    done = subprocess.run([sys.executable, "-m", "testbench", "run", "--scenario", "lane-change",
                           "--ctrl", "mpc", "--no-record", *args],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    line = next(l for l in done.stdout.splitlines() if l.startswith("lane-change time"))
    return float(line.split()[-2])


def test_set_mpc_R_makes_q_matter_on_the_command_line():
    """Fig. 8's q sweep: the same lane-change time for every q as printed, not with R = 1."""
    assert _lane_change_time("mpc.q=0.01") == _lane_change_time("mpc.q=100") == 0.63
    slow, fast = _lane_change_time("mpc.R=1", "mpc.q=0.01"), _lane_change_time("mpc.R=1", "mpc.q=100")
    assert slow == 0.83 and fast == 0.63


@pytest.mark.parametrize("value", ["-1", "nan", "inf"])
def test_a_bad_R_is_one_line_and_exit_2(value):
    done = subprocess.run([sys.executable, "-m", "testbench", "run", "--scenario", "lane-change",
                           "--ctrl", "mpc", "--no-record", "--set", f"mpc.R={value}"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 2
    assert re.search(r"mpc(\.| setting )R = ", done.stderr), done.stderr
    assert "Traceback" not in done.stderr and len(done.stderr.strip().splitlines()) == 1
