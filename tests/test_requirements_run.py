"""Requirements on real runs: verdicts in the summary, the JSON, the .rrd, JUnit and the
exit code of the real command; the derived signals against hand computations."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import testbench
from testbench.config.scenario import load_scenario
from testbench.assembly.metrics import rectangle_clearance, rectangle_corners
from testbench.assembly.requirement_signals import rate_over, requirement_signals
from testbench.core.observers import Geometry
from testbench.recording.reader import read_recording, read_texts
from testbench.requirements import from_command_line

DELAY = 'faults=[{kind = "delay", signal = "y", delay = 0.1}]'
"""The paper's 0.1 s measurement delay: the paper's PID collides with it (test_faults)."""
CLEARANCE = "always (clearance > 0.5)"


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "testbench", "run", *args],
                          capture_output=True, text=True, timeout=300)


def test_a_colliding_pid_exits_3_and_its_junit_report_holds_the_violation(tmp_path):
    junit = tmp_path / "report.xml"
    done = run_cli("--ctrl", "pid", "--require", CLEARANCE, "--set", DELAY, "--no-record",
                   "--junit", str(junit))
    assert done.returncode == 3, done.stderr
    assert done.stderr.strip() == "testbench: requirement violated: require-1"
    root = ET.parse(junit).getroot()
    assert root.tag == "testsuites" and root.get("failures") == "1"
    (suite,) = root.findall("testsuite")
    assert suite.get("name") == "overtake/pid" and suite.get("tests") == "1"
    (case,) = suite.findall("testcase")
    (failure,) = case.findall("failure")
    assert case.get("name") == "require-1" and CLEARANCE in failure.text

    # the time of violation: the first row where the cars' rectangles come within 0.5 m
    r = testbench.run(controller="pid", overrides=[DELAY], record=False)
    g = Geometry()
    ego = rectangle_corners(r.signals["x"], r.signals["y"], r.signals["theta"],
                            g.car_length, g.car_width)
    lead = rectangle_corners(r.signals["lead_x"], r.signals["lead_y"], np.zeros_like(r.times),
                             g.car_length, g.car_width)
    first = r.times[np.flatnonzero(rectangle_clearance(ego, lead) < 0.5)[0]]
    assert f"(violated at t = {first:.6g} s)" in failure.get("message")
    assert r.summary.collision


def test_without_the_fault_the_same_command_exits_0(tmp_path):
    junit = tmp_path / "report.xml"
    done = run_cli("--ctrl", "pid", "--require", CLEARANCE, "--no-record", "--junit", str(junit))
    assert done.returncode == 0, done.stderr
    root = ET.parse(junit).getroot()
    assert root.get("tests") == "1" and root.get("failures") == "0"
    assert root.find("testsuite/testcase/failure") is None


def test_the_readme_command_meets_the_papers_limits():
    done = run_cli("kinematic-bicycle", "--scenario", "overtake", "--ctrl", "mpc-sloped",
                   "--no-record")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    rows = lines[lines.index("requirements") + 1:][:5]
    assert [row.split()[0] for row in rows] == [r.name for r in load_scenario("overtake").requirements]
    assert all(row.split()[1:3] == ["holds,", "robustness"] for row in rows), rows


def test_a_bad_requirement_stops_the_run_before_it_starts(tmp_path):
    out = tmp_path / "never.rrd"
    done = run_cli("--require", "always (clearence > 0.5)", "--out", str(out))
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "testbench: error: --require 'always (clearence > 0.5)': unknown signal 'clearence' "
        "(did you mean 'clearance'?); signals: " + done.stderr.split("signals: ")[1].strip())
    assert "clearance_lead" in done.stderr and "delta_rate" in done.stderr
    assert not out.exists()


def test_verdicts_reach_the_summary_json_and_the_recording(tmp_path):
    """The PID of the paper, on the scenario's own requirements: no collision, and eq. (25c)
    broken, since it has no limit on its steering rate."""
    out = tmp_path / "pid.rrd"
    r = testbench.run(controller="pid", out=out)
    verdicts = {v.name: v for v in r.verdicts}
    assert list(verdicts) == ["no-collision", "eq25a-steering", "eq25b-lateral-position",
                              "eq25c-steering-rate", "eq25d-heading"]
    no_collision, rate = verdicts["no-collision"], verdicts["eq25c-steering-rate"]
    assert no_collision.holds and no_collision.robustness == pytest.approx(r.summary.min_clearance)
    assert not rate.holds and [v for v in r.verdicts if not v.holds] == [rate]
    summary = json.loads(r.summary_path.read_text())
    assert summary["requirements"][3] == {
        "name": "eq25c-steering-rate", "formula": "always (abs(delta_rate) <= 0.05)",
        "robustness": rate.robustness, "holds": False, "violated_at": rate.violated_at}
    assert re.search(rf"\nrequirements\n(  .*\n)*  eq25c-steering-rate +VIOLATED at t = "
                     rf"{rate.violated_at:.4g} s, robustness {rate.robustness:.4g}  \(",
                     r.summary.table())

    series = read_recording(out)
    t, rho = series["requirements/no-collision"]
    np.testing.assert_allclose(t, r.times, atol=1e-9)
    np.testing.assert_allclose(rho, no_collision.rho)
    log = read_texts(out)["requirements/log"]
    (when, text), = [entry for entry in log if "eq25c-steering-rate" in entry[1]]
    assert when == pytest.approx(rate.violated_at) and text.startswith(
        f"eq25c-steering-rate violated at t = {rate.violated_at:.4g} s")


def test_requirements_replace_the_scenarios_in_the_api():
    r = testbench.run(controller="pid", record=False, duration=2.0,
                      requirements=from_command_line(["always (lane >= 0)"]))
    assert [v.name for v in r.verdicts] == ["require-1"] and r.verdicts[0].holds


# -- derived signals by hand ---------------------------------------------------------------

# The signed clearance by hand and against the corner formula: test_signed_clearance.py


def test_steering_rate_of_a_held_input_is_its_step_over_the_period():
    t = np.round(np.arange(301) * 0.01, 10)
    delta = 0.015 * np.floor(t / 0.3 + 1e-9)  # +0.015 rad at every 0.3 s call
    rate = rate_over(t, delta, 0.3)
    np.testing.assert_allclose(rate[t >= 0.3], 0.05, atol=1e-12)
    assert np.all(rate[t < 0.3] == 0.0)


def test_lane_and_off_road_by_hand():
    t = np.array([0.0, 0.01, 0.02])
    signals = {"time": t, "x": np.zeros(3), "y": np.array([2.5, 7.0, 10.2]),
               "theta": np.zeros(3), "delta": np.zeros(3)}
    g = Geometry(lane_width=5.0, n_lanes=2, car_length=4.7, car_width=1.8)
    s = requirement_signals(signals, g)
    np.testing.assert_array_equal(s["lane"], [0, 1, 2])
    # half width 0.9: 2.5 - 0.9 from the right edge; 10 - 7.9; 0.2 + 0.9 beyond the left edge
    np.testing.assert_allclose(s["off_road"], [-1.6, -2.1, 1.1])


def test_a_scenarios_requirement_on_a_signal_the_run_cannot_have_is_not_evaluated(tmp_path):
    """lane-change has no lead car: its own clearance requirement is set aside and said so;
    the same formula asked for on the command line is an error before the run."""
    scenario = tmp_path / "lc.toml"
    scenario.write_text((Path(testbench.__file__).parent / "scenarios" / "lane-change.toml")
                        .read_text() + '\n[[requirements]]\nname = "apart"\n'
                        'formula = "always (clearance > 1)"\n')
    done = run_cli("--scenario", str(scenario), "--ctrl", "pid", "--no-record")
    assert done.returncode == 0, done.stderr
    assert "  apart  not evaluated (this run has no 'clearance')  (always (clearance > 1))" \
        in done.stdout.splitlines()
    asked = run_cli("--scenario", str(scenario), "--ctrl", "pid", "--no-record",
                    "--require", "always (clearance > 1)")
    assert asked.returncode == 2 and "unknown signal 'clearance'" in asked.stderr


def test_a_run_that_fails_midway_is_judged_on_its_rows_and_exits_1(tmp_path):
    """The plant's output turns NaN at 0.5 s (a fault injected on purpose): the run stops
    there; the requirements are judged on the rows before it, the JUnit report says both."""
    plant = tmp_path / "failing.py"
    plant.write_text(textwrap.dedent(f"""\
        import sys
        import numpy as np
        sys.path.insert(0, {str(Path(testbench.__file__).parent.parent / "examples")!r})
        from unicycle import Unicycle

        class Failing(Unicycle):
            def do_step(self, t, dt):
                super().do_step(t, dt)
                self.t = t + dt

            def get_outputs(self):
                out = super().get_outputs()
                return out * np.nan if getattr(self, "t", 0.0) >= 0.5 - 1e-9 else out
        """))
    junit = tmp_path / "report.xml"
    done = run_cli(f"{plant}:Failing", "--ctrl", "pid", "--scenario", "lane-change",
                   "--no-record", "--junit", str(junit), "--require", "always (y < 100)",
                   "--require", "eventually[0:2] (y > 9)")
    assert done.returncode == 1 and "testbench: run failed: " in done.stderr, done.stderr
    suite = ET.parse(junit).getroot().find("testsuite")
    cases = {case.get("name"): case for case in suite.findall("testcase")}
    assert list(cases) == ["require-1", "require-2", "run"]
    assert suite.get("failures") == "1" and suite.get("errors") == "1"
    assert cases["require-1"].find("failure") is None
    # y never passes 9 before the failure; the window of 2 s is cut at the last good row
    message = cases["require-2"].find("failure").get("message")
    last = float(re.search(r"violated at t = ([\d.]+) s", message)[1])
    assert 0.4 < last < 0.5
    assert "not finite" in cases["run"].find("error").get("message")


def test_set_requirements_to_nothing_runs_without_them():
    r = testbench.run(controller="pid", record=False, duration=1.0, overrides=["requirements=[]"])
    assert r.verdicts == [] and r.summary.requirements == [] and "requirements" not in \
        r.summary.table().splitlines()
