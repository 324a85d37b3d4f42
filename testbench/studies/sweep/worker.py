"""One point of a sweep, run in whatever process: ``run_point(point) -> row``.

A row is a plain dict (parameters, metrics, bookkeeping) so it pickles cheaply back to the
parent, from a local process or a Dask worker alike. Nothing a run does becomes an
exception of the sweep: a run that fails midway is a row with ``completed = False`` and
the partial run's metrics; an error before the run, or any other exception, is a row with
the failure text and no metrics.
"""

from __future__ import annotations

import datetime
import math
import os
import socket
import time
from collections.abc import Callable
from typing import Any

from testbench.assembly.metrics import failed_solves, max_slack
from testbench.assembly.runner import run
from testbench.core.errors import TestbenchError
from testbench.studies.sweep.columns import ROBUSTNESS_PREFIX
from testbench.studies.sweep.study import Point

def run_point(point: Point,
              measure: Callable[[Any], dict[str, Any]] | None = None) -> dict[str, Any]:
    """Run one point and return its row; a module-level function, so workers can pickle it.

    ``measure(result)`` adds columns of its own to the row (picklable too: a falsification
    gives the robustness of its requirement this way, ``functools.partial(run_point,
    measure=...)``)."""
    start = time.perf_counter()
    row: dict[str, Any] = {}
    try:
        result = run(None, point.controller, point.scenario, overrides=list(point.overrides),
                     out=point.out, record=point.out is not None)
        row.update(metrics_row(result))
        if measure is not None:
            row.update(measure(result))
        if result.failure is not None:
            row.update(failure=result.failure, failure_kind="run")
        if result.recording is not None:
            row["recording"] = str(result.recording)
    except TestbenchError as error:  # raised before the run started: a setup error
        row.update(completed=False, failure=str(error),
                   failure_kind="setup" if error.exit_code == 2 else "run")
    except Exception as error:  # noqa: BLE001 - any exception becomes a failed row, not a crash
        row.update(completed=False, failure=f"{type(error).__name__}: {error}",
                   failure_kind="crash")
    row.update(base_row(point))
    row["elapsed_s"] = time.perf_counter() - start
    return row


def failed_row(point: Point, error: BaseException) -> dict[str, Any]:
    """The row of a point whose worker did not return one (the process died, say)."""
    row = base_row(point)
    row.update(completed=False, failure=f"{type(error).__name__}: {error}".strip(": "),
               failure_kind="crash")
    return row


def base_row(point: Point) -> dict[str, Any]:
    """Identity, parameters and where and when the row was made."""
    return {
        "point_id": point.point_id,
        **point.params,
        "scenario": point.scenario,
        "overrides": list(point.overrides),
        "worker": f"{socket.gethostname()}:{os.getpid()}",
        "finished_at": datetime.datetime.now(datetime.UTC),
    }


def metrics_row(result: Any) -> dict[str, Any]:
    """The metric columns of a ``RunResult``: its summary and its controller's diagnostics."""
    s = result.summary
    block = list(result.blocks.values())[-1] if result.blocks else None  # the controller
    timing = s.controller_timing
    slack = s.max_slack
    if slack is None and block is not None:
        slack = max_slack(block.scalars)
    return {
        "completed": s.completed,
        "failure": s.failure,
        "collision": s.collision,
        "left_road": s.left_road,
        "left_road_time": _number(s.left_road_time),
        "lost_control": s.lost_control,
        "lost_control_time": _number(s.lost_control_time),
        "min_clearance": _number(s.min_clearance),
        "time_in_left_lane": s.time_in_left_lane,
        "max_lateral_acceleration": _number(s.max_lateral_acceleration),
        "lateral_acceleration_source": s.lateral_acceleration_source or None,
        "max_abs_delta": _number(s.max_abs_delta),
        "max_slack": _number(slack),
        "lane_change_time": _number(s.lane_change_time),
        "overshoot": _number(s.overshoot),
        "controller_median_ms": timing.median_ms if timing else None,
        "controller_max_ms": timing.max_ms if timing else None,
        "deadline_overruns": timing.overruns if timing else 0,
        "failed_solves": failed_solves(block.statuses) if block is not None else s.failed_solves,
        "fallbacks": s.fallbacks,
        "controller_errors": s.controller_errors,
        "controller_calls": timing.calls if timing else 0,
        "max_abs_theta": _number(s.max_abs_theta),
        "final_y": _number(s.final_y),
        "simulated_time": s.simulated_time,
        "requirements_violated": sum(not v.holds for v in result.verdicts),
        **{ROBUSTNESS_PREFIX + v.name: _number(v.robustness) for v in result.verdicts},
    }


def warm_up() -> None:
    """Import what every run needs, once per worker, before the first point arrives.

    The run's own modules came with this one; the MPC's solver (daqp) loads only
    when an MPC is built, so it is imported here rather than by the first MPC point.
    """
    import controllers.mpc.ocp  # noqa: F401 - the QP solver (daqp) and the MPC blocks


def _number(value: float | None) -> float | None:
    """NaN and None both as None: a missing value, null in the table."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    return float(value)
