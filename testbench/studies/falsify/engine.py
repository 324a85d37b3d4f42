"""A whole falsification: both methods' searches, the results table, and the outputs.

``falsify(study)`` runs the optimiser's search and then the random baseline's on one
executor, every evaluation a row of ``OUT/evaluations.parquet``; then it writes the least
robust point found as ``OUT/worst.toml``, replays that file with ``testbench.run`` into
``OUT/worst.rrd`` (and checks that the replay gives the same robustness), and draws
``OUT/convergence.png``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from testbench.studies.falsify.objective import COLUMNS, Robustness
from testbench.studies.falsify.outputs import convergence_plot, scenario_tables, write_scenario
from testbench.studies.falsify.search import Evaluation, Evaluator, Search, search
from testbench.studies.falsify.study import FalsifyStudy, load_falsify_study
from testbench.studies.sweep.executors import Executor, make_executor
from testbench.studies.sweep.progress import ProgressBar
from testbench.studies.sweep.table import ResultTable


@dataclass
class FalsifyOptions:
    """How to run a falsification (the options of ``testbench falsify``)."""

    workers: int | None = None
    """Worker processes (None: the usable cores; 0: in this process)."""
    dask: str | None = None
    """None: local processes; 'local': a new Dask LocalCluster; or a scheduler address."""
    out: str | Path | None = None
    """Output directory (default: STUDY-falsify/ beside the study)."""
    progress: bool = True
    replay: bool = True
    """Write the worst point's scenario file and replay it into a recording."""


@dataclass
class FalsifyResult:
    """What a falsification found, and where it wrote it."""

    study: FalsifyStudy
    searches: list[Search]
    out: Path
    table: Path
    ran: int = 0
    """Runs made by this call (the others came from the table)."""
    worst: Evaluation | None = None
    worst_method: str = ""
    scenario: Path | None = None
    recording: Path | None = None
    replay_robustness: float | None = None
    plot: Path | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def falsified(self) -> bool:
        """A violation was found (by either method)."""
        return any(s.first_violation is not None for s in self.searches)

    @property
    def replays_exactly(self) -> bool | None:
        if self.worst is None or self.replay_robustness is None:
            return None
        return self.replay_robustness == self.worst.robustness

    def figures(self) -> dict[str, Any]:
        """The result as plain data (``OUT/result.json``)."""
        s = self.study.settings
        worst = self.worst
        return {
            "study": self.study.source, "requirement": self.study.requirement,
            "formula": self.study.formula, "budget": s.budget, "batch": s.batch,
            "seed": s.seed, "stop_at_violation": s.stop_at_violation,
            "falsified": self.falsified,
            "methods": {f.method: {
                "runs": f.runs, "first_violation": f.first_violation, "failed": f.failed,
                "best_robustness": f.best.robustness if f.best else None,
                "best_run": f.best.number if f.best else None,
                "best_so_far": f.best_so_far()} for f in self.searches},
            "worst": None if worst is None else {
                "method": self.worst_method, "run": worst.number, "values": worst.values,
                "robustness": worst.robustness, "violated_at": worst.violated_at,
                "replay_robustness": self.replay_robustness,
                "replays_exactly": self.replays_exactly,
                "scenario": str(self.scenario) if self.scenario else None,
                "recording": str(self.recording) if self.recording else None},
            "table": str(self.table), "plot": str(self.plot) if self.plot else None,
        }

    def text(self) -> str:
        """The terminal summary."""
        s, study = self.study.settings, self.study
        lines = [f"falsify: {study.requirement} ({study.formula}), {s.budget} runs per method "
                 f"in batches of {s.batch}, seed {s.seed}"
                 f"{', stop at the first violation' if s.stop_at_violation else ''}"]
        for f in self.searches:
            best = f.best
            found = (f"first violation at run {f.first_violation}" if f.first_violation
                     else "no violation")
            lines.append(f"  {f.method:<12} {found}; least robustness "
                         f"{_g(best.robustness) if best else '-'}"
                         f"{f' at run {best.number}' if best else ''}; {f.runs} runs"
                         f"{f', {f.failed} did not complete' if f.failed else ''}")
        if self.worst is not None:
            values = " ".join(f"{k}={_g(v)}" for k, v in self.worst.values.items())
            lines.append(f"worst: {self.worst_method} run {self.worst.number}: {values}: "
                         f"robustness {self.worst.robustness!r}"
                         + (f", violated at t = {_g(self.worst.violated_at)} s"
                            if self.worst.violated_at is not None else ""))
            if self.replay_robustness is not None:
                same = "the same" if self.replays_exactly else "DIFFERENT"
                lines.append(f"replay: robustness {self.replay_robustness!r} ({same})")
        for label, path in (("scenario", self.scenario), ("recording", self.recording),
                            ("plot", self.plot), ("table", self.table)):
            if path is not None:
                lines.append(f"{label + ':':<11}{path}")
        return "\n".join([*lines, *self.notes])


def falsify(study: FalsifyStudy | str | Path, options: FalsifyOptions | None = None, *,
            executor: Executor | None = None) -> FalsifyResult:
    """Search for the least robust point of the study's requirement; see the module."""
    options = options or FalsifyOptions()
    if not isinstance(study, FalsifyStudy):
        study = load_falsify_study(study)
    out = Path(options.out) if options.out is not None else study.default_out
    table_path = out / "evaluations.parquet"
    own = executor is None
    if executor is None:
        executor = make_executor(options.workers, options.dask)
    columns = {**study.parameter_columns(), **COLUMNS}
    bar = ProgressBar(study.settings.budget * len(study.methods), enabled=options.progress)
    with ResultTable(table_path, columns) as table:
        try:
            executor.start()
            evaluator = Evaluator(study, table, executor, bar)
            searches = [search(study, method, evaluator) for method in study.methods]
        finally:
            bar.close()
            if own:
                executor.close()
        for stale in set(table.rows) - evaluator.used:  # rows of an earlier form of the study
            del table.rows[stale]
        table.write()
    result = FalsifyResult(study, searches, out, table_path, ran=evaluator.ran)
    scored = [(f.best, f.method) for f in searches if f.best is not None]
    if scored:
        result.worst, result.worst_method = min(scored, key=lambda b: b[0].robustness)
    if options.replay and result.worst is not None:
        _replay(result, result.worst)
    result.plot = convergence_plot(searches, study.requirement, study.study.name,
                                   out / "convergence.png")
    (out / "result.json").write_text(json.dumps(result.figures(), indent=1) + "\n",
                                     encoding="utf-8")
    return result


def _replay(result: FalsifyResult, worst: Evaluation) -> None:
    """Write the worst point's scenario and run it from that file into ``worst.rrd``."""
    from testbench.assembly.runner import run

    study = result.study
    name = f"{Path(study.source).stem}-worst"
    description = (f"The least robust point of {study.requirement} found by "
                   f"'testbench falsify {study.source}' ({result.worst_method}, run "
                   f"{worst.number})")
    result.scenario = write_scenario(scenario_tables(worst.point, name, description),
                                     result.out / "worst.toml")
    replay = run(None, None, str(result.scenario), out=result.out / "worst.rrd")
    result.recording = replay.recording
    result.replay_robustness = Robustness(study.requirement)(replay)["robustness"]
    if replay.failure:
        result.notes.append(f"note: the replay did not complete: {replay.failure}")


def _g(value: float | None) -> str:
    return "-" if value is None else (f"{value:.6g}" if isinstance(value, float) else str(value))
