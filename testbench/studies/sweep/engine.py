"""A whole sweep: the study's points, minus those already in the table, run and recorded.

``run_study`` reads the study, skips the points whose rows are in the table (so a rerun of
an interrupted sweep continues where it stopped), checks the rest in this process, runs
them on the executor and adds each row to the table as it comes back.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from testbench.studies.sweep.executors import Executor, make_executor
from testbench.studies.sweep.progress import ProgressBar
from testbench.studies.sweep.study import Point, PointChecker, Study, load_study, representatives
from testbench.studies.sweep.table import ResultTable, read_table
from testbench.studies.sweep.worker import failed_row, run_point


@dataclass
class SweepSettings:
    """How to run a study (the options of ``testbench sweep``)."""

    workers: int | None = None
    """Worker processes (None: the usable cores; 0: in this process, local only)."""
    dask: str | None = None
    """None: local processes; 'local': a new Dask LocalCluster; or a scheduler address."""
    table: str | Path | None = None
    """The results table (default: STUDY.parquet beside the study file)."""
    keep_rrd: bool = False
    """Keep each run's recording as TABLE-runs/<point_id>.rrd."""
    limit: int | None = None
    """Run at most this many of the missing points (a partial sweep; rerun for the rest)."""
    retry_failed: bool = False
    """Run again the points whose row says the run did not complete."""
    progress: bool = True
    """Show the progress bar (only ever on a terminal)."""


@dataclass
class SweepResult:
    """What a sweep did."""

    table: Path
    points: int
    """Points of the study."""
    skipped: int
    """Points whose rows were in the table already."""
    ran: list[str] = field(default_factory=list)
    """Point ids run by this sweep, in the order they finished."""
    failed: list[str] = field(default_factory=list)
    """Of those, the ones whose run did not complete."""
    not_run: list[str] = field(default_factory=list)
    """Of those, the ones that failed before or outside the run (failure kind setup or
    crash): problems of the testbench or the study, not results."""
    remaining: int = 0
    """Points left for a later sweep (``limit``)."""
    executor: str = ""
    startup: float = 0.0
    """Time to start the executor (s)."""
    elapsed: float = 0.0
    """Time from the first dispatch to the last row (s)."""
    writes: int = 0
    write_time: float = 0.0
    """Table rewrites and their total time (s)."""

    @property
    def runs_per_second(self) -> float:
        return len(self.ran) / self.elapsed if self.elapsed > 0 else 0.0

    def text(self) -> str:
        """Two lines for the terminal."""
        parts = [f"{len(self.ran)} ran"]
        if self.failed:
            parts.append(f"{len(self.failed)} failed")
        if self.skipped:
            parts.append(f"{self.skipped} already in the table")
        if self.remaining:
            parts.append(f"{self.remaining} left for the next sweep")
        rate = (f"; {self.runs_per_second:.1f} runs/s on {self.executor}" if self.ran else "")
        return f"sweep: {self.points} points: {', '.join(parts)}{rate}\ntable: {self.table}"


@dataclass
class SweepPlan:
    """The points of a study and which of them a sweep would run."""

    study: Study
    table: Path
    points: list[Point]
    todo: list[Point]
    remaining: int


def plan_study(study: Study | str | Path, settings: SweepSettings | None = None,
               done: set[str] | None = None) -> SweepPlan:
    """The study's points and those still to run (``done``: ids in the table; read if None)."""
    settings = settings or SweepSettings()
    if not isinstance(study, Study):
        study = load_study(study)
    table = Path(settings.table) if settings.table is not None else study.default_table
    points = study.points()
    if done is None:
        done = set()
        if table.exists():
            existing = read_table(table)
            rows = existing.select([c for c in ("point_id", "completed")
                                    if c in existing.column_names]).to_pylist()
            done = {r["point_id"] for r in rows
                    if not settings.retry_failed or r.get("completed")}
    todo = [p for p in points if p.point_id not in done]
    remaining = 0
    if settings.limit is not None:
        remaining = max(0, len(todo) - settings.limit)
        todo = todo[: max(settings.limit, 0)]
    if settings.keep_rrd:
        runs = table.resolve().with_name(table.stem + "-runs")
        todo = [dataclasses.replace(p, out=str(runs / f"{p.point_id}.rrd")) for p in todo]
    return SweepPlan(study, table, points, todo, remaining)


def run_study(study: Study | str | Path, settings: SweepSettings | None = None, *,
              executor: Executor | None = None,
              on_row: Callable[[dict[str, Any]], None] | None = None) -> SweepResult:
    """Run every point of ``study`` not yet in its table; see ``SweepSettings``.

    Before anything runs, the first point of each controller and plant is checked in full
    (``testbench.studies.sweep.study``); any other point's error is its run's, a failed row.

    ``executor`` overrides ``settings.workers``/``dask`` (and is left open, for reuse);
    ``on_row`` is called with every new row after it is added to the table.
    """
    settings = settings or SweepSettings()
    if not isinstance(study, Study):
        study = load_study(study)
    table_path = Path(settings.table) if settings.table is not None else study.default_table
    order = [p.point_id for p in study.points()]
    with ResultTable(table_path, study.parameter_columns(), order) as table:
        plan = plan_study(study, settings, table.done(settings.retry_failed))
        result = SweepResult(table_path, len(plan.points), len(plan.points) - len(plan.todo)
                             - plan.remaining, remaining=plan.remaining)
        checker = PointChecker(study)
        for point in representatives(plan.todo):
            checker.check(point)
        if not plan.todo:
            return result
        own = executor is None
        if executor is None:
            executor = make_executor(settings.workers, settings.dask)
        bar: ProgressBar | None = None
        try:
            started = time.perf_counter()
            executor.start()
            result.executor = executor.description
            result.startup = time.perf_counter() - started
            bar = ProgressBar(len(plan.todo), enabled=settings.progress)
            started = time.perf_counter()
            for point, outcome in executor.map_unordered(run_point, plan.todo):
                row = outcome if isinstance(outcome, dict) else failed_row(point, outcome)
                table.add(row)
                result.ran.append(point.point_id)
                if not row["completed"]:
                    result.failed.append(point.point_id)
                    if row.get("failure_kind") in ("setup", "crash"):
                        result.not_run.append(point.point_id)
                bar.update(point.label, failed=not row["completed"])
                if on_row is not None:
                    on_row(row)
            result.elapsed = time.perf_counter() - started
        finally:
            if bar is not None:
                bar.close()
            if own:
                executor.close()
            table.close()  # the final write, before the lock goes
            result.writes, result.write_time = table.writes, table.write_time
    return result
