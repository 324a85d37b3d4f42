"""The signals a requirement may name: the run's bus and what is derived from it.

Derived, where the bus has what they need (names in ``DERIVED``):

- ``clearance_<car>``: distance (m) between the ego car's rectangle and a car whose
  position is on the bus as ``<car>_x``, ``<car>_y`` (the lead car: ``clearance_lead``),
  as the summary's clearance; where they overlap, minus the depth of the overlap, so that
  a collision has a negative robustness. ``clearance``: the smallest over the cars.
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

from testbench.assembly.metrics import lateral_acceleration, rectangle_corners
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
        if others:
            ego = rectangle_corners(x, y, theta, geometry.car_length, geometry.car_width)
        for car in others:
            heading = signals.get(f"{car}_theta", np.zeros_like(t))
            other = rectangle_corners(signals[f"{car}_x"], signals[f"{car}_y"], heading,
                                      geometry.car_length, geometry.car_width)
            out[f"clearance_{car}"] = signed_clearance(ego, other)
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


@np.errstate(invalid="ignore", divide="ignore", over="ignore")
def signed_clearance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance between rectangles a[i] and b[i] ((n, 4, 2) corners each) where they are
    apart, as ``metrics.rectangle_clearance``; where they overlap, minus the depth of the
    overlap: the least overlap of their projections on the four edge normals (the
    separating axes of two rectangles). Computed on x and y apart (numpy is slow on a last
    axis of 2)."""
    ax, ay, bx, by = (np.ascontiguousarray(c) for c in (a[..., 0], a[..., 1], b[..., 0], b[..., 1]))
    clearance = np.minimum(_corner_to_edges(ax, ay, bx, by), _corner_to_edges(bx, by, ax, ay))
    # They can overlap only where their centres are closer than their half-diagonals
    ca, cb = (ax.mean(1), ay.mean(1)), (bx.mean(1), by.mean(1))
    reach = (np.hypot(ax[:, 0] - ca[0], ay[:, 0] - ca[1])
             + np.hypot(bx[:, 0] - cb[0], by[:, 0] - cb[1]))
    inside = np.flatnonzero(~(np.hypot(ca[0] - cb[0], ca[1] - cb[1]) > reach))
    if len(inside):
        ax, ay, bx, by = ax[inside], ay[inside], bx[inside], by[inside]
        depth = np.full(len(inside), np.inf)
        for px, py in ((ax, ay), (bx, by)):
            for i in range(2):  # a rectangle has two edge directions
                nx, ny = py[:, i] - py[:, i + 1], px[:, i + 1] - px[:, i]
                norm = np.hypot(nx, ny)
                nx, ny = (nx / norm)[:, None], (ny / norm)[:, None]
                pa, pb = ax * nx + ay * ny, bx * nx + by * ny
                overlap = np.minimum(pa.max(1), pb.max(1)) - np.maximum(pa.min(1), pb.min(1))
                depth = np.fmin(depth, overlap)  # a degenerate edge (a car at 1e300 m): none
        clearance[inside] = np.where(depth > 0.0, -depth, clearance[inside])
    return clearance


def _corner_to_edges(px: np.ndarray, py: np.ndarray, qx: np.ndarray,
                     qy: np.ndarray) -> np.ndarray:
    """The shortest distance from a corner of p[i] to an edge of q[i] (corners (n, 4))."""
    sx, sy = qx[:, None, :], qy[:, None, :]
    ex, ey = np.roll(qx, -1, axis=1)[:, None, :] - sx, np.roll(qy, -1, axis=1)[:, None, :] - sy
    dx, dy = px[:, :, None] - sx, py[:, :, None] - sy
    length2 = np.maximum(ex * ex + ey * ey, np.finfo(float).tiny)  # an edge lost to rounding
    along = np.clip((dx * ex + dy * ey) / length2, 0.0, 1.0)
    return np.hypot(dx - along * ex, dy - along * ey).min(axis=(1, 2))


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
        signals = {"time": info.times[:n]}
        signals.update({name: info.trace[:n, i] for i, name in enumerate(info.signal_names)})
        wanted = {name for r in self.requirements for name in signals_of(r)}
        self.verdicts = evaluate(self.requirements, requirement_signals(
            signals, self.geometry, self.control_period, wanted))

    def summary_entries(self) -> list[dict]:
        """The verdicts as the summary's JSON has them, then the requirements not
        evaluated (holds null, and why)."""
        return [*(v.to_dict() for v in self.verdicts),
                *({"name": r.name, "formula": r.formula, "robustness": None, "holds": None,
                   "violated_at": None, "not_evaluated": why} for r, why in self.skipped)]
