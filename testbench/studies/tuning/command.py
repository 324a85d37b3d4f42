"""``testbench tune pid``: tune, print the report, write the figure and the CSV."""

from __future__ import annotations

import argparse
from pathlib import Path

from testbench.studies.tuning.analysis import pid_tuning
from testbench.studies.tuning.design import TuningSettings
from testbench.studies.tuning.report import format_report, plot_report, write_csv


def tune_command(args: argparse.Namespace) -> int:
    """``testbench tune pid``."""
    settings = TuningSettings(phase_margin=args.pm, crossover=args.wc,
                              integral_ratio=args.integral_ratio, real_duration=args.duration)
    out = Path(args.out) if args.out else None
    runs_dir = out / "runs" if out is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    report = pid_tuning(args.scenario, settings, runs_dir, list(args.set))
    print(format_report(report))
    if out is not None:
        plot_report(report, out / "pid-tuning.png")
        write_csv(report, out / "pid-tuning.csv")
        print(f"\nfigure: {out / 'pid-tuning.png'}\ndata:   {out / 'pid-tuning.csv'}")
    return 0
