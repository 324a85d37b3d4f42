"""The ``sweep`` and ``report`` subcommands; ``register(subparsers)`` adds them to the CLI.

Errors are ``ScenarioError`` (bad study, table or option: exit 2) or ``RunError``, which
the testbench CLI prints as one line. ``sweep`` exits 0 when every point has a row, also
when runs failed during the run (those are results); 1 when points could not be run at all
(a failure before or outside the run: see the failure column).
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any


def register(subparsers: Any) -> None:
    """Add ``sweep`` and ``report`` to the ``testbench`` subcommands."""
    sweep = subparsers.add_parser(
        "sweep", help="many closed-loop runs over a grid or random sample -> Parquet table",
        description="Run every point of a study (a grid or random sample over scenario "
                    "fields) not yet in its table; a rerun continues an interrupted sweep.")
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
    sweep.set_defaults(func=_cmd_sweep)

    report = subparsers.add_parser(
        "report", help="plots and a markdown summary of a sweep's table",
        description="Draw metric-vs-field plots (one line per controller), heat maps over "
                    "pairs of swept fields, and report.md with per-controller aggregates.")
    report.add_argument("table", help="a table written by 'testbench sweep'")
    report.add_argument("--out", metavar="DIR", help="output directory (default: TABLE-report)")
    report.add_argument("--metrics", metavar="A,B,...",
                        help="metrics to plot (default: the main ones present)")
    report.set_defaults(func=_cmd_report)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from testbench.core.errors import ScenarioError
    from testbench.studies.sweep.engine import SweepSettings, plan_study, run_study

    if args.limit is not None and args.limit < 0:
        raise ScenarioError(f"--limit {args.limit}: need a number >= 0")
    settings = SweepSettings(workers=args.workers, dask=args.dask, table=args.table,
                             keep_rrd=args.keep_rrd, limit=args.limit,
                             retry_failed=args.retry_failed, progress=not args.quiet)
    if args.dry_run:
        from testbench.core.errors import ModelError
        from testbench.studies.sweep.study import PointChecker

        plan = plan_study(args.study, settings)
        checker = PointChecker(plan.study)
        refused = 0
        for point in plan.todo:
            try:
                checker.check(point)
                note = ""
            except (ScenarioError, ModelError) as error:
                refused += 1
                note = f"  [refused: {error}]"
            print(f"{point.point_id}  {point.label}{note}")
        print(f"{len(plan.todo)} of {len(plan.points)} points to run"
              f"{f', {plan.remaining} after those' if plan.remaining else ''}"
              f"{f', {refused} refused by their checks' if refused else ''}; table: {plan.table}")
        return 0
    try:
        with _sigterm_as_interrupt():
            result = run_study(args.study, settings)
    except KeyboardInterrupt:
        if getattr(args, "debug", False):
            raise
        print("testbench: interrupted; the table keeps every finished run: run the same "
              "command to continue", file=sys.stderr)
        return 130
    if not args.quiet:
        print(result.text())
    if result.not_run:
        print(f"testbench: {len(result.not_run)} point(s) could not be run; see the failure "
              f"column of {result.table} (--retry-failed runs them again)", file=sys.stderr)
        return 1
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from testbench.studies.sweep.reporting import report

    metrics = [m.strip() for m in args.metrics.split(",") if m.strip()] if args.metrics else None
    result = report(args.table, args.out, metrics)
    print(f"report: {result.markdown}")
    for figure in result.figures:
        print(f"figure: {figure}")
    return 0


@contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM ends the sweep like Ctrl-C does: the table is written before the exit."""

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    try:
        previous = signal.signal(signal.SIGTERM, interrupt)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
