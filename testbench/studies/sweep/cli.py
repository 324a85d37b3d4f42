"""The ``sweep`` and ``report`` subcommands: their arguments, and where they run.

Only argparse is imported here; the sweep machinery (``commands.py``) loads when one of
them runs.
"""

from __future__ import annotations

import argparse
from typing import Any

from testbench.studies.subcommand import Subcommand, register_all


def add_sweep_arguments(sweep: argparse.ArgumentParser) -> None:
    sweep.add_argument("study", help="study file (TOML; format: testbench/sweep/study.py)")
    sweep.add_argument("--workers", type=int, metavar="N",
                       help="worker processes (default: the usable cores; 0: this process)")
    sweep.add_argument("--dask", metavar="local|ADDRESS",
                       help="run on Dask: 'local' starts a LocalCluster of --workers processes; "
                            "tcp://HOST:PORT uses that cluster")
    sweep.add_argument("--table", metavar="PATH",
                       help="results table (default: STUDY.parquet beside the study)")
    sweep.add_argument("--keep-rrd", action="store_true",
                       help="keep each run's recording as TABLE-runs/POINT_ID.rrd")
    sweep.add_argument("--limit", type=int, metavar="N",
                       help="run at most N of the missing points (rerun for the rest)")
    sweep.add_argument("--retry-failed", action="store_true",
                       help="run again the points whose run did not complete")
    sweep.add_argument("--dry-run", action="store_true",
                       help="check and list the points that would run; run nothing")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar, no summary")


def add_report_arguments(report: argparse.ArgumentParser) -> None:
    report.add_argument("table", help="a table written by 'testbench sweep'")
    report.add_argument("--out", metavar="DIR", help="output directory (default: TABLE-report)")
    report.add_argument("--metrics", metavar="A,B,...",
                        help="metrics to plot (default: the main ones present)")


SUBCOMMANDS = (
    Subcommand(
        "sweep", "many closed-loop runs over a grid or random sample -> Parquet table",
        add_sweep_arguments, "testbench.studies.sweep.commands:sweep_command",
        description="Run every point of a study (a grid or random sample over scenario "
                    "fields) not yet in its table; a rerun continues an interrupted sweep."),
    Subcommand(
        "report", "plots and a markdown summary of a sweep's table",
        add_report_arguments, "testbench.studies.sweep.commands:report_command",
        description="Draw metric-vs-field plots (one line per controller), heat maps over "
                    "pairs of swept fields, and report.md with per-controller aggregates."),
)


def register(subparsers: Any) -> None:
    """Add ``sweep`` and ``report`` to an argparse ``add_subparsers()`` object."""
    register_all(subparsers, SUBCOMMANDS)
