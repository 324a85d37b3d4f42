"""One reproduction: run the chosen targets' sweeps, then write figures, CSVs and report.md."""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from testbench.studies.reproduce import claims as claims_mod
from testbench.studies.reproduce import report as report_mod
from testbench.studies.reproduce import sensitivity, studies, table2_tools
from testbench.studies.reproduce.claims import ClaimResult
from testbench.studies.reproduce.report import counts
from testbench.studies.reproduce.studies import ReproduceSettings, TimingRow
from testbench.studies.reproduce.sweep import RunData, run_sweep
from testbench.studies.reproduce.targets import TARGETS, expand_targets
from testbench.studies.tuning.analysis import pid_tuning
from testbench.studies.tuning.report import format_report, plot_report, write_csv


@dataclass
class ReproduceResult:
    """What a reproduction produced."""

    out: Path
    targets: tuple[str, ...]
    runs: dict[str, RunData]
    claims: list[ClaimResult]
    timing: list[TimingRow]
    files: list[Path] = field(default_factory=list)
    sweep_wall: float = 0.0
    total_wall: float = 0.0
    tools: list[TimingRow] = field(default_factory=list)
    """Table II with ipopt / bonmin through CasADi, rebuilt per call."""

    @property
    def report(self) -> Path:
        return self.out / "report.md"


def reproduce(targets: str | list[str] | tuple[str, ...], out: str | Path,
              settings: ReproduceSettings | None = None, command: str = "") -> ReproduceResult:
    """Run the targets' sweeps, write figures, CSVs and report.md under ``out``."""
    start = time.perf_counter()
    settings = settings or studies.ReproduceSettings()
    settings.check()
    chosen = expand_targets(targets)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs_dir = out / "runs"

    figures = [f(settings, R) for name, f in (("fig8", studies.fig8), ("fig9", studies.fig9))
               if name in chosen for R in settings.readings]
    figures += [studies.fig10(settings)] if "fig10" in chosen else []
    timing_specs = studies.table2_specs(settings) if "table2" in chosen else {}
    tools_specs = table2_tools.tools_specs(settings) if "table2" in chosen else {}
    specs = [s for f in figures for s in f.specs()]
    with_sensitivity = "fig10" in chosen and settings.sensitivity
    if with_sensitivity:
        specs += sensitivity.specs(settings)
    if "table2" in chosen:
        if not any(f.name == "fig10" for f in figures):
            specs += studies.fig10(settings).specs()  # the claims on Table II use Fig. 10's runs
        specs += [s for group in timing_specs.values() for s in group]

    sweep_start = time.perf_counter()
    runs = run_sweep(specs, runs_dir, settings.workers, settings.progress)
    # the CasADi runs after the others, so bonmin's seconds per call do not load the machine
    # while DAQP's milliseconds are timed
    runs.update(run_sweep(list(tools_specs.values()), runs_dir, settings.workers, settings.progress)
                if tools_specs else {})
    sweep_wall = time.perf_counter() - sweep_start

    files: list[Path] = []
    for figure in figures:
        csv, png = out / f"{figure.name}.csv", out / f"{figure.name}.png"
        studies.write_columns(studies.figure_columns(figure, runs), csv)
        studies.plot_figure(figure, runs, png)
        files += [png, csv]
    if with_sensitivity:
        files += sensitivity.write_files(runs, settings, out)
    timing = studies.table2_rows(timing_specs, runs) if timing_specs else []
    if timing:
        studies.write_table2_csv(timing, out / "table2.csv")
        studies.plot_table2(timing, out / "table2.png")
        files += [out / "table2.png", out / "table2.csv"]
    tools = table2_tools.tools_rows(tools_specs, runs) if tools_specs else []
    if tools:
        table2_tools.write_tools_csv(tools, out / "table2-tools.csv")
        files.append(out / "table2-tools.csv")

    tuning_text = None
    if set(chosen) == set(TARGETS):
        tuned = pid_tuning("lane-change", runs_dir=runs_dir)
        tuning_text = format_report(tuned)
        plot_report(tuned, out / "pid-tuning.png")
        write_csv(tuned, out / "pid-tuning.csv")
        files += [out / "pid-tuning.png", out / "pid-tuning.csv"]

    results = claims_mod.evaluate_targets(runs, settings, timing, chosen, tools)
    total_wall = time.perf_counter() - start
    inputs = report_mod.ReportInputs(out, chosen, settings, figures, runs, results, timing,
                                     sweep_wall, total_wall, tuning_text, command, tools)
    files.append(report_mod.write(inputs))
    return ReproduceResult(out, chosen, runs, results, timing, files, sweep_wall, total_wall, tools)


def reproduce_command(args: argparse.Namespace) -> int:
    """``testbench reproduce TARGET --out DIR``."""
    options: dict[str, Any] = {"workers": args.workers, "progress": not args.no_progress}
    if args.repeats is not None:
        options["timing_repeats"] = args.repeats
    settings = (ReproduceSettings.reduced_form(**options) if args.reduced
                else ReproduceSettings(**options))
    command = f"testbench reproduce {args.target} --out {args.out}" + (" --reduced" if args.reduced else "")
    result = reproduce(args.target, args.out, settings, command=command)
    n = counts(result.claims)
    for r in result.claims:
        print(f"{r.verdict:<22} {r.key:<26} {r.outcome.measured}")
    tally = ", ".join(f"{count} {word}" for word, count in n.items() if count)
    print(f"\n{tally}; {len(result.runs)} runs in {result.sweep_wall:.1f} s "
          f"({result.total_wall:.1f} s in all)")
    print(f"report: {result.report}")
    return 0
