"""What a run achieved: the summary table of a run, computed once over its whole trace.

The clearance between the cars is ``testbench.assembly.clearance``'s (its functions are
importable from here too, where they lived before); whether the ego car left the road or
lost control is ``testbench.assembly.off_road``'s.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field

import numpy as np

from testbench.assembly.clearance import (  # noqa: F401 - importable from here as before
    min_car_clearance, min_rectangle_clearance, rectangle_clearance, rectangle_corners)
from testbench.assembly.off_road import left_road, lost_control
from testbench.core.blocks import DiscreteBlock, SimulationEnded
from testbench.core.observers import Geometry, RunInfo
from testbench.core.quantile import quantile


SLACK_SHOWN = 1e-3
"""A slack below this (m) is no broken limit: with the quadratic slack penalty an active
soft limit is always exceeded a little (``controllers.mpc.ocp.SLACK_REPORT``, the same)."""


@dataclass
class ControllerTiming:
    """Compute time of one block's calls (ms) and its deadline overruns."""

    calls: int
    median_ms: float
    p95_ms: float
    max_ms: float
    total_ms: float
    overruns: int


@dataclass
class Summary:
    """The summary table of a run, also written as JSON beside the recording."""

    scenario: str
    controller: str
    plant: str
    completed: bool
    failure: str | None
    simulated_time: float
    lane_change_time: float | None
    """First time y is within 5 % of a lane width of the passing lane centre (s)."""
    overshoot: float
    """How far y went beyond the passing lane centre (m, >= 0)."""
    min_clearance: float | None
    """Shortest distance between the two cars' rectangles (m); None without a lead car."""
    collision: bool | None
    """The rectangles overlapped at some tick; None without a lead car."""
    max_abs_delta: float
    max_abs_theta: float
    final_y: float
    controller_timing: ControllerTiming | None
    fallbacks: int = 0
    """Controller calls that fell back to a previous plan (failed or infeasible solves)."""
    statuses: dict[str, int] = field(default_factory=dict)
    """How many controller calls ended with each status."""
    controller_errors: int = 0
    """Controller calls that raised (their output was held); the last one's message below."""
    last_controller_error: str | None = None
    time_in_left_lane: float = 0.0
    """Time the ego car's centre spent beyond the first lane boundary, y > lane_width (s)."""
    max_lateral_acceleration: float | None = None
    """Largest |lateral acceleration| (m/s^2): the plant's ``ay`` output when it has one,
    else from the trace (see ``lateral_acceleration``); None for runs under three rows."""
    lateral_acceleration_source: str = ""
    """Where ``max_lateral_acceleration`` came from: 'ay' (plant output) or 'trace'."""
    max_slack: float | None = None
    """Largest soft-constraint slack of the controller's solves: how far a plan breaks a
    soft limit (m for y and the keep-out; the ellipse's level, no unit, for mpc-elliptical);
    None if it reports none."""
    max_slack_at_start: bool | None = None
    """Whether that largest slack is the first call's (t = 0): the run starts inside a soft
    limit, as the overtake's 50 m start gap lies inside the 58.3 m keep-out."""
    failed_solves: int = 0
    """Controller calls whose status marks a failure: an MPC fallback (the solve failed or
    was infeasible) or a call that raised."""
    roles: dict[str, dict] = field(default_factory=dict)
    """Per vehicle role (v, l, x0, y0, theta0): the value the plant got (``plant``), the
    plant's variable that holds it and how (``plant_variable``, ``plant_how``), and the
    value the controller's own model uses and its setting (``controller``,
    ``controller_setting``; None where it has none): a model mismatch shows as two values."""
    ended_by: str | None = None
    """Who ended the run before its duration, and why (a plant whose model asked to end
    the simulation, e.g. "plant.fmu: the FMU asked to end the simulation"); None otherwise.
    The run is completed, up to ``simulated_time``."""
    ended_at: float | None = None
    """When the model stopped (s): ``simulated_time``, or between it and the next tick."""
    left_road: bool | None = None
    """The ego car's rectangle, turned by theta, reached beyond a road edge (y = 0 or
    lanes * lane_width) at some tick (``testbench.assembly.off_road``); None for a plant
    that is no vehicle."""
    left_road_time: float | None = None
    """The first time it did (s)."""
    left_road_edge: str | None = None
    """Which edge it crossed first: 'beyond y = 0' or 'beyond y = <lanes * lane_width>'."""
    lost_control: bool | None = None
    """|theta| went beyond pi/2, or the plant's slip angle beta beyond its tyre's peak slip
    (``tyre_peak_slip``), at some tick; None for a plant that is no vehicle."""
    lost_control_time: float | None = None
    """The first time it did (s)."""
    lost_control_reason: str | None = None
    """Which limit it crossed first: '|theta| > pi/2' or '|beta| > tyre peak slip ...'."""
    tyre_peak_slip: float | None = None
    """The slip angle (rad) where the plant's Pacejka tyre force peaks, from its B, C, E;
    None when the plant reports no beta or has no such tyre (then only theta counts)."""
    requirements: list[dict] = field(default_factory=list)
    """Each requirement's verdict: name, formula, robustness, holds, violated_at (s); a
    scenario's requirement the run has no signal for: holds None and ``not_evaluated``."""

    def to_dict(self) -> dict:
        return asdict(self)

    def table(self) -> str:
        """A readable two-column table for the terminal."""

        def fmt(value: object, unit: str = "") -> str:
            if value is None:
                return "-"
            if isinstance(value, bool):
                return "yes" if value else "no"
            if isinstance(value, float):
                return f"{value:.4g}{unit}"
            return f"{value}{unit}"

        rows = [
            ("scenario", self.scenario), ("controller", self.controller), ("plant", self.plant),
            ("completed", fmt(self.completed)),
        ]
        if self.failure:
            rows.append(("failure", self.failure))
        if self.ended_by:
            rows.append(("ended by", f"{self.ended_by} at t = {self.ended_at:.6g} s"))
        rows += [
            ("simulated time", fmt(self.simulated_time, " s")),
            ("lane-change time", fmt(self.lane_change_time, " s")),
            ("overshoot", fmt(self.overshoot, " m")),
            ("min clearance", fmt(self.min_clearance, " m")),
            ("collision", fmt(self.collision)),
            ("left the road", _when(self.left_road, self.left_road_time, self.left_road_edge)),
            ("lost control", _when(self.lost_control, self.lost_control_time,
                                   self.lost_control_reason)),
            ("max |delta|", fmt(self.max_abs_delta, " rad")),
            ("max |theta|", fmt(self.max_abs_theta, " rad")),
            ("final y", fmt(self.final_y, " m")),
            ("time in left lane", fmt(self.time_in_left_lane, " s")),
            ("max lateral accel", fmt(self.max_lateral_acceleration, " m/s^2")),
        ]
        if self.tyre_peak_slip is not None:
            rows.append(("tyre peak slip", f"{self.tyre_peak_slip:.4g} rad "
                                           f"({np.degrees(self.tyre_peak_slip):.3g} deg)"))
        timing = self.controller_timing
        if timing is not None:
            rows += [
                ("controller calls", fmt(timing.calls)),
                ("compute median / max", f"{timing.median_ms:.3g} / {timing.max_ms:.3g} ms"),
                ("compute total", fmt(timing.total_ms, " ms")),
                ("deadline overruns", fmt(timing.overruns)),
                ("fallbacks", fmt(self.fallbacks)),
                ("failed solves", fmt(self.failed_solves)),
            ]
            if self.max_slack is not None:
                rows.append(("max slack", self.slack_text()))
        if self.controller_errors:
            rows += [("controller errors", fmt(self.controller_errors)),
                     ("last error", self.last_controller_error)]
        rows += [(f"role {role}", role_row(entry)) for role, entry in self.roles.items()]
        width = max(len(name) for name, _ in rows)
        lines = [f"{name:<{width}}  {value}" for name, value in rows]
        if self.requirements:  # their own block: long names do not widen the table
            names = max(len(r["name"]) for r in self.requirements)
            lines.append("requirements")
            lines += [f"  {r['name']:<{names}}  {requirement_row(r)}" for r in self.requirements]
        return "\n".join(lines)

    def slack_text(self) -> str:
        """``4.5 m at t = 0: the start gap lies inside the keep-out ...``: the largest
        slack, its unit and what it means."""
        unit = "" if "elliptical" in self.controller else " m"  # the ellipse's level has none
        value = f"{self.max_slack:.4g}{unit}"
        if not self.max_slack > SLACK_SHOWN:
            return f"{value} (no soft limit broken)"
        if self.max_slack_at_start:
            where = ("the start gap lies inside the keep-out" if self.min_clearance is not None
                     else "the car starts beyond a soft limit")
            return f"{value} at t = 0: {where} (the first plan starts that far inside it)"
        return f"{value} (the most a plan went beyond a soft limit: keep-out, y or theta)"


def _when(happened: bool | None, time: float | None, why: str | None) -> str:
    """``yes, at t = 3.2 s (|theta| > pi/2)``, ``no`` or ``-``."""
    if happened is None:
        return "-"
    return f"yes, at t = {time:.4g} s ({why})" if happened else "no"


def requirement_row(verdict: Mapping[str, object]) -> str:
    """``holds, robustness 0.52  (always (clearance > 0.5))``, ``VIOLATED at t = 3.1 s,
    ...`` or ``not evaluated (this run has no 'clearance')  (...)``."""
    if verdict["holds"] is None:
        return f"not evaluated ({verdict.get('not_evaluated')})  ({verdict['formula']})"
    state = ("holds" if verdict["holds"] else
             "VIOLATED" + ("" if verdict["violated_at"] is None
                           else f" at t = {verdict['violated_at']:.4g} s"))
    return f"{state}, robustness {verdict['robustness']:.4g}  ({verdict['formula']})"


def role_row(entry: Mapping[str, object]) -> str:
    """``plant 30 (speed, parameter) | controller 30 (mpc.v)``, marked where they differ."""
    def number(value: object) -> str:
        return "-" if value is None else f"{value:.6g}"

    plant = entry["plant"]
    where = ", ".join(str(x) for x in (entry["plant_variable"], entry["plant_how"]) if x)
    text = f"plant {number(plant)} ({where})"
    controller = entry["controller"]
    if entry["controller_setting"] is not None:
        text += f" | controller {number(controller)} ({entry['controller_setting']})"
        if plant is not None and controller is not None and plant != controller:
            text += "  MISMATCH"
    return text


class DiagnosticsLog:
    """Observer that keeps every block's diagnostics, call by call, as arrays for results."""

    def __init__(self) -> None:
        self.times: dict[str, list[float]] = {}
        self.statuses: dict[str, list[str]] = {}
        self.scalars: dict[str, dict[str, list[float]]] = {}
        self._info: RunInfo | None = None

    def start(self, info: RunInfo) -> None:
        self._info = info
        for block in info.blocks:
            self.times[block.name] = []
            self.statuses[block.name] = []
            self.scalars[block.name] = {}

    def step_complete(self, tick: int) -> None:
        pass

    def steps_complete(self, first: int, last: int) -> None:
        """Rows first..last at once (the master's compiled loop): nothing to do per row."""

    def block_stepped(self, tick: int, block: DiscreteBlock, wall_time: float) -> None:
        self.times[block.name].append(float(self._info.times[tick]))
        diagnostics = block.diagnostics
        self.statuses[block.name].append(diagnostics.status if diagnostics else "ok")
        if diagnostics is None:
            return
        columns = self.scalars[block.name]
        n = len(self.times[block.name]) - 1
        for key, value in diagnostics.scalars.items():
            column = columns.get(key)
            if column is None:  # a new key: NaN for the calls before (not built every call)
                column = columns[key] = [np.nan] * n
            elif len(column) < n:
                column.extend([np.nan] * (n - len(column)))
            column.append(float(value))

    def finish(self, last_tick: int, failure: str | None) -> None:
        pass


def summarize(
    signals: dict[str, np.ndarray],
    *,
    scenario: str,
    controller: str,
    plant: str,
    passing_y: float,
    lane_width: float,
    geometry: Geometry,
    wall_times: Sequence[float] | np.ndarray,
    overruns: int,
    statuses: list[str],
    fallbacks: int,
    failure: str | None,
    ended: SimulationEnded | None = None,
    errors: int = 0,
    last_error: str | None = None,
    scalars: Mapping[str, np.ndarray] | None = None,
    peak_slip: float | None = None,
) -> Summary:
    """Compute the summary of a (possibly partial) run from its signal arrays.

    ``scalars`` are the controller's per-call diagnostics (``BlockRecord.scalars``); they
    give ``max_slack`` when the controller reports one. ``peak_slip`` is the plant's tyre
    peak slip angle (``off_road.tyre_peak_slip``), used only if the plant reports ``beta``.
    ``ended`` is the plant's ``SimulationEnded`` that ended the run early, if one did. A plant without the vehicle's
    signals (x, y, theta: an FMU run open loop as it is) has no vehicle figures (None).
    """
    if not all(k in signals for k in ("x", "y", "theta")):
        return _without_vehicle(signals, scenario, controller, plant, failure, ended,
                                wall_times, overruns, statuses, fallbacks, errors, last_error)
    t, y = signals["time"], signals["y"]
    reached = np.flatnonzero(np.abs(y - passing_y) <= 0.05 * lane_width)
    min_clearance = None
    collision = None
    if "lead_x" in signals and len(t):
        min_clearance = min_car_clearance(signals["x"], y, signals["theta"],
                                          signals["lead_x"], signals["lead_y"],
                                          geometry.car_length, geometry.car_width)
        collision = bool(min_clearance <= 0.0)
    timing = None
    if len(wall_times):
        ms = np.sort(np.asarray(wall_times) * 1e3)
        timing = ControllerTiming(len(ms), quantile(ms, 0.5), quantile(ms, 0.95),
                                  float(ms[-1]), float(ms.sum()), overruns)
    lateral, lateral_source = max_lateral_acceleration(signals)
    off = left_road(t, y, signals["theta"], geometry.n_lanes * geometry.lane_width,
                    geometry.car_length, geometry.car_width)
    beta = signals.get("beta")
    peak_slip = peak_slip if beta is not None else None
    loss = lost_control(t, signals["theta"], beta, peak_slip)
    counts = dict(Counter(statuses))  # in the order first seen
    return Summary(
        scenario=scenario,
        controller=controller,
        plant=plant,
        completed=failure is None,
        failure=failure,
        simulated_time=float(t[-1]) if len(t) else 0.0,
        lane_change_time=float(t[reached[0]]) if len(reached) else None,
        overshoot=float(max(0.0, y.max() - passing_y)) if len(y) else 0.0,
        min_clearance=min_clearance,
        collision=collision,
        max_abs_delta=float(np.abs(signals["delta"]).max()) if len(t) else 0.0,
        max_abs_theta=float(np.abs(signals["theta"]).max()) if len(t) else 0.0,
        final_y=float(y[-1]) if len(y) else float("nan"),
        controller_timing=timing,
        fallbacks=fallbacks,
        statuses=counts,
        controller_errors=errors,
        last_controller_error=last_error,
        time_in_left_lane=time_beyond(t, y, lane_width),
        max_lateral_acceleration=lateral,
        lateral_acceleration_source=lateral_source,
        max_slack=max_slack(scalars) if scalars is not None else None,
        max_slack_at_start=slack_at_start(scalars) if scalars is not None else None,
        failed_solves=sum(n for status, n in counts.items() if _failed(status)),
        ended_by=None if ended is None else f"{ended.plant}: {ended.reason}",
        ended_at=None if ended is None else float(ended.time),
        left_road=off.happened,
        left_road_time=off.time,
        left_road_edge=off.reason,
        lost_control=loss.happened,
        lost_control_time=loss.time,
        lost_control_reason=loss.reason,
        tyre_peak_slip=peak_slip,
    )


def _without_vehicle(signals: dict[str, np.ndarray], scenario: str, controller: str,
                     plant: str, failure: str | None, ended: SimulationEnded | None,
                     wall_times: Sequence[float] | np.ndarray, overruns: int,
                     statuses: list[str], fallbacks: int, errors: int,
                     last_error: str | None) -> Summary:
    """The summary of a run whose plant is no vehicle: time, controller and end only."""
    t = signals["time"]
    delta = signals.get("delta")
    summary = summarize(
        {"time": t, "x": np.zeros_like(t), "y": np.zeros_like(t), "theta": np.zeros_like(t),
         "delta": delta if delta is not None else np.zeros_like(t)},
        scenario=scenario, controller=controller, plant=plant, passing_y=np.inf,
        lane_width=1.0, geometry=Geometry(), wall_times=wall_times, overruns=overruns,
        statuses=statuses, fallbacks=fallbacks, failure=failure, ended=ended, errors=errors,
        last_error=last_error)
    for name in ("lane_change_time", "overshoot", "max_abs_theta", "final_y",
                 "time_in_left_lane", "max_lateral_acceleration", "left_road",
                 "left_road_time", "left_road_edge", "lost_control", "lost_control_time",
                 "lost_control_reason"):
        setattr(summary, name, None)
    summary.lateral_acceleration_source = ""
    if delta is None:
        summary.max_abs_delta = None
    return summary


def time_beyond(t: np.ndarray, y: np.ndarray, boundary: float) -> float:
    """Time with y > boundary (s), each row holding until the next (the trace is sampled)."""
    if len(t) < 2:
        return 0.0
    return float(np.sum(np.diff(t)[y[:-1] > boundary]))


def lateral_acceleration(t: np.ndarray, x: np.ndarray, y: np.ndarray,
                         theta: np.ndarray) -> np.ndarray:
    """Lateral acceleration (m/s^2) at the interior rows, from the trace alone.

    The second derivative of the path (x, y) by three-point differences, projected on the
    car's left direction (-sin theta, cos theta). Model-independent, so it serves any FMU;
    for the kinematic bicycle at constant speed it is exactly v^2 / l * tan(delta), and where
    delta steps (a zero-order-hold input) the difference averages over the step, never
    exceeding the values on either side.
    """
    if len(t) < 3:
        return np.empty(0)
    dt = np.diff(t)
    h1, h2 = dt[:-1], dt[1:]
    h = h1 + h2

    def second(v: np.ndarray) -> np.ndarray:
        return 2.0 * ((v[2:] - v[1:-1]) / h2 - (v[1:-1] - v[:-2]) / h1) / h

    th = theta[1:-1]
    return -second(x) * np.sin(th) + second(y) * np.cos(th)


def max_lateral_acceleration(signals: Mapping[str, np.ndarray]) -> tuple[float | None, str]:
    """Largest |lateral acceleration| and its source: the plant's ``ay`` if it has one
    (a dynamic model knows its own, with tyre slip), else ``lateral_acceleration``."""
    if "ay" in signals:
        return _largest_magnitude(np.asarray(signals["ay"], dtype=float)), "ay"
    if not all(k in signals for k in ("time", "x", "y", "theta")):
        return None, ""
    a = lateral_acceleration(signals["time"], signals["x"], signals["y"], signals["theta"])
    return _largest_magnitude(a), "trace"


def _largest_magnitude(values: np.ndarray) -> float | None:
    """max |values| over the rows that are not NaN (None if none is): one pass each way,
    no temporary (the largest of max and -min is the largest |value|, bit for bit)."""
    if not len(values):
        return None
    largest = max(np.fmax.reduce(values), -np.fmin.reduce(values))  # fmax/fmin skip NaN
    return None if np.isnan(largest) else float(abs(largest))  # -0.0 as np.abs gives it: 0.0


def max_slack(scalars: Mapping[str, np.ndarray]) -> float | None:
    """The largest ``max_slack`` a controller reported over its calls, or None."""
    values = np.asarray(scalars.get("max_slack", []), dtype=float)
    if not len(values) or np.isnan(values).all():
        return None
    return float(np.nanmax(values))


def slack_at_start(scalars: Mapping[str, np.ndarray]) -> bool | None:
    """Whether the first call's slack is the largest (the run starts inside a soft limit)."""
    values = np.asarray(scalars.get("max_slack", []), dtype=float)
    if not len(values) or np.isnan(values).all():
        return None
    return bool(values[0] >= np.nanmax(values) > SLACK_SHOWN)


def failed_solves(statuses: list[str]) -> int:
    """Calls that fell back (MPC statuses 'fallback-...') or raised (status 'error')."""
    return sum(1 for s in statuses if _failed(s))


def _failed(status: str) -> bool:
    return status.startswith("fallback") or status == "error"
