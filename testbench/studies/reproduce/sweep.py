"""The runs of a reproduction: each one ``testbench.run`` call, executed on local processes.

A ``RunSpec`` says what to run; ``execute`` runs it (in whatever process) through
``testbench.run`` with a recording under ``runs/`` and returns the arrays the figures and
claims need as a picklable ``RunData``. ``run_sweep`` executes many specs on a
pool of local processes (or in this process for one worker) and returns them in spec order,
so results do not depend on which worker finished first: every run is deterministic, and a
parallel sweep gives the same arrays as a serial one (only the wall times differ).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TextIO

import numpy as np

from testbench.assembly.runner import run
from testbench.core.errors import RunError, ScenarioError, TestbenchError
from testbench.studies.sweep.executors import make_executor
from testbench.studies.sweep.progress import ProgressBar

SIGNALS = ("x", "y", "theta", "delta", "lead_x", "lead_y")
"""The signals kept from each run (those present)."""


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep; ``key`` names it and its recording ``runs/<key>.rrd``."""

    key: str
    controller: str
    scenario: str
    overrides: tuple[str, ...] = ()
    duration: float | None = None

    def same_run(self, other: "RunSpec") -> bool:
        return (self.controller, self.scenario, self.overrides, self.duration) == (
            other.controller, other.scenario, other.overrides, other.duration)


@dataclass
class RunData:
    """What a reproduction keeps of one run."""

    spec: RunSpec
    times: np.ndarray
    signals: dict[str, np.ndarray]
    wall_times: np.ndarray
    """Wall time of every call of the controller block (s)."""
    statuses: list[str]
    summary: dict
    recording: Path | None
    failure: str | None = None
    totals: dict[str, float] = field(default_factory=dict)
    """Sum over the calls of each scalar diagnostic of the controller (e.g. QP iterations)."""
    elapsed: float = 0.0
    """Wall time of the whole ``testbench.run`` call (s)."""

    @property
    def compute_time(self) -> float:
        """Total controller compute over the run (s): the Table II measure."""
        return float(np.sum(self.wall_times))

    @property
    def y(self) -> np.ndarray:
        return self.signals["y"]


def execute(spec: RunSpec, runs_dir: Path | None) -> RunData:
    """Run one spec through ``testbench.run``; a module-level function, so workers can pickle it."""
    out = runs_dir / f"{spec.key}.rrd" if runs_dir is not None else None
    start = time.perf_counter()
    result = run(controller=spec.controller, scenario=spec.scenario, overrides=list(spec.overrides),
                 duration=spec.duration, out=out, record=out is not None)
    elapsed = time.perf_counter() - start
    block = result.blocks.get(result.controller) or list(result.blocks.values())[-1]
    signals = {name: np.array(result.signals[name]) for name in SIGNALS if name in result.signals}
    totals = {name: float(np.nansum(values)) for name, values in block.scalars.items()}
    return RunData(spec, np.array(result.times), signals, np.array(block.wall_times),
                   list(block.statuses), result.summary.to_dict(), result.recording,
                   result.failure, totals, elapsed)


def _run_logged(spec: RunSpec, runs_dir: Path | None) -> RunData:
    """``execute`` with testbench errors turned into a message the parent can re-raise.

    Exceptions cross the process boundary by pickling; ours carry only a message, so
    re-raising one in the parent as ``RunError`` naming the run is clearer than the raw
    traceback of a worker.
    """
    try:
        return execute(spec, runs_dir)
    except TestbenchError as error:
        raise RunError(f"run '{spec.key}' ({spec.controller} on {spec.scenario}, "
                       f"{' '.join(spec.overrides) or 'no overrides'}): {error}") from None


def unique_specs(specs: Sequence[RunSpec]) -> list[RunSpec]:
    """Specs in first-seen order, one per key; a key reused for a different run is an error."""
    seen: dict[str, RunSpec] = {}
    for spec in specs:
        known = seen.get(spec.key)
        if known is None:
            seen[spec.key] = spec
        elif not known.same_run(spec):
            raise ScenarioError(f"two different runs are both named '{spec.key}': {known} and {spec}")
    return list(seen.values())


def run_sweep(specs: Sequence[RunSpec], runs_dir: Path | None, workers: int = 2,
              progress: bool = True, stream: TextIO | None = None) -> dict[str, RunData]:
    """Execute every spec once; ``workers`` processes (1 = in this process). Keyed by spec key.

    The processes are the sweep engine's (``testbench.studies.sweep.executors``): spawned fresh, so
    no thread of the parent (Rerun's) is forked half-way, and a worker that dies is reported
    as its run's failure.
    """
    if workers < 1:
        raise ScenarioError(f"--workers {workers}: need at least 1")
    todo = unique_specs(specs)
    if runs_dir is not None:
        runs_dir.mkdir(parents=True, exist_ok=True)
    bar = ProgressBar(len(todo), stream, enabled=progress)
    executor = make_executor(min(workers, len(todo)) if workers > 1 and len(todo) > 1 else 0)
    results: dict[str, RunData] = {}
    try:
        executor.start()
        for spec, out in executor.map_unordered(partial(_run_logged, runs_dir=runs_dir), todo):
            if isinstance(out, BaseException):
                raise out
            results[spec.key] = out
            bar.update(spec.key)
    finally:
        bar.close()
        executor.close()
    return {spec.key: results[spec.key] for spec in todo}
