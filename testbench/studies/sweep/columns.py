"""The columns of a sweep's result table, and how a swept value is written into one.

The study (which keys may be swept), the worker (which fills a row) and the table (which
stores it) all read these definitions, so they live apart from each of them.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from typing import Any

STATUS_COLUMNS: dict[str, str] = {
    "point_id": "string",
    "completed": "bool",
    "failure": "string",
    "failure_kind": "string",
}
"""``failure_kind``: None, 'run' (failed during the run; the metrics are of the partial
run), 'setup' (a scenario or model error before it started) or 'crash' (any other
exception, or the worker process died)."""

METRIC_COLUMNS: dict[str, str] = {
    "collision": "bool",
    "left_road": "bool",
    "left_road_time": "float",
    "lost_control": "bool",
    "lost_control_time": "float",
    "min_clearance": "float",
    "time_in_left_lane": "float",
    "max_lateral_acceleration": "float",
    "max_abs_delta": "float",
    "max_slack": "float",
    "lane_change_time": "float",
    "overshoot": "float",
    "controller_median_ms": "float",
    "controller_max_ms": "float",
    "deadline_overruns": "int",
    "failed_solves": "int",
    "fallbacks": "int",
    "controller_errors": "int",
    "controller_calls": "int",
    "max_abs_theta": "float",
    "final_y": "float",
    "simulated_time": "float",
    "requirements_violated": "int",
}
"""Per-run metrics (testbench.assembly.metrics.Summary), in the order the report lists them.
``collision`` is null without a lead car; ``left_road`` / ``lost_control`` (and their first
times, null when they did not happen) are null for a plant that is no vehicle.
``requirements_violated``: how many of the run's requirements it violated (0 without any);
each requirement's robustness has a column of its own, ``robustness.<name>``."""

ROBUSTNESS_PREFIX = "robustness."
"""Columns ``robustness.<requirement name>`` (float): added to a table as the rows bring them
(the requirements are the scenario's, so a study's points may have different ones)."""


def is_robustness_column(name: str) -> bool:
    return name.startswith(ROBUSTNESS_PREFIX)

INFO_COLUMNS: dict[str, str] = {
    "lateral_acceleration_source": "string",
    "scenario": "string",
    "overrides": "list<string>",
    "recording": "string",
    "elapsed_s": "float",
    "worker": "string",
    "finished_at": "timestamp",
}

RESULT_COLUMNS: dict[str, str] = {**STATUS_COLUMNS, **METRIC_COLUMNS, **INFO_COLUMNS}
"""Every column that is not a parameter, in table order (the parameters come after
``point_id``)."""

TIMING_COLUMNS: tuple[str, ...] = ("controller_median_ms", "controller_max_ms",
                                   "deadline_overruns", "elapsed_s", "worker", "finished_at")
"""Columns that depend on wall time or on the worker: the rest of a row is the same
wherever and however often the point runs (with latency = "zero")."""



def toml_value(value: Any) -> str:
    """A value as TOML text, the way ``--set`` reads it back (``parse_value``)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)  # the shortest text that reads back as the same double
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON's escapes are TOML's
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}"
                               for k, v in value.items()) + "}"
    return str(value)


def column_type(values: Sequence[Any]) -> str:
    """The table column type that holds all of ``values``: bool, int, float or string."""
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if any(isinstance(v, bool) for v in values):
        return "string"
    if all(isinstance(v, int) for v in values):
        return "int"
    if all(isinstance(v, (int, float)) for v in values):
        return "float"
    return "string"


def column_value(value: Any, kind: str) -> Any:
    """``value`` as its column holds it (a list or a table as its TOML text)."""
    if kind == "float":
        return float(value)
    if kind == "string" and not isinstance(value, str):
        return toml_value(value)
    return value
