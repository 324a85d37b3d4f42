"""``testbench reproduce``: rebuild the reference study's Figs. 8-10 and Table II from scratch.

``reproduce(targets, out, settings)`` runs every point of the chosen figures through
``testbench.run`` (in parallel, each run kept as ``out/runs/<key>.rrd``), writes a PNG and a
CSV per figure, and ``out/report.md`` with each of the paper's claims next to our measure and a
verdict. ``ReproduceSettings.reduced_form()`` is the short CI form.

Only ``argparse`` is imported here, so the CLI can register the subcommand cheaply; the
heavy modules load when a reproduction runs.
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from testbench.core.errors import ScenarioError

if TYPE_CHECKING:
    from testbench.studies.reproduce.claims import ClaimResult
    from testbench.studies.reproduce.studies import ReproduceSettings, TimingRow
    from testbench.studies.reproduce.sweep import RunData

TARGETS = ("fig8", "fig9", "fig10", "table2")
CLAIM_TARGETS = {"F8-": "fig8", "PID-": "fig8", "lane-in-1s": "fig8", "F9-": "fig9",
                 "F10-": "fig10", "T2-": "table2", "conclusion-": "table2"}
"""Which target a claim belongs to, by the start of its id."""


@dataclass
class ReproduceResult:
    """What a reproduction produced."""

    out: Path
    targets: tuple[str, ...]
    runs: dict[str, "RunData"]
    claims: list["ClaimResult"]
    timing: list["TimingRow"]
    files: list[Path] = field(default_factory=list)
    sweep_wall: float = 0.0
    total_wall: float = 0.0

    @property
    def report(self) -> Path:
        return self.out / "report.md"


def expand_targets(targets: str | list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """``all`` -> every target; checks names."""
    items = [targets] if isinstance(targets, str) else list(targets)
    out: list[str] = []
    for item in items:
        if item == "all":
            out.extend(TARGETS)
        elif item in TARGETS:
            out.append(item)
        else:
            raise ScenarioError(f"reproduce target '{item}': use one of {', '.join(TARGETS)} or all")
    return tuple(t for t in TARGETS if t in out)


def claim_target(claim_id: str) -> str:
    for prefix, target in CLAIM_TARGETS.items():
        if claim_id.startswith(prefix):
            return target
    raise ScenarioError(f"claim {claim_id}: belongs to no target")


def reproduce(targets: str | list[str] | tuple[str, ...], out: str | Path,
              settings: "ReproduceSettings | None" = None, command: str = "") -> ReproduceResult:
    """Run the targets' sweeps, write figures, CSVs and report.md under ``out``."""
    from testbench.studies.reproduce import claims as claims_mod
    from testbench.studies.reproduce import report as report_mod
    from testbench.studies.reproduce import studies
    from testbench.studies.reproduce.sweep import run_sweep

    start = time.perf_counter()
    settings = settings or studies.ReproduceSettings()
    settings.check()
    chosen = expand_targets(targets)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    runs_dir = out / "runs"

    figures = [f(settings) for name, f in (("fig8", studies.fig8), ("fig9", studies.fig9),
                                            ("fig10", studies.fig10)) if name in chosen]
    timing_specs = studies.table2_specs(settings) if "table2" in chosen else {}
    specs = [s for f in figures for s in f.specs()]
    if "table2" in chosen:
        if not any(f.name == "fig10" for f in figures):
            specs += studies.fig10(settings).specs()  # the claims on Table II use Fig. 10's runs
        specs += [s for group in timing_specs.values() for s in group]

    sweep_start = time.perf_counter()
    runs = run_sweep(specs, runs_dir, settings.workers, settings.progress)
    sweep_wall = time.perf_counter() - sweep_start

    files: list[Path] = []
    for figure in figures:
        csv, png = out / f"{figure.name}.csv", out / f"{figure.name}.png"
        studies.write_columns(studies.figure_columns(figure, runs), csv)
        studies.plot_figure(figure, runs, png)
        files += [png, csv]
    timing = studies.table2_rows(timing_specs, runs) if timing_specs else []
    if timing:
        studies.write_table2_csv(timing, out / "table2.csv")
        studies.plot_table2(timing, out / "table2.png")
        files += [out / "table2.png", out / "table2.csv"]

    tuning_text = None
    if set(chosen) == set(TARGETS):
        from testbench.studies import tuning

        tuned = tuning.pid_tuning("lane-change", runs_dir=runs_dir)
        tuning_text = tuning.format_report(tuned)
        tuning.plot_report(tuned, out / "pid-tuning.png")
        tuning.write_csv(tuned, out / "pid-tuning.csv")
        files += [out / "pid-tuning.png", out / "pid-tuning.csv"]

    evidence = claims_mod.Evidence(runs, settings, timing)
    relevant = [c for c in claims_mod.CLAIMS if claim_target(c.id) in chosen]
    results = claims_mod.evaluate(evidence, relevant)
    total_wall = time.perf_counter() - start
    inputs = report_mod.ReportInputs(out, chosen, settings, figures, runs, results, timing,
                                     sweep_wall, total_wall, tuning_text, command)
    files.append(report_mod.write(inputs))
    return ReproduceResult(out, chosen, runs, results, timing, files, sweep_wall, total_wall)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from testbench.studies.reproduce.report import counts
    from testbench.studies.reproduce.studies import ReproduceSettings

    options: dict[str, Any] = {"workers": args.workers, "progress": not args.no_progress}
    if args.repeats is not None:
        options["timing_repeats"] = args.repeats
    settings = (ReproduceSettings.reduced_form(**options) if args.reduced
                else ReproduceSettings(**options))
    command = f"testbench reproduce {args.target} --out {args.out}" + (" --reduced" if args.reduced else "")
    result = reproduce(args.target, args.out, settings, command=command)
    n = counts(result.claims)
    for r in result.claims:
        print(f"{r.verdict:<12} {r.claim.id:<22} {r.outcome.measured}")
    print(f"\n{n['holds']} hold, {n['differs']} differ, {n['not checked']} not checked; "
          f"{len(result.runs)} runs in {result.sweep_wall:.1f} s ({result.total_wall:.1f} s in all)")
    print(f"report: {result.report}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``testbench reproduce {fig8,fig9,fig10,table2,all}`` to the CLI's subcommands."""
    p = subparsers.add_parser("reproduce", help="the paper's Figs. 8-10 and Table II, claim by claim")
    p.add_argument("target", choices=[*TARGETS, "all"], help="what to reproduce")
    p.add_argument("--out", required=True, help="directory for the PNGs, CSVs, runs/ and report.md")
    p.add_argument("--reduced", action="store_true",
                   help="the short CI form: fewer points, one timing run")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="parallel run processes (default: 2, or 1 on a one-core machine)")
    p.add_argument("--repeats", type=int, help="timed runs per formulation for Table II "
                                                "(default 10, reduced 3)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=_cmd_reproduce)
