"""The ``reproduce`` subcommand: its arguments, and where it runs (``reproduction.py``)."""

from __future__ import annotations

import argparse
import os
from typing import Any

from testbench.studies.reproduce.targets import TARGETS
from testbench.studies.subcommand import Subcommand, register_all


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("target", choices=[*TARGETS, "all"], help="what to reproduce")
    p.add_argument("--out", required=True, help="directory for the PNGs, CSVs, runs/ and report.md")
    p.add_argument("--reduced", action="store_true",
                   help="the short CI form: fewer points, one timing run")
    p.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                   help="parallel run processes (default: 2, or 1 on a one-core machine)")
    p.add_argument("--repeats", type=int, help="timed runs per formulation for Table II "
                                                "(default 10, reduced 3)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")


SUBCOMMANDS = (
    Subcommand("reproduce", "the paper's Figs. 8-10 and Table II, claim by claim", add_arguments,
               "testbench.studies.reproduce.reproduction:reproduce_command"),
)


def register(subparsers: Any) -> None:
    """Add ``testbench reproduce {fig8,fig9,fig10,table2,all}`` to an ``add_subparsers()``."""
    register_all(subparsers, SUBCOMMANDS)
