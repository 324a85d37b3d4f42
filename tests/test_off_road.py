"""A car that leaves the road or loses control, in the summary, its JSON and the sweeps.

The edge geometry is checked on hand-made traces against corners written out by hand; the
tyre's peak slip against a brute-force maximum of the tyre force; the README's mu = 0.3
example against its own recording, read back from the .rrd.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import testbench
from testbench.assembly.metrics import summarize
from testbench.assembly.off_road import pacejka_peak_slip
from testbench.core.observers import Geometry
from testbench.recording import read_recording
from testbench.studies.sweep import SweepSettings, read_table, report, run_study
from testbench.studies.sweep.columns import METRIC_COLUMNS
from testbench.studies.sweep.executors import InlineExecutor

README = Path(__file__).parents[1] / "README.md"
L, W = 4.7, 1.8  # the study car (scenario.vehicle)
DEFAULT_TYRE = (15.47203946601051, 1.3507, -0.0074722)  # the dynamic single-track's B, C, E


def _summary(t, y, theta, beta=None, peak_slip=None, lanes=2):
    signals = {"time": t, "x": 30.0 * t, "y": y, "theta": theta, "delta": np.zeros_like(t)}
    if beta is not None:
        signals["beta"] = beta
    return summarize(signals, scenario="hand", controller="none", plant="hand",
                     passing_y=7.5, lane_width=5.0, geometry=Geometry(5.0, lanes, L, W),
                     wall_times=[], overruns=0, statuses=[], fallbacks=0, failure=None,
                     peak_slip=peak_slip)


def _rows(table: str) -> dict[str, str]:
    """The summary table's rows: name -> value (the columns are two spaces or more apart;
    the command's other lines, such as where the recording went, have no such gap)."""
    pairs = (re.split(r"\s{2,}", line, maxsplit=1) for line in table.splitlines())
    return dict(pair for pair in pairs if len(pair) == 2)


def _lowest_corner(y: float, theta: float) -> float:
    """The four corners of the turned car written out; the lowest one's y."""
    c, s = math.cos(theta), math.sin(theta)
    corners = [(+L / 2, +W / 2), (-L / 2, +W / 2), (-L / 2, -W / 2), (+L / 2, -W / 2)]
    return min(y + s * dx + c * dy for dx, dy in corners)


# --- the edge geometry, by hand ---------------------------------------------------------

def test_a_car_at_y_095_turned_by_theta_touches_the_edge():
    # Straight, the car's side is 0.95 - 0.9 = 0.05 m from the edge y = 0; turned by theta
    # its rear corner comes down by 2.35 sin(theta) - 0.9 (1 - cos(theta)).
    assert _lowest_corner(0.95, 0.0) == pytest.approx(0.05)
    assert _lowest_corner(0.95, 0.01) == pytest.approx(0.95 - 2.35 * math.sin(0.01)
                                                       - 0.9 * math.cos(0.01))
    assert _lowest_corner(0.95, 0.01) > 0.0 > _lowest_corner(0.95, 0.03)
    # The angle where it touches: 2.35 sin(theta) + 0.9 cos(theta) = 0.95, i.e.
    # R sin(theta + phi) = 0.95 with R = hypot(2.35, 0.9), phi = atan2(0.9, 2.35).
    touch = math.asin(0.95 / math.hypot(2.35, 0.9)) - math.atan2(0.9, 2.35)
    assert _lowest_corner(0.95, touch) == pytest.approx(0.0, abs=1e-12)
    assert touch == pytest.approx(0.021366, abs=1e-6)

    t = np.round(np.arange(0.0, 5.0 + 1e-9, 0.01), 10)
    for sign in (1.0, -1.0):  # turned left or right: the rear or the front corner touches
        s = _summary(t, np.full_like(t, 0.95), sign * 0.01 * t)  # theta 0 -> 0.05 rad
        first = t[np.flatnonzero(0.01 * t > touch)[0]]
        assert s.left_road and s.left_road_time == pytest.approx(first) == pytest.approx(2.14)
        assert s.left_road_edge == "beyond y = 0"
        assert _rows(s.table())["left the road"] == "yes, at t = 2.14 s (beyond y = 0)"
        assert not s.lost_control and _rows(s.table())["lost control"] == "no"
    straight = _summary(t, np.full_like(t, 0.95), np.zeros_like(t))
    assert straight.left_road is False and straight.left_road_time is None


def test_the_far_edge_is_lanes_times_lane_width():
    t = np.array([0.0, 0.1, 0.2])
    theta = np.array([0.0, 0.0, 0.03])
    s = _summary(t, np.full(3, 10.0 - 0.95), theta)  # the mirror image of y = 0.95
    assert s.left_road_time == 0.2 and s.left_road_edge == "beyond y = 10"
    three = _summary(t, np.full(3, 10.0 - 0.95), theta, lanes=3)  # a 15 m road: inside
    assert three.left_road is False
    # the centre on the road but the side beyond: 0.89 m from the edge, straight
    assert _summary(t, np.full(3, 0.89), np.zeros(3)).left_road_time == 0.0


def test_lost_control_by_theta_or_by_slip_whichever_first():
    t = np.round(np.arange(0.0, 3.0 + 1e-9, 0.1), 10)
    y = np.full_like(t, 5.0)
    theta = 1.0 * t  # beyond pi/2 = 1.5708 from t = 1.6
    s = _summary(t, y, theta)
    assert s.lost_control and s.lost_control_time == pytest.approx(1.6)
    assert s.lost_control_reason == "|theta| > pi/2" and s.tyre_peak_slip is None
    beta = 0.1 * t  # beyond 0.149 rad from t = 1.5
    slip = _summary(t, y, theta, beta, peak_slip=0.149)
    assert slip.lost_control_time == pytest.approx(1.5)
    assert slip.lost_control_reason == "|beta| > tyre peak slip 0.149 rad"
    assert (_rows(slip.table())["lost control"]
            == "yes, at t = 1.5 s (|beta| > tyre peak slip 0.149 rad)")
    assert _summary(t, y, theta, beta).lost_control_time == pytest.approx(1.6)  # no peak
    calm = _summary(t, y, 0.5 * np.sin(t), 0.1 * np.sin(t), peak_slip=0.149)
    assert calm.lost_control is False and calm.lost_control_time is None


# --- the tyre's peak slip -----------------------------------------------------------------

def _brute_force_peak(b: float, c: float, e: float) -> tuple[float, float]:
    """The slip angle of the largest force on a 1e-6 rad grid, and the grid step."""
    a = np.linspace(0.0, 0.5, 500_001)
    force = np.sin(c * np.arctan(b * a - e * (b * a - np.arctan(b * a))))
    return float(a[np.argmax(force)]), float(a[1] - a[0])


@pytest.mark.parametrize("tyre", [DEFAULT_TYRE, (10.0, 1.9, 0.97), (12.0, 1.3, -1.0)])
def test_peak_slip_is_where_the_pacejka_force_peaks(tyre):
    peak, step = _brute_force_peak(*tyre)
    assert pacejka_peak_slip(*tyre) == pytest.approx(peak, abs=step)
    assert pacejka_peak_slip(tyre[0], 1.0, tyre[2]) is None  # C <= 1: no peak


@pytest.mark.parametrize("implementation", ["fmu", "python"])
def test_the_peak_comes_from_the_tyre_of_the_model_that_ran(implementation):
    b, _, e = DEFAULT_TYRE
    runs = {}
    for c in (1.3507, 1.8):
        result = testbench.run("dynamic-single-track", "pid", "lane-change", duration=0.5,
                               overrides=[f'plant.implementation="{implementation}"',
                                          f"plant.C={c}"], record=False)
        runs[c] = result.summary.tyre_peak_slip
        peak, step = _brute_force_peak(b, c, e)
        assert runs[c] == pytest.approx(peak, abs=step)
    assert runs[1.3507] == pytest.approx(0.14903, abs=1e-5)  # 8.54 deg
    assert runs[1.8] < runs[1.3507]  # a sharper peak, at less slip
    # a plant that reports no beta, or whose tyre is no B, C, E one: only theta counts
    for other in ("kinematic-bicycle", "commonroad-st"):
        assert testbench.run(other, "pid", "lane-change", duration=0.5,
                             record=False).summary.tyre_peak_slip is None


# --- whole runs ---------------------------------------------------------------------------

def test_the_readme_example_left_the_road_and_lost_control(tmp_path):
    command = "testbench run dynamic-single-track --ctrl mpc-sloped --set plant.mu=0.3"
    assert command in " ".join(README.read_text().split())
    out = tmp_path / "mu03.rrd"
    done = subprocess.run([sys.executable, "-m", *command.split(), "--out", str(out)], capture_output=True, text=True, timeout=300)
    # 3: off the road, its y and theta break the overtake scenario's eq. (25b) and (25d)
    assert done.returncode == 3 and done.stderr == (
        "testbench: requirement violated: eq25b-lateral-position, eq25d-heading\n"), done.stderr
    summary = json.loads(out.with_name("mu03.summary.json").read_text())
    assert summary["collision"] is False  # it never touched the lead car ...
    assert summary["left_road"] is True and summary["lost_control"] is True  # ... but this
    rows = _rows(done.stdout.strip())
    assert rows["left the road"] == f"yes, at t = {summary['left_road_time']:.4g} s (beyond y = 10)"
    assert rows["lost control"] == (f"yes, at t = {summary['lost_control_time']:.4g} s "
                                    f"(|beta| > tyre peak slip 0.149 rad)")
    assert rows["collision"] == "no" and rows["tyre peak slip"] == "0.149 rad (8.54 deg)"

    recording = read_recording(out)
    t, y = recording["signals/y"]
    theta, beta = recording["signals/theta"][1].ravel(), recording["signals/beta"][1].ravel()
    y = y.ravel()
    # the first row with a corner above y = 10 (the four corners by hand)
    c, s = np.cos(theta), np.sin(theta)
    top = np.max([y + s * dx + c * dy for dx in (L / 2, -L / 2) for dy in (W / 2, -W / 2)],
                 axis=0)
    assert summary["left_road_time"] == t[np.flatnonzero(top > 10.0)[0]]
    assert 1.0 < summary["left_road_time"] < 4.0 and y[-1] > 100.0  # spun off, far away
    peak = summary["tyre_peak_slip"]
    assert summary["lost_control_time"] == t[np.flatnonzero(np.abs(beta) > peak)[0]]
    assert summary["lost_control_time"] < t[np.flatnonzero(np.abs(theta) > np.pi / 2)[0]]
    readme = " ".join(README.read_text().split())
    assert (f"`left the road yes, at t = {summary['left_road_time']:.4g} s (beyond y = 10)`"
            in readme)
    assert (f"`lost control yes, at t = {summary['lost_control_time']:.4g} s (|beta| > tyre "
            f"peak slip 0.149 rad)`" in readme)
    assert (f"min clearance {summary['min_clearance']:.3g} m" in readme
            and f"max |theta| {summary['max_abs_theta']:.3g} rad" in readme
            and f"ends {summary['final_y']:.0f} m" in readme)


def test_a_normal_overtake_is_not_flagged():
    kinematic = testbench.run(record=False)  # the built-in overtake: PID, kinematic bicycle
    assert kinematic.ok and kinematic.summary.collision is False
    assert kinematic.summary.left_road is False and kinematic.summary.lost_control is False
    rows = _rows(kinematic.summary.table())
    assert rows["left the road"] == "no" and rows["lost control"] == "no"
    # the dynamic plant at 15 m/s: its slip is checked against the tyre's peak, and stays below
    slow = testbench.run("dynamic-single-track", "mpc-sloped",
                         overrides=["plant.v=15", "lead.v=10"], record=False)
    s = slow.summary
    assert s.left_road is False and s.lost_control is False and s.collision is False
    assert s.tyre_peak_slip is not None
    assert np.abs(slow.signals["beta"]).max() < 0.1 * s.tyre_peak_slip
    assert "(`--set plant.v=15 --set lead.v=10`) the MPC stays on the road" in " ".join(
        README.read_text().split())


def test_collision_is_a_dash_without_a_lead_car(tmp_path):
    out = tmp_path / "lc.rrd"
    done = subprocess.run([sys.executable, "-m", "testbench", "run", "--scenario",
                           "lane-change", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = _rows(done.stdout.strip())
    assert rows["collision"] == "-" and rows["min clearance"] == "-"
    summary = json.loads(out.with_name("lc.summary.json").read_text())
    assert summary["collision"] is None and summary["min_clearance"] is None
    assert summary["left_road"] is False


# --- sweeps ---------------------------------------------------------------------------------

def test_the_sweep_table_and_report_show_who_left_the_road(tmp_path):
    study = tmp_path / "study.toml"
    study.write_text(textwrap.dedent("""\
        scenario = "overtake"
        duration = 4.0
        controllers = ["mpc-sloped"]
        plant = "dynamic-single-track"
        set = ["lead.v=10.0"]
        [grid]
        "plant.v" = [15.0, 30.0]
        "plant.mu" = [0.3, 1.0]
        """))
    run_study(study, SweepSettings(progress=False), executor=InlineExecutor())
    table = read_table(tmp_path / "study.parquet")
    for column in ("left_road", "left_road_time", "lost_control", "lost_control_time"):
        assert column in table.column_names and column in METRIC_COLUMNS
    rows = {(r["plant.v"], r["plant.mu"]): r for r in table.to_pylist()}
    for mu in (0.3, 1.0):
        assert rows[15.0, mu]["left_road"] is False and rows[15.0, mu]["lost_control"] is False
        assert rows[15.0, mu]["left_road_time"] is None
        fast = rows[30.0, mu]
        assert fast["completed"] and fast["collision"] is False
        assert fast["left_road"] is True and 1.0 < fast["left_road_time"] < 4.0
        assert fast["lost_control"] is True and fast["lost_control_time"] is not None
    # the sweep's row is the run's summary
    single = testbench.run("dynamic-single-track", "mpc-sloped", duration=4.0,
                           overrides=["lead.v=10.0", "plant.v=30.0", "plant.mu=0.3"],
                           record=False).summary
    assert rows[30.0, 0.3]["left_road_time"] == single.left_road_time
    assert rows[30.0, 0.3]["lost_control_time"] == single.lost_control_time

    text = report(tmp_path / "study.parquet", tmp_path / "rep").markdown.read_text()
    header = next(line for line in text.splitlines() if line.startswith("| controller"))
    cells = next(line for line in text.splitlines() if line.startswith("| mpc-sloped"))
    values = dict(zip(header.split("|"), cells.split("|"), strict=True))
    assert values[" left the road, rate "].strip() == "0.5"
    assert values[" lost control, rate "].strip() == "0.5"
    assert values[" collision rate "].strip() == "0"
    assert "## Left the road or lost control" in text and "2 of 4 completed runs" in text
    line = next(x for x in text.splitlines() if "plant.v = 30, plant.mu = 0.3" in x)
    assert (f"left the road at t = {rows[30.0, 0.3]['left_road_time']:.4g} s; lost control "
            f"at t = {rows[30.0, 0.3]['lost_control_time']:.4g} s") in line
    assert not any("plant.v = 15" in x for x in text.splitlines() if x.startswith("- `"))
