"""What ``testbench sweep`` and ``testbench report`` do with their parsed arguments.

Errors are ``ScenarioError`` (bad study, table or option: exit 2) or ``RunError``, which
the testbench CLI prints as one line. ``sweep`` exits 0 when every point has a row, also
when runs failed during the run (those are results); 1 when points could not be run at all
(a failure before or outside the run: see the failure column).
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

from testbench.core.errors import ModelError, ScenarioError
from testbench.studies.sweep.engine import SweepSettings, plan_study, run_study
from testbench.studies.sweep.reporting import report
from testbench.studies.sweep.study import PointChecker

T = TypeVar("T")


def sweep_command(args: argparse.Namespace) -> int:
    """``testbench sweep``."""
    if args.limit is not None and args.limit < 0:
        raise ScenarioError(f"--limit {args.limit}: need a number >= 0")
    settings = SweepSettings(workers=args.workers, dask=args.dask, table=args.table,
                             keep_rrd=args.keep_rrd, limit=args.limit,
                             retry_failed=args.retry_failed, progress=not args.quiet)
    if args.dry_run:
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
    result = resumable(lambda: run_study(args.study, settings), args)
    if result is None:
        return INTERRUPTED
    if not args.quiet:
        print(result.text())
    if result.not_run:
        print(f"testbench: {len(result.not_run)} point(s) could not be run; see the failure "
              f"column of {result.table} (--retry-failed runs them again)", file=sys.stderr)
        return 1
    return 0


def report_command(args: argparse.Namespace) -> int:
    """``testbench report``."""
    metrics = [m.strip() for m in args.metrics.split(",") if m.strip()] if args.metrics else None
    result = report(args.table, args.out, metrics)
    print(f"report: {result.markdown}")
    for figure in result.figures:
        print(f"figure: {figure}")
    return 0


INTERRUPTED = 130


def resumable(work: Callable[[], T], args: argparse.Namespace) -> T | None:
    """``work()`` with SIGTERM as Ctrl-C; interrupted: one line saying that the table keeps
    every finished run, and None (``--debug``: the KeyboardInterrupt itself)."""
    try:
        with sigterm_as_interrupt():
            return work()
    except KeyboardInterrupt:
        if getattr(args, "debug", False):
            raise
        print("testbench: interrupted; the table keeps every finished run: run the same "
              "command to continue", file=sys.stderr)
        return None


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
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
