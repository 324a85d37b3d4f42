"""Sweeps: many closed-loop runs over a grid or a random sample of scenario fields.

``testbench sweep STUDY.toml`` runs a study (format in ``testbench.studies.sweep.study``) on local
processes or a Dask cluster into a Parquet table, one row per run, resumable;
``testbench report TABLE`` draws its plots and a markdown summary. The Python API:

    from testbench.studies.sweep import SweepSettings, run_study, report
    result = run_study("study.toml", SweepSettings(workers=2))
    report(result.table)

Importing this package is light (no pyarrow, Dask or matplotlib until they are used), so
the command line can register its subcommands cheaply.
"""

from __future__ import annotations

import importlib
from typing import Any

from testbench.studies.sweep.cli import register

__all__ = ["Point", "Study", "SweepResult", "SweepSettings", "load_study", "make_executor",
           "plan_study", "read_table", "register", "report", "run_point", "run_study"]

_LAZY = {
    "Point": "study", "Study": "study", "load_study": "study",
    "SweepResult": "engine", "SweepSettings": "engine", "plan_study": "engine",
    "run_study": "engine", "make_executor": "executors", "read_table": "table",
    "report": "reporting", "run_point": "worker",
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f"testbench.studies.sweep.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'testbench.studies.sweep' has no attribute {name!r}")
