"""``testbench report TABLE``: the plots a sweep's table asks for, and a markdown summary.

The swept fields are read off the table itself: every column that is not a result column
is a parameter, and a parameter with more than one value was swept. For each swept field
one figure of metric-vs-field panels (a line per controller: the mean over the other
swept fields, shaded between their min and max); for each pair of swept fields a figure
of heat maps (a row per controller); and ``report.md`` with per-controller aggregates.
Collision, leaving the road and losing control are drawn as rates (the share of runs
that did; collision over the runs with a lead car), and the runs that left the road or
lost control are listed with when. Only completed runs count: a failed run's metrics
cover only the part before it failed; failures are listed.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from testbench.core.errors import ScenarioError
from testbench.core.suggest import did_you_mean
from testbench.studies.sweep.table import read_table
from testbench.studies.sweep.columns import METRIC_COLUMNS, RESULT_COLUMNS, is_robustness_column

LABELS: dict[str, str] = {
    "collision": "collision rate",
    "left_road": "left-the-road rate",
    "lost_control": "lost-control rate",
    "min_clearance": "min clearance (m)",
    "time_in_left_lane": "time in left lane (s)",
    "max_lateral_acceleration": "max |lateral acc.| (m/s²)",
    "max_abs_delta": "max |delta| (rad)",
    "max_slack": "max slack",
    "lane_change_time": "lane-change time (s)",
    "overshoot": "overshoot (m)",
    "controller_median_ms": "compute median (ms)",
    "controller_max_ms": "compute max (ms)",
    "deadline_overruns": "deadline overruns",
    "failed_solves": "failed solves",
}
"""Metrics plotted by default, in order, with their axis labels."""

HEAT_METRICS = ("min_clearance", "collision", "left_road")
"""Metrics of the heat maps by default."""

RATES = ("collision", "left_road", "lost_control")
"""Yes/no metrics: drawn as the share of runs (0 to 1), without a min-max band."""

AGGREGATES: tuple[tuple[str, str, str], ...] = (
    ("collision", "mean", "collision rate"),
    ("left_road", "mean", "left the road, rate"),
    ("left_road_time", "min", "left the road, first (s)"),
    ("lost_control", "mean", "lost control, rate"),
    ("lost_control_time", "min", "lost control, first (s)"),
    ("min_clearance", "min", "min clearance, min (m)"),
    ("min_clearance", "median", "min clearance, median (m)"),
    ("time_in_left_lane", "mean", "time in left lane, mean (s)"),
    ("max_lateral_acceleration", "max", "max lat. acc. (m/s²)"),
    ("max_abs_delta", "max", "max abs delta (rad)"),
    ("max_slack", "max", "max slack"),
    ("lane_change_time", "median", "lane-change time, median (s)"),
    ("overshoot", "max", "overshoot, max (m)"),
    ("controller_median_ms", "median", "compute median (ms)"),
    ("controller_max_ms", "max", "compute max (ms)"),
    ("deadline_overruns", "sum", "overruns"),
    ("failed_solves", "sum", "failed solves"),
)
"""Columns of the per-controller table of report.md: (metric, aggregate, heading)."""


@dataclass
class ReportResult:
    """Where the report went."""

    markdown: Path
    figures: list[Path] = field(default_factory=list)


def report(table: str | Path, out: str | Path | None = None,
           metrics: Sequence[str] | None = None) -> ReportResult:
    """Draw the figures of a results table into ``out`` (default TABLE-report/) with report.md."""
    path = Path(table)
    rows = read_table(path).to_pylist()
    if metrics is not None:
        unknown = [m for m in metrics if m not in METRIC_COLUMNS
                   and not (is_robustness_column(m) and rows and m in rows[0])]
        if unknown:
            raise ScenarioError(f"--metrics: unknown metric '{unknown[0]}'"
                                f"{did_you_mean(unknown[0], METRIC_COLUMNS)}; metrics: "
                                f"{', '.join(METRIC_COLUMNS)}")
    out_dir = Path(out) if out is not None else path.with_name(path.stem + "-report")
    out_dir.mkdir(parents=True, exist_ok=True)

    completed = [r for r in rows if r.get("completed")]  # a failed run's metrics are partial
    parameters = [c for c in (rows[0] if rows else {})
                  if c not in RESULT_COLUMNS and not is_robustness_column(c)]
    swept = [p for p in parameters if p != "controller" and len(_distinct(rows, p)) > 1]
    controllers = _distinct(rows, "controller") or [None]
    present = [m for m in (metrics or LABELS) if any(r.get(m) is not None for r in completed)]
    heat = [m for m in (metrics or HEAT_METRICS) if m in present]

    result = ReportResult(out_dir / "report.md")
    for name in swept:
        if present:
            result.figures.append(_line_figure(completed, name, controllers, present, out_dir))
    for i, a in enumerate(swept):
        for b in swept[i + 1:]:
            if heat:
                result.figures.append(_heat_figure(completed, a, b, controllers, heat, out_dir))
    result.markdown.write_text(_markdown(path, rows, completed, parameters, swept, controllers,
                                         result.figures, out_dir), encoding="utf-8")
    return result


def _distinct(rows: list[dict[str, Any]], column: str) -> list[Any]:
    """Distinct non-null values, sorted (numbers by value, anything else by text)."""
    values = {r.get(column) for r in rows if r.get(column) is not None}
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values):
        return sorted(values)
    return sorted(values, key=str)


def _numeric(values: Sequence[Any]) -> bool:
    return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)


def _values(rows: list[dict[str, Any]], metric: str) -> np.ndarray:
    return np.array([float(r[metric]) for r in rows if r.get(metric) is not None])


def _aggregate(values: np.ndarray, how: str) -> float:
    if not len(values):
        return math.nan
    return float({"mean": np.mean, "min": np.min, "max": np.max, "median": np.median,
                  "sum": np.sum}[how](values))


def _safe(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_-]+", "_", name)


def _figure(nrows: int, ncols: int, width: float, height: float) -> tuple[Any, Any]:
    """A matplotlib Figure on the Agg canvas, without pyplot's global state."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def _line_figure(rows: list[dict[str, Any]], name: str, controllers: list[Any],
                 metrics: list[str], out_dir: Path) -> Path:
    """One panel per metric against ``name``; a line per controller."""
    xs = _distinct(rows, name)
    numeric = _numeric(xs)
    positions = np.array(xs, dtype=float) if numeric else np.arange(len(xs), dtype=float)
    ncols = min(3, len(metrics))
    nrows = math.ceil(len(metrics) / ncols)
    fig, axes = _figure(nrows, ncols, 4.2, 3.0)
    for k, metric in enumerate(metrics):
        ax = axes[k // ncols][k % ncols]
        for controller in controllers:
            mine = [r for r in rows if r.get("controller") == controller]
            stats = [_values([r for r in mine if r.get(name) == x], metric) for x in xs]
            mean = np.array([_aggregate(v, "mean") for v in stats])
            keep = ~np.isnan(mean)
            if not keep.any():
                continue
            ax.plot(positions[keep], mean[keep], marker="o", ms=3, label=str(controller))
            if any(len(v) > 1 for v in stats) and metric not in RATES:
                low = np.array([_aggregate(v, "min") for v in stats])
                high = np.array([_aggregate(v, "max") for v in stats])
                ax.fill_between(positions[keep], low[keep], high[keep], alpha=0.15)
        ax.set_xlabel(name)
        ax.set_ylabel(LABELS.get(metric, metric))
        if not numeric:
            ax.set_xticks(positions, [str(x) for x in xs], rotation=20)
        ax.grid(alpha=0.3)
    for k in range(len(metrics), nrows * ncols):
        axes[k // ncols][k % ncols].set_visible(False)
    axes[0][0].legend(fontsize="small")
    fig.suptitle(f"metrics against {name} (mean over the other swept fields; band: min-max)")
    path = out_dir / f"vs_{_safe(name)}.png"
    fig.savefig(path, dpi=110)
    return path


def _heat_figure(rows: list[dict[str, Any]], a: str, b: str, controllers: list[Any],
                 metrics: list[str], out_dir: Path) -> Path:
    """Heat maps over (a, b): a row per controller, a column per metric.

    Two numeric fields whose grid is mostly empty (random samples) are drawn as a scatter
    coloured by the metric instead: a heat map of them would be nearly all blank cells.
    """
    xs, ys = _distinct(rows, a), _distinct(rows, b)
    pairs = {(r.get(a), r.get(b)) for r in rows}
    scatter = _numeric(xs) and _numeric(ys) and len(pairs) < 0.5 * len(xs) * len(ys)
    fig, axes = _figure(len(controllers), len(metrics), 4.4, 3.4)
    for i, controller in enumerate(controllers):
        mine = [r for r in rows if r.get("controller") == controller]
        for j, metric in enumerate(metrics):
            ax = axes[i][j]
            limits = {"vmin": 0.0, "vmax": 1.0} if metric in RATES else {}
            if scatter:
                points = [(r[a], r[b], float(r[metric])) for r in mine
                          if r.get(metric) is not None and r.get(a) is not None
                          and r.get(b) is not None]
                if points:
                    px, py, pv = (np.array(v) for v in zip(*points, strict=True))
                    image = ax.scatter(px, py, c=pv, cmap="viridis", s=24, **limits)
                    fig.colorbar(image, ax=ax, label=LABELS.get(metric, metric))
            else:
                grid = np.full((len(ys), len(xs)), np.nan)
                for yi, y in enumerate(ys):
                    for xi, x in enumerate(xs):
                        cell = _values([r for r in mine if r.get(a) == x and r.get(b) == y],
                                       metric)
                        grid[yi, xi] = _aggregate(cell, "mean")
                image = ax.imshow(grid, origin="lower", aspect="auto", cmap="viridis", **limits)
                fig.colorbar(image, ax=ax, label=LABELS.get(metric, metric))
                if len(xs) <= 12 and len(ys) <= 12:
                    for (yi, xi), value in np.ndenumerate(grid):
                        if not np.isnan(value):
                            dark = image.norm(value) < 0.6
                            ax.text(xi, yi, f"{value:.3g}", ha="center", va="center",
                                    fontsize="x-small", color="w" if dark else "k")
                ax.set_xticks(range(len(xs)), [_tick(x) for x in xs], rotation=30)
                ax.set_yticks(range(len(ys)), [_tick(y) for y in ys])
            ax.set_xlabel(a)
            ax.set_ylabel(b)
            ax.set_title(f"{controller}: {LABELS.get(metric, metric)}", fontsize="small")
    path = out_dir / f"heat_{_safe(a)}__{_safe(b)}.png"
    fig.savefig(path, dpi=110)
    return path


def _tick(value: Any) -> str:
    return f"{value:.3g}" if isinstance(value, float) else str(value)


def _cell(value: float) -> str:
    return "-" if math.isnan(value) else f"{value:.4g}"


def _excursions(rows: list[dict[str, Any]], shown: list[str], limit: int = 20) -> list[str]:
    """The section listing the runs that left the road or lost control, and when."""
    off = [r for r in rows if r.get("left_road") or r.get("lost_control")]
    if not off:
        return []
    lines = ["## Left the road or lost control", "",
             f"{len(off)} of {len(rows)} completed runs (left the road: the car's rectangle "
             "beyond y = 0 or lanes x lane width; lost control: |theta| > pi/2 or the slip "
             "angle beta beyond the tyre's peak slip).", ""]
    for r in off[:limit]:
        values = ", ".join(f"{name} = {_tick(r.get(name))}" for name in shown
                           if r.get(name) is not None)
        events = [f"{what} at t = {r[key + '_time']:.4g} s"
                  for key, what in (("left_road", "left the road"),
                                    ("lost_control", "lost control"))
                  if r.get(key) and r.get(key + "_time") is not None]
        lines.append(f"- `{r.get('point_id')}` ({values}): " + "; ".join(events))
    if len(off) > limit:
        lines.append(f"- ... and {len(off) - limit} more")
    return [*lines, ""]


def _markdown(path: Path, rows: list[dict[str, Any]], completed: list[dict[str, Any]],
              parameters: list[str], swept: list[str], controllers: list[Any],
              figures: list[Path], out_dir: Path) -> str:
    failed = [r for r in rows if not r.get("completed")]
    lines = [f"# Sweep report: {path.name}", "",
             f"Table `{path}`: {len(rows)} runs, {len(rows) - len(failed)} completed, "
             f"{len(failed)} failed.", ""]
    if swept or "controller" in parameters:
        lines += ["## Swept fields", ""]
        for name in ["controller", *swept]:
            values = _distinct(rows, name)
            shown = ", ".join(_tick(v) for v in values[:12]) + (" ..." if len(values) > 12 else "")
            lines.append(f"- `{name}`: {len(values)} values ({shown})")
        fixed = [p for p in parameters if p not in swept and p != "controller"]
        for name in fixed:
            shown = ", ".join(_tick(v) for v in _distinct(rows, name))
            lines.append(f"- `{name}` (fixed): {shown}")
        lines.append("")
    columns = [c for c in AGGREGATES if any(r.get(c[0]) is not None for r in completed)]
    lines += ["## Per controller", "",
              "| controller | runs | failed | " + " | ".join(h for _, _, h in columns) + " |",
              "|---|---:|---:|" + "---:|" * len(columns)]
    for controller in controllers:
        mine = [r for r in rows if r.get("controller") == controller]
        mine_completed = [r for r in completed if r.get("controller") == controller]
        cells = [_cell(_aggregate(_values(mine_completed, m), how)) for m, how, _ in columns]
        failures = sum(not r.get("completed") for r in mine)
        lines.append(f"| {controller} | {len(mine)} | {failures} | " + " | ".join(cells) + " |")
    lines += ["", "Rates, aggregates and figures are over the completed runs; the failed "
              "ones are listed below.", ""]
    lines += _excursions(completed, ["controller", *swept])
    if figures:
        lines += ["## Figures", ""]
        for figure in figures:
            lines += [f"![{figure.stem}]({figure.relative_to(out_dir)})", ""]
    if failed:
        lines += ["## Failures", ""]
        counts: dict[tuple[str, str], int] = {}
        for r in failed:
            key = (str(r.get("failure_kind")), str(r.get("failure")))
            counts[key] = counts.get(key, 0) + 1
        for (kind, text), n in sorted(counts.items(), key=lambda kv: -kv[1])[:10]:
            lines.append(f"- {n} x ({kind}) {text}")
        lines.append("")
    return "\n".join(lines)
