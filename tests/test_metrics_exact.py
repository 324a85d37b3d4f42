"""The summary of a run on synthetic traces, every figure computed by hand.

Six rows 0.1 s apart: the ego car at 30 m/s climbing from the right lane (y = 2.5) past the
passing lane centre (7.5, lanes 5 m wide) and settling on it; a lead car 6 m ahead in the
right lane; cars 4.7 x 1.8 m (the study's). The summary's table is what a user reads after
every run, so its text is pinned too.
"""

import math

import numpy as np
import pytest

from testbench.assembly.metrics import (
    ControllerTiming, DiagnosticsLog, Summary, failed_solves, lateral_acceleration,
    max_lateral_acceleration, max_slack, requirement_row, role_row, slack_at_start, summarize,
    time_beyond,
)
from testbench.core.blocks import Diagnostics, SimulationEnded
from testbench.core.observers import Geometry, RunInfo

T = np.round(np.arange(6) * 0.1, 12)
Y = np.array([2.5, 5.5, 7.3, 7.9, 7.6, 7.5])


def _signals(**changes):
    signals = {"time": T, "x": 30.0 * T, "y": Y, "theta": np.zeros(6),
               "delta": np.array([0.0, 0.2, -0.3, 0.1, 0.0, 0.0]),
               "lead_x": 30.0 * T + 6.0, "lead_y": np.full(6, 2.5)}
    signals.update(changes)
    return {k: v for k, v in signals.items() if v is not None}


def _summarize(signals, **changes):
    args = dict(scenario="hand", controller="pid", plant="twin", passing_y=7.5, lane_width=5.0,
                geometry=Geometry(), wall_times=[], overruns=0, statuses=[], fallbacks=0,
                failure=None)
    args.update(changes)
    return summarize(signals, **args)


def test_the_lane_change_time_is_the_first_row_within_5_percent_of_a_lane():
    s = _summarize(_signals())
    # |y - 7.5| <= 0.25 first at y = 7.3 (t = 0.2); y = 5.5 is 2 m away (50 % would take it)
    assert s.lane_change_time == 0.2
    assert s.overshoot == pytest.approx(0.4, abs=1e-12)  # 7.9 - 7.5
    assert s.final_y == 7.5 and s.simulated_time == 0.5
    assert s.max_abs_delta == 0.3 and s.max_abs_theta == 0.0
    # rows at 0.1 ... 0.4 are beyond y = 5, each held 0.1 s; the last row holds no time
    assert s.time_in_left_lane == pytest.approx(0.4, abs=1e-12)
    assert s.completed and s.failure is None and s.ended_by is None and s.ended_at is None
    assert s.controller_errors == 0 and s.last_controller_error is None
    # exactly 5 % of a lane away (7.25 m) is within it
    edge = _summarize(_signals(y=np.array([2.5, 3.5, 7.25, 7.9, 7.6, 7.5])))
    assert edge.lane_change_time == 0.2


def test_a_run_that_never_gets_there_has_no_lane_change_time_and_no_overshoot():
    s = _summarize(_signals(y=np.full(6, 2.5)))
    assert s.lane_change_time is None and s.overshoot == 0.0 and s.time_in_left_lane == 0.0


def test_clearance_is_the_gap_between_the_rectangles_and_a_touch_is_a_collision():
    s = _summarize(_signals())
    # same lane, 6 m between centres: 6 - 4.7; later rows are further (diagonal)
    assert s.min_clearance == pytest.approx(1.3, abs=1e-12) and s.collision is False
    close = _summarize(_signals(lead_x=30.0 * T + 5.2))  # 0.5 m nose to tail: no collision
    assert close.min_clearance == pytest.approx(0.5, abs=1e-12) and close.collision is False
    beside = _summarize(_signals(lead_x=30.0 * T + 4.7, lead_y=np.full(6, 7.5)))
    assert beside.min_clearance == 0.0 and beside.collision is True  # touching at row 3
    none = _summarize(_signals(lead_x=None, lead_y=None))
    assert none.min_clearance is None and none.collision is None


def test_the_lateral_acceleration_comes_from_the_trace_without_ay():
    s = _summarize(_signals())
    # theta = 0: y'' by second differences, (y[k+1] - 2 y[k] + y[k-1]) / 0.01:
    # -120, -120, -90, 20
    assert s.max_lateral_acceleration == pytest.approx(120.0, rel=1e-9)
    assert s.lateral_acceleration_source == "trace"
    with_ay = _summarize(_signals(ay=np.array([np.nan, 1.0, -4.5, 2.0, 0.0, 0.0])))
    assert with_ay.max_lateral_acceleration == 4.5 and with_ay.lateral_acceleration_source == "ay"


def test_controller_timing_statuses_and_failed_solves():
    s = _summarize(_signals(), wall_times=[0.001, 0.003, 0.002], overruns=1,
                   statuses=["ok", "fallback-infeasible", "ok", "error"], fallbacks=1,
                   errors=1, last_error="t = 0.2 s: ValueError: bad",
                   scalars={"max_slack": np.array([np.nan, 0.1, 0.3])})
    assert s.controller_timing == ControllerTiming(
        calls=3, median_ms=2.0, p95_ms=pytest.approx(2.9), max_ms=3.0, total_ms=6.0, overruns=1)
    assert s.statuses == {"ok": 2, "fallback-infeasible": 1, "error": 1}
    assert s.failed_solves == 2 and s.fallbacks == 1
    assert s.controller_errors == 1 and s.last_controller_error == "t = 0.2 s: ValueError: bad"
    assert s.max_slack == 0.3 and s.max_slack_at_start is False
    assert _summarize(_signals()).controller_timing is None
    assert _summarize(_signals()).max_slack is None
    assert _summarize(_signals()).max_slack_at_start is None
    # the overtake's start inside the keep-out: the first call's slack is the largest
    start = _summarize(_signals(), scalars={"max_slack": np.array([4.5, 1.0, 0.0])})
    assert start.max_slack == 4.5 and start.max_slack_at_start is True


def test_a_failed_and_an_ended_run_say_so():
    failed = _summarize(_signals(), failure="t = 0.5 s: output x is not finite")
    assert failed.completed is False and failed.failure == "t = 0.5 s: output x is not finite"
    ended = _summarize(_signals(), ended=SimulationEnded("plant.fmu", 0.45, "it asked to end"))
    assert ended.completed and ended.ended_by == "plant.fmu: it asked to end"
    assert ended.ended_at == 0.45


def test_off_road_and_loss_of_control_on_a_synthetic_trace():
    s = _summarize(_signals())
    assert s.left_road is False and s.left_road_time is None and s.lost_control is False
    # 9.2 + 0.9 (half the width) > 10 at t = 0.3
    out = _summarize(_signals(y=np.array([2.5, 5.5, 7.3, 9.2, 7.6, 7.5])))
    assert out.left_road is True and out.left_road_time == pytest.approx(0.3)
    assert out.left_road_edge == "beyond y = 10"
    spun = _summarize(_signals(theta=np.array([0.0, 0.0, 0.0, 0.0, 2.0, 0.0])), peak_slip=0.1)
    assert spun.lost_control is True and spun.lost_control_time == pytest.approx(0.4)
    assert spun.lost_control_reason == "|theta| > pi/2"
    assert spun.tyre_peak_slip is None  # no beta: the peak slip is not the plant's
    slid = _summarize(_signals(beta=np.array([0.0, 0.05, 0.15, 0.0, 0.0, 0.0])), peak_slip=0.1)
    assert slid.lost_control is True and slid.lost_control_time == pytest.approx(0.2)
    assert slid.lost_control_reason == "|beta| > tyre peak slip 0.1 rad"
    assert slid.tyre_peak_slip == 0.1


def test_an_empty_trace_has_the_figures_of_nothing():
    empty = {k: np.array([]) for k in ("time", "x", "y", "theta", "delta")}
    s = _summarize(empty)
    assert s.simulated_time == 0.0 and s.overshoot == 0.0 and math.isnan(s.final_y)
    assert s.max_abs_delta == 0.0 and s.max_abs_theta == 0.0 and s.min_clearance is None
    assert s.lane_change_time is None and s.max_lateral_acceleration is None


def test_a_plant_that_is_no_vehicle_has_no_vehicle_figures():
    s = _summarize({"time": T, "delta": np.array([0.0, -0.4, 0.1, 0.0, 0.0, 0.0])},
                   wall_times=[0.001], statuses=["ok"], overruns=2, fallbacks=3,
                   failure="t = 0.5 s: boom", errors=4, last_error="t = 0.4 s: E: e",
                   ended=SimulationEnded("p.fmu", 0.5, "done"))
    assert (s.controller_timing.overruns, s.fallbacks, s.failure, s.completed) == \
        (2, 3, "t = 0.5 s: boom", False)
    assert (s.controller_errors, s.last_controller_error) == (4, "t = 0.4 s: E: e")
    assert (s.scenario, s.controller, s.plant) == ("hand", "pid", "twin")
    assert s.simulated_time == 0.5 and s.max_abs_delta == 0.4
    assert s.controller_timing.calls == 1 and s.statuses == {"ok": 1}
    assert s.ended_by == "p.fmu: done"
    for name in ("lane_change_time", "overshoot", "max_abs_theta", "final_y",
                 "time_in_left_lane", "max_lateral_acceleration", "left_road",
                 "left_road_time", "left_road_edge", "lost_control", "lost_control_time",
                 "lost_control_reason", "min_clearance", "collision"):
        assert getattr(s, name) is None, name
    assert s.lateral_acceleration_source == ""
    assert _summarize({"time": T}).max_abs_delta is None


def test_time_beyond_holds_each_row_until_the_next():
    t = np.array([0.0, 0.5, 2.0, 2.25])
    assert time_beyond(t, np.array([6.0, 4.0, 6.0, 6.0]), 5.0) == 0.75  # 0.5 + 0.25
    assert time_beyond(t, np.array([5.0, 5.0, 5.0, 9.0]), 5.0) == 0.0  # on the line: not beyond
    assert time_beyond(np.array([1.0]), np.array([9.0]), 5.0) == 0.0


def test_lateral_acceleration_on_a_circle_and_on_unequal_steps():
    # a circle of radius R at angular rate w, sampled every h: the three-point second
    # difference of the path projected on the left normal is exactly R 2 (1 - cos wh) / h^2
    R, w, h = 50.0, 0.6, 0.1
    t = np.arange(8) * h
    a = lateral_acceleration(t, R * np.sin(w * t), R * (1 - np.cos(w * t)), w * t)
    assert a == pytest.approx(np.full(6, R * 2 * (1 - math.cos(w * h)) / h**2), rel=1e-9)
    # y = t^2 on unequal steps: the second difference of a parabola is exactly 2
    t = np.array([0.0, 0.1, 0.4, 0.5, 1.0])
    assert lateral_acceleration(t, np.zeros(5), t**2, np.zeros(5)) == pytest.approx(
        [2.0, 2.0, 2.0], rel=1e-9)
    assert len(lateral_acceleration(t[:2], t[:2], t[:2], t[:2])) == 0


def test_max_lateral_acceleration_sources():
    assert max_lateral_acceleration({"ay": np.array([np.nan, np.nan])}) == (None, "ay")
    assert max_lateral_acceleration({"ay": np.array([])}) == (None, "ay")
    assert max_lateral_acceleration({"time": T}) == (None, "")
    short = {"time": T[:2], "x": T[:2], "y": T[:2], "theta": T[:2]}
    assert max_lateral_acceleration(short) == (None, "trace")


def test_max_slack_and_failed_solves():
    assert max_slack({"max_slack": [0.2, np.nan, 0.1]}) == 0.2
    assert max_slack({"max_slack": [np.nan]}) is None and max_slack({"cost": [1.0]}) is None
    assert failed_solves(["ok", "fallback", "fallback-infeasible", "error", "errors",
                          "infeasible"]) == 3


def test_role_row_marks_a_mismatch():
    row = role_row({"plant": 30.0, "plant_variable": "speed", "plant_how": "parameter",
                    "controller": 25.0, "controller_setting": "mpc.v"})
    assert row == "plant 30 (speed, parameter) | controller 25 (mpc.v)  MISMATCH"
    same = role_row({"plant": 2.5, "plant_variable": "y0", "plant_how": "",
                     "controller": 2.5, "controller_setting": "mpc.y0"})
    assert same == "plant 2.5 (y0) | controller 2.5 (mpc.y0)"
    alone = role_row({"plant": None, "plant_variable": None, "plant_how": None,
                      "controller": 1.0, "controller_setting": None})
    assert alone == "plant - ()"
    unknown = role_row({"plant": None, "plant_variable": "v", "plant_how": "start value",
                        "controller": 30.0, "controller_setting": "mpc.v"})
    assert unknown == "plant - (v, start value) | controller 30 (mpc.v)"


def _summary(**changes):
    fields = dict(scenario="overtake", controller="mpc-sloped", plant="kinematic-bicycle",
                  completed=True, failure=None, simulated_time=12.0, lane_change_time=1.234567,
                  overshoot=0.0, min_clearance=None, collision=None, max_abs_delta=0.1,
                  max_abs_theta=0.05, final_y=7.5, controller_timing=None)
    fields.update(changes)
    return Summary(**fields)


def test_the_summary_table_a_user_reads():
    assert _summary().table() == "\n".join([
        "scenario           overtake",
        "controller         mpc-sloped",
        "plant              kinematic-bicycle",
        "completed          yes",
        "simulated time     12 s",
        "lane-change time   1.235 s",
        "overshoot          0 m",
        "min clearance      -",
        "collision          -",
        "left the road      -",
        "lost control       -",
        "max |delta|        0.1 rad",
        "max |theta|        0.05 rad",
        "final y            7.5 m",
        "time in left lane  0 s",
        "max lateral accel  -",
    ])


def test_the_summary_table_with_every_optional_row():
    timing = ControllerTiming(calls=120, median_ms=1.23456, p95_ms=2.0, max_ms=3.45678,
                              total_ms=150.0, overruns=2)
    table = _summary(
        completed=False, failure="t = 3 s: boom", ended_by="p.fmu: asked", ended_at=2.5,
        min_clearance=3.14159, collision=False, left_road=True, left_road_time=4.56789,
        left_road_edge="beyond y = 0", lost_control=True, lost_control_time=6.0,
        lost_control_reason="|theta| > pi/2", max_lateral_acceleration=2.5, tyre_peak_slip=0.2,
        controller_timing=timing, fallbacks=4, failed_solves=5, max_slack=0.25,
        controller_errors=2, last_controller_error="t = 1 s: ValueError: x",
        roles={"v": {"plant": 30.0, "plant_variable": "v", "plant_how": "parameter",
                     "controller": 30.0, "controller_setting": "mpc.v"}},
    ).table()
    assert table.splitlines() == [
        "scenario              overtake",
        "controller            mpc-sloped",
        "plant                 kinematic-bicycle",
        "completed             no",
        "failure               t = 3 s: boom",
        "ended by              p.fmu: asked at t = 2.5 s",
        "simulated time        12 s",
        "lane-change time      1.235 s",
        "overshoot             0 m",
        "min clearance         3.142 m",
        "collision             no",
        "left the road         yes, at t = 4.568 s (beyond y = 0)",
        "lost control          yes, at t = 6 s (|theta| > pi/2)",
        "max |delta|           0.1 rad",
        "max |theta|           0.05 rad",
        "final y               7.5 m",
        "time in left lane     0 s",
        "max lateral accel     2.5 m/s^2",
        "tyre peak slip        0.2 rad (11.5 deg)",
        "controller calls      120",
        "compute median / max  1.23 / 3.46 ms",
        "compute total         150 ms",
        "deadline overruns     2",
        "fallbacks             4",
        "failed solves         5",
        "max slack             0.25 m (the most a plan went beyond a soft limit: keep-out, y or theta)",
        "controller errors     2",
        "last error            t = 1 s: ValueError: x",
        "role v                plant 30 (v, parameter) | controller 30 (mpc.v)",
    ]
    assert _summary().to_dict()["lane_change_time"] == 1.234567


class _Block:
    def __init__(self, name):
        self.name, self.diagnostics = name, None


def test_the_diagnostics_log_pads_late_scalars_with_nan():
    a, b = _Block("a"), _Block("b")
    log = DiagnosticsLog()
    log.start(RunInfo("s", "c", 0.1, 3, (), np.array([0.0, 0.1, 0.2, 0.3]), np.zeros((4, 0)),
                      [a, b]))
    log.block_stepped(0, a, 0.0)
    a.diagnostics = Diagnostics("ok", {"cost": 1.0})
    log.block_stepped(1, a, 0.0)
    a.diagnostics = Diagnostics("fallback", {"cost": 2.0, "slack": 0.5})
    log.block_stepped(2, a, 0.0)
    b.diagnostics = Diagnostics("ok", {"cost": 7.0})
    log.block_stepped(3, b, 0.0)
    log.step_complete(3)
    log.finish(3, None)
    assert log.times == {"a": [0.0, 0.1, 0.2], "b": [0.3]}
    assert log.statuses == {"a": ["ok", "ok", "fallback"], "b": ["ok"]}
    assert log.scalars["b"] == {"cost": [7.0]}
    cost, slack = log.scalars["a"]["cost"], log.scalars["a"]["slack"]
    assert math.isnan(cost[0]) and cost[1:] == [1.0, 2.0]
    assert all(math.isnan(v) for v in slack[:2]) and slack[2] == 0.5 and len(slack) == 3


def test_corners_of_a_turned_car_by_hand():
    from testbench.assembly.metrics import rectangle_corners

    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    got = rectangle_corners(np.array([10.0]), np.array([2.0]), np.array([math.pi / 6]), 4.0, 2.0)
    # the local corners (2, 1), (-2, 1), (-2, -1), (2, -1) turned by 30 degrees and shifted
    expected = [[10 + c * lx - s * ly, 2 + s * lx + c * ly]
                for lx, ly in ((2, 1), (-2, 1), (-2, -1), (2, -1))]
    assert np.allclose(got[0], expected, rtol=0, atol=1e-12)


def test_the_shortest_traces_that_have_a_figure():
    t3 = np.array([0.0, 0.1, 0.2])
    assert lateral_acceleration(t3, np.zeros(3), np.array([0.0, 0.0, 0.02]), np.zeros(3)) == \
        pytest.approx([2.0])
    assert time_beyond(np.array([0.0, 0.5]), np.array([6.0, 0.0]), 5.0) == 0.5
    nan = np.full(3, np.nan)
    assert max_lateral_acceleration({"time": t3, "x": nan, "y": nan, "theta": nan}) == \
        (None, "trace")
    spun = _summarize(_signals(theta=np.array([0.0, -0.5, 0.3, 0.0, 0.0, 0.0])))
    assert spun.max_abs_theta == 0.5


def test_the_table_says_no_where_the_car_kept_the_road_and_control():
    rows = _summary(left_road=False, lost_control=False).table().splitlines()
    assert "left the road      no" in rows and "lost control       no" in rows


VERDICTS = [
    {"name": "keep-clear", "formula": "always (clearance > 0.5)", "robustness": 0.5234,
     "holds": True, "violated_at": None},
    {"name": "eq25c-steering-rate", "formula": "always (|ddelta| <= 0.3)", "robustness": -0.0712,
     "holds": False, "violated_at": 3.14159},
    {"name": "r", "formula": "eventually (y > 5)", "robustness": -2.5, "holds": False,
     "violated_at": None},
    {"name": "lane", "formula": "always (lane_error < 1)", "robustness": None, "holds": None,
     "violated_at": None, "not_evaluated": "this run has no 'lane_error'"},
]


def test_each_requirements_verdict_as_a_user_reads_it():
    assert [requirement_row(v) for v in VERDICTS] == [
        "holds, robustness 0.5234  (always (clearance > 0.5))",
        "VIOLATED at t = 3.142 s, robustness -0.0712  (always (|ddelta| <= 0.3))",
        "VIOLATED, robustness -2.5  (eventually (y > 5))",  # violated, no first time known
        "not evaluated (this run has no 'lane_error')  (always (lane_error < 1))",
    ]


def test_the_requirements_have_their_own_block_under_the_table():
    # names padded to the longest name; the table above keeps its own width
    lines = _summary(requirements=VERDICTS[:3]).table().splitlines()
    assert lines[:2] == ["scenario           overtake", "controller         mpc-sloped"]
    assert lines[-4:] == [
        "requirements",
        "  keep-clear           holds, robustness 0.5234  (always (clearance > 0.5))",
        "  eq25c-steering-rate  VIOLATED at t = 3.142 s, robustness -0.0712  "
        "(always (|ddelta| <= 0.3))",
        "  r                    VIOLATED, robustness -2.5  (eventually (y > 5))",
    ]
    assert len(lines) == 16 + 4  # the plain table's 16 rows, then the block


def test_the_largest_slack_says_what_it_means():
    def text(**changes):
        return _summary(**changes).slack_text()

    # what the MPC itself reports as status 'ok' (max_slack <= SLACK_REPORT = 1e-3)
    assert text(max_slack=1e-3) == "0.001 m (no soft limit broken)"
    assert text(max_slack=0.0) == "0 m (no soft limit broken)"
    assert text(max_slack=0.25) == ("0.25 m (the most a plan went beyond a soft limit: "
                                    "keep-out, y or theta)")
    assert text(max_slack=4.5, max_slack_at_start=True, min_clearance=40.0) == (
        "4.5 m at t = 0: the start gap lies inside the keep-out (the first plan starts that "
        "far inside it)")
    assert text(max_slack=4.5, max_slack_at_start=True) == (  # no lead car: no keep-out
        "4.5 m at t = 0: the car starts beyond a soft limit (the first plan starts that far "
        "inside it)")
    # the ellipse's slack is a level, no length
    assert text(controller="mpc-elliptical", max_slack=0.25) == (
        "0.25 (the most a plan went beyond a soft limit: keep-out, y or theta)")
    assert text(controller="mpc-elliptical", max_slack=1e-4) == "0.0001 (no soft limit broken)"


def test_the_largest_slack_is_the_first_calls_when_no_later_call_exceeds_it():
    def at_start(*values):
        return slack_at_start({"max_slack": np.array(values, dtype=float)})

    assert at_start(4.5, 2.0, 0.1) is True
    assert at_start(4.5, 4.5) is True  # a later call as large: still the start's
    assert at_start(0.5, 4.5) is False
    assert at_start(np.nan, 4.5) is False  # the first call reported none
    assert at_start(1e-3, 0.0) is False  # the MPC's 'ok': no soft limit broken at all
    assert at_start(np.nan, np.nan) is None and at_start() is None
    assert slack_at_start({"cost": np.array([1.0])}) is None


def test_a_scalar_a_block_leaves_out_for_some_calls_is_nan_there():
    a = _Block("a")
    log = DiagnosticsLog()
    log.start(RunInfo("s", "c", 0.1, 4, (), np.array([0.0, 0.1, 0.2, 0.3, 0.4]),
                      np.zeros((5, 0)), [a]))
    for tick, scalars in enumerate([{"cost": 1.0, "slack": 0.5}, {"slack": 0.25}, {},
                                    {"cost": 4.0}]):
        a.diagnostics = Diagnostics("ok", scalars)
        log.block_stepped(tick, a, 0.0)
    cost, slack = log.scalars["a"]["cost"], log.scalars["a"]["slack"]
    assert cost[0] == 1.0 and math.isnan(cost[1]) and math.isnan(cost[2]) and cost[3] == 4.0
    assert slack[:2] == [0.5, 0.25]  # (the runner pads the calls after the last report)
