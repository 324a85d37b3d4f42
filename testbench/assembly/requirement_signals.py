"""The signals a requirement may name: the run's bus and what is derived from it.

Derived, where the bus has what they need (names in ``DERIVED``):

- ``clearance_<car>``: distance (m) between the ego car's rectangle and a car whose
  position is on the bus as ``<car>_x``, ``<car>_y`` (its heading ``<car>_theta`` if the
  bus has one, else 0; the lead car: ``clearance_lead``), as the summary's clearance; where
  they overlap, minus the depth of the overlap, so that a collision has a negative
  robustness. ``clearance``: the smallest over the cars.
- ``ay``: lateral acceleration (m/s^2), the plant's own if it has one, else from the path
  as the summary's ``max lateral accel``.
- ``lane``: the lane index the car's centre is in (0 the right lane; below 0 or from
  ``lanes`` on it is off the road).
- ``off_road``: how far (m) the car's turned rectangle reaches beyond the nearer road
  edge; negative while on the road (minus the margin to that edge).
- ``delta_rate``: the steering change over one controller period, divided by it (rad/s),
  eq. (25c)'s (delta(k) - delta(k - 1)) / T on the bus: the last step of a held input.
- ``t``: the time (s).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

import numpy as np

from testbench.assembly.metrics import lateral_acceleration
from testbench.assembly.off_road import lateral_reach
from testbench.core.observers import Geometry, RunInfo
from testbench.requirements import Requirement, Verdict, check, evaluate, signals_of

DERIVED = ("t", "clearance", "ay", "lane", "off_road", "delta_rate")


def cars(names: Iterable[str]) -> list[str]:
    """The other cars on the bus: prefixes with both ``<car>_x`` and ``<car>_y``."""
    names = set(names)
    return sorted(n[:-2] for n in names if n.endswith("_x") and n[:-2] + "_y" in names)


def derived_names(names: Iterable[str]) -> list[str]:
    """The derived signals a bus with ``names`` has (see the module's list)."""
    names = set(names)
    found = ["t"]
    if {"x", "y", "theta"} <= names:
        others = cars(names)
        found += [f"clearance_{car}" for car in others] + (["clearance"] if others else [])
        found += ["ay", "lane", "off_road"]
    if "delta" in names:
        found.append("delta_rate")
    return found


def requirement_signals(signals: Mapping[str, np.ndarray], geometry: Geometry,
                        control_period: float | None = None,
                        wanted: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """The run's signals (``"time"`` among them) with ``"t"`` and the derived ones: those
    in ``wanted`` (the names the requirements read), or all (None)."""
    out = dict(signals)
    t = np.asarray(signals["time"], dtype=float)
    out["t"] = t
    wanted = set(derived_names(signals) if wanted is None else wanted)
    if {"x", "y", "theta"} <= set(signals):
        x, y, theta = signals["x"], signals["y"], signals["theta"]
        others = cars(signals) if "clearance" in wanted else [
            car for car in cars(signals) if f"clearance_{car}" in wanted]
        for car in others:
            out[f"clearance_{car}"] = signed_clearance(
                x, y, theta, signals[f"{car}_x"], signals[f"{car}_y"],
                signals.get(f"{car}_theta"), geometry.car_length, geometry.car_width)
        if others and "clearance" in wanted:
            out["clearance"] = np.min([out[f"clearance_{car}"] for car in others], axis=0)
        if "ay" not in signals and "ay" in wanted:
            out["ay"] = _padded(lateral_acceleration(t, x, y, theta), len(t))
        if "lane" in wanted:
            out["lane"] = np.floor(y / geometry.lane_width)
        if "off_road" in wanted:
            reach = lateral_reach(theta, geometry.car_length, geometry.car_width)
            out["off_road"] = np.maximum(reach - y,
                                         y + reach - geometry.n_lanes * geometry.lane_width)
    if "delta" in signals and "delta_rate" in wanted:
        out["delta_rate"] = rate_over(t, signals["delta"], control_period)
    return out


@np.errstate(all="ignore")  # cars at the float limit: NaN or inf, as their corners would give
def signed_clearance(x: np.ndarray, y: np.ndarray, theta: np.ndarray, other_x: np.ndarray,
                     other_y: np.ndarray, other_theta: np.ndarray | None, length: float,
                     width: float) -> np.ndarray:
    """Row by row, the distance between two cars' rectangles (length x width, centred on
    (x, y), turned by theta; the other's heading None: 0) where they are apart; where they
    overlap, minus the depth of the overlap. Elementwise numpy on whole columns, no corners
    in (n, 4, 2) arrays: ~50x cheaper than 32 corner-to-edge distances a row (benchmarks/README.md).

    Apart, the closest points of two convex polygons include a corner of one of them, and a
    corner outside a rectangle is at ``hypot(max(|u| - l/2, 0), max(|v| - w/2, 0))`` from it,
    (u, v) the corner in the rectangle's own frame: the least of that over the 8 corners (4
    of each car in the other's frame). The depth: the least overlap of their projections on
    the four edge normals (the separating axes of two rectangles), each ``min(r1 + r2 -
    |distance of the centres along it|, 2 r1, 2 r2)`` with the half extents r; positive on
    all four axes exactly where they overlap."""
    half_l, half_w = 0.5 * length, 0.5 * width
    dx, dy = x - other_x, y - other_y
    cos_a, sin_a = np.cos(theta), np.sin(theta)
    if other_theta is None:  # the lead car drives straight: its frame is the road's
        cos, sin, u_b, v_b = cos_a, sin_a, dx, dy
    else:
        cos_b, sin_b = np.cos(other_theta), np.sin(other_theta)
        cos, sin = cos_a * cos_b + sin_a * sin_b, sin_a * cos_b - cos_a * sin_b  # of theta - other
        u_b, v_b = cos_b * dx + sin_b * dy, cos_b * dy - sin_b * dx  # this car in the other's frame
    u_a, v_a = -(cos_a * dx + sin_a * dy), sin_a * dx - cos_a * dy  # the other in this car's frame
    # a corner (+-l/2, +-w/2) of one car in the other's frame: centre +- (l/2 cos, l/2 sin)
    # +- (-w/2 sin, w/2 cos), the other's relative heading being -(theta - other)
    lc, ls, wc, ws = half_l * cos, half_l * sin, half_w * cos, half_w * sin
    distance = np.full(len(dx), np.inf)
    for u, v, turn in ((u_b, v_b, 1.0), (u_a, v_a, -1.0)):
        for su, sv in ((lc - turn * ws, turn * ls + wc), (lc + turn * ws, turn * ls - wc)):
            for sign in (1.0, -1.0):
                corner = np.hypot(np.maximum(np.abs(u + sign * su) - half_l, 0.0),
                                  np.maximum(np.abs(v + sign * sv) - half_w, 0.0))
                distance = np.minimum(distance, corner)
    abs_cos, abs_sin = np.abs(cos), np.abs(sin)
    reach_l = half_l * abs_cos + half_w * abs_sin  # a car's half extent along the other's length
    reach_w = half_l * abs_sin + half_w * abs_cos  # ... and along its width
    depth = np.minimum(
        np.minimum(half_l + reach_l - np.maximum(np.abs(u_b), np.abs(u_a)),
                   2.0 * np.minimum(half_l, reach_l)),
        np.minimum(half_w + reach_w - np.maximum(np.abs(v_b), np.abs(v_a)),
                   2.0 * np.minimum(half_w, reach_w)))
    return np.where(depth > 0.0, -depth, distance)


def rate_over(t: np.ndarray, delta: np.ndarray, period: float | None) -> np.ndarray:
    """(delta(t) - delta(t - period)) / period; before the first period, against delta(0).
    For an input held over each period this is the step it made at its last update."""
    if period is None or period <= 0 or len(t) < 2:
        return np.zeros_like(delta)
    lag = int(round(period / (t[1] - t[0])))
    earlier = np.concatenate([np.full(min(lag, len(delta)), delta[0]), delta[:-lag]])
    return (delta - earlier[: len(delta)]) / period


def _padded(values: np.ndarray, n: int) -> np.ndarray:
    """Interior values (rows 1..n-2) extended by their neighbours to all n rows."""
    if n < 3:
        return np.zeros(n)
    return np.concatenate([values[:1], values, values[-1:]])


VEHICLE = ("x", "y", "theta")
"""The ego car's signals, which a plant that is no vehicle (an FMU run open loop) lacks."""


def vehicle_signal(name: str) -> bool:
    """A signal a run has only with a vehicle (or a lead car): derived or the car's own."""
    return name in DERIVED or name in VEHICLE or name.startswith("clearance_")


class RequirementMonitor:
    """An observer that checks the formulas against the bus when the run starts (an
    unknown signal or a bad formula stops the run before its first step) and judges them
    on the trace when it finishes: on every row there is, also of a run that failed
    midway. ``verdicts`` holds the result from then on (before the recorder's ``finish``,
    which logs them, when it comes after this observer).

    A scenario's own requirement that reads a vehicle's signal the run cannot have (a
    clearance without a lead car, ``y`` of a plant that is no vehicle) is not evaluated:
    it is in ``skipped`` with the reason, not in the verdicts. Asked for explicitly
    (``strict``: ``--require``), it is an error like an unknown signal.
    """

    def __init__(self, requirements: Sequence[Requirement], geometry: Geometry,
                 control_period: float | None, strict: bool = False) -> None:
        self.requirements = list(requirements)
        self.geometry = geometry
        self.control_period = control_period
        self.strict = strict
        self.verdicts: list[Verdict] = []
        self.skipped: list[tuple[Requirement, str]] = []
        self._info: RunInfo | None = None

    def start(self, info: RunInfo) -> None:
        names = {*info.signal_names, *derived_names(info.signal_names)}
        if not self.strict:
            for r in list(self.requirements):
                missing = [n for n in signals_of(r) if n not in names]
                if missing and all(vehicle_signal(n) for n in missing):
                    self.requirements.remove(r)
                    self.skipped.append((r, f"this run has no {missing[0]!r}"))
        check(self.requirements, names, info.base_step)
        self._info = info

    def step_complete(self, tick: int) -> None:
        pass

    def steps_complete(self, first: int, last: int) -> None:
        """Rows in stretches are as good: the verdicts are made from the trace at the end,
        and without this the run would leave the compiled tick loop for Python's."""

    def block_stepped(self, tick, block, wall_time: float) -> None:
        pass

    def finish(self, last_tick: int, failure: str | None) -> None:
        info = self._info
        n = last_tick + 1
        wanted = {name for r in self.requirements for name in signals_of(r)}
        # the columns the formulas and the derived signals may read, as contiguous copies
        # (a column of the row-major trace is a strided view: slower to compute on)
        needed = {*wanted, *VEHICLE, "delta", "ay", *(f"{car}_{axis}" for car in cars(
            info.signal_names) for axis in ("x", "y", "theta"))}
        signals = {"time": info.times[:n]}
        signals.update({name: info.trace[:n, i].copy()
                        for i, name in enumerate(info.signal_names) if name in needed})
        self.verdicts = evaluate(self.requirements, requirement_signals(
            signals, self.geometry, self.control_period, wanted))

    def summary_entries(self) -> list[dict]:
        """The verdicts as the summary's JSON has them, then the requirements not
        evaluated (holds null, and why)."""
        return [*(v.to_dict() for v in self.verdicts),
                *({"name": r.name, "formula": r.formula, "robustness": None, "holds": None,
                   "violated_at": None, "not_evaluated": why} for r, why in self.skipped)]
