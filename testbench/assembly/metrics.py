"""What a run achieved: the summary table of a run, and the geometry behind it.

Cars are rectangles (length x width) centred on their (x, y) and turned by their heading;
the ego car by theta, the lead car drives straight. Clearance is the shortest distance
between the two rectangles, zero when they overlap (a collision). Whether the ego car left
the road or lost control is ``testbench.assembly.off_road``'s.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from testbench.assembly.off_road import left_road, lost_control
from testbench.core.blocks import DiscreteBlock, SimulationEnded
from testbench.core.observers import Geometry, RunInfo


def rectangle_corners(x: np.ndarray, y: np.ndarray, heading: np.ndarray,
                      length: float, width: float) -> np.ndarray:
    """Corners of centred, turned rectangles: shape (n, 4, 2), counter-clockwise."""
    local = 0.5 * np.array([[length, width], [-length, width], [-length, -width], [length, -width]])
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    cx = x[:, None] + c * local[:, 0] - s * local[:, 1]
    cy = y[:, None] + s * local[:, 0] + c * local[:, 1]
    return np.stack([cx, cy], axis=-1)


@np.errstate(invalid="ignore", over="ignore")
def _point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.linalg.norm(p - closest, axis=-1)


def _overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Separating-axis test for pairs of convex quadrilaterals, (n, 4, 2) each."""
    overlapping = np.ones(a.shape[0], dtype=bool)
    for poly in (a, b):
        for i in range(2):  # a rectangle has two edge directions
            edge = poly[:, i + 1] - poly[:, i]
            axis = np.stack([-edge[:, 1], edge[:, 0]], axis=-1)
            pa = np.einsum("nkd,nd->nk", a, axis)
            pb = np.einsum("nkd,nd->nk", b, axis)
            separated = (pa.max(1) < pb.min(1)) | (pb.max(1) < pa.min(1))
            overlapping &= ~separated
    return overlapping


def rectangle_clearance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shortest distance between rectangles a[i] and b[i]; 0 where they overlap."""
    dists = []
    for p, q in ((a, b), (b, a)):
        for k in range(4):
            start, end = q[:, k], q[:, (k + 1) % 4]
            for j in range(4):
                dists.append(_point_segment_distance(p[:, j], start, end))
    clearance = np.min(np.stack(dists), axis=0)
    return np.where(_overlap(a, b), 0.0, clearance)


def min_rectangle_clearance(a: np.ndarray, b: np.ndarray) -> float:
    """The smallest clearance over all pairs, computing the exact value only where needed.

    The distance of the centres bounds the clearance from above, and that distance less
    both half-diagonals bounds it from below; only pairs whose lower bound is below the
    smallest upper bound can hold the minimum.
    """
    centre_a, centre_b = a.mean(axis=1), b.mean(axis=1)
    upper = np.linalg.norm(centre_a - centre_b, axis=1)
    reach = np.linalg.norm(a[:, 0] - centre_a, axis=1) + np.linalg.norm(b[:, 0] - centre_b, axis=1)
    # "not >" keeps NaN rows (cars at the float limit) among the candidates
    candidates = np.flatnonzero(~(upper - reach > np.nanmin(upper, initial=np.inf)))
    if len(candidates) == 0:
        return float("nan")
    return float(rectangle_clearance(a[candidates], b[candidates]).min())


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
    """Largest soft-constraint slack of the controller's solves; None if it reports none."""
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
                rows.append(("max slack", fmt(self.max_slack)))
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

    def block_stepped(self, tick: int, block: DiscreteBlock, wall_time: float) -> None:
        self.times[block.name].append(float(self._info.times[tick]))
        diagnostics = block.diagnostics
        self.statuses[block.name].append(diagnostics.status if diagnostics else "ok")
        if diagnostics is None:
            return
        columns = self.scalars[block.name]
        n = len(self.times[block.name]) - 1
        for key, value in diagnostics.scalars.items():
            column = columns.setdefault(key, [np.nan] * n)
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
    wall_times: list[float],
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
        ego = rectangle_corners(signals["x"], y, signals["theta"],
                                geometry.car_length, geometry.car_width)
        lead = rectangle_corners(signals["lead_x"], signals["lead_y"], np.zeros_like(t),
                                 geometry.car_length, geometry.car_width)
        min_clearance = min_rectangle_clearance(ego, lead)
        collision = bool(min_clearance <= 0.0)
    timing = None
    if wall_times:
        ms = np.asarray(wall_times) * 1e3
        timing = ControllerTiming(len(ms), float(np.median(ms)), float(np.percentile(ms, 95)),
                                  float(ms.max()), float(ms.sum()), overruns)
    lateral, lateral_source = max_lateral_acceleration(signals)
    off = left_road(t, y, signals["theta"], geometry.n_lanes * geometry.lane_width,
                    geometry.car_length, geometry.car_width)
    beta = signals.get("beta")
    peak_slip = peak_slip if beta is not None else None
    loss = lost_control(t, signals["theta"], beta, peak_slip)
    counts: dict[str, int] = {}
    for status in statuses:
        counts[status] = counts.get(status, 0) + 1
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
        failed_solves=failed_solves(statuses),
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
                     wall_times: list[float], overruns: int, statuses: list[str],
                     fallbacks: int, errors: int, last_error: str | None) -> Summary:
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
    h1, h2 = np.diff(t)[:-1], np.diff(t)[1:]

    def second(v: np.ndarray) -> np.ndarray:
        return 2.0 * ((v[2:] - v[1:-1]) / h2 - (v[1:-1] - v[:-2]) / h1) / (h1 + h2)

    th = theta[1:-1]
    return -second(x) * np.sin(th) + second(y) * np.cos(th)


def max_lateral_acceleration(signals: Mapping[str, np.ndarray]) -> tuple[float | None, str]:
    """Largest |lateral acceleration| and its source: the plant's ``ay`` if it has one
    (a dynamic model knows its own, with tyre slip), else ``lateral_acceleration``."""
    if "ay" in signals:
        ay = np.abs(np.asarray(signals["ay"], dtype=float))
        return (float(np.nanmax(ay)) if len(ay) and not np.isnan(ay).all() else None), "ay"
    if not all(k in signals for k in ("time", "x", "y", "theta")):
        return None, ""
    a = np.abs(lateral_acceleration(signals["time"], signals["x"], signals["y"], signals["theta"]))
    return (float(np.nanmax(a)) if len(a) and not np.isnan(a).all() else None), "trace"


def max_slack(scalars: Mapping[str, np.ndarray]) -> float | None:
    """The largest ``max_slack`` a controller reported over its calls, or None."""
    values = np.asarray(scalars.get("max_slack", []), dtype=float)
    if not len(values) or np.isnan(values).all():
        return None
    return float(np.nanmax(values))


def failed_solves(statuses: list[str]) -> int:
    """Calls that fell back (MPC statuses 'fallback-...') or raised (status 'error')."""
    return sum(1 for s in statuses if s.startswith("fallback") or s == "error")
