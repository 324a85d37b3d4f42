"""The ``tune`` subcommand: its arguments, and where it runs (``command.py``)."""

from __future__ import annotations

import argparse
from typing import Any

from testbench.studies.subcommand import Subcommand, register_all


def add_arguments(tune: argparse.ArgumentParser) -> None:
    tune.add_argument("what", choices=["pid"], help="what to tune (pid)")
    tune.add_argument("--scenario", default="lane-change",
                      help="scenario giving v, l, the sample time, the step and the limit")
    tune.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                      help="override a scenario field, e.g. --set plant.v=25")
    tune.add_argument("--pm", type=float, default=60.0, help="target phase margin, degrees (60)")
    tune.add_argument("--wc", type=float, help="crossover in rad/s (default: ITAE search)")
    tune.add_argument("--integral-ratio", type=float, default=0.001,
                      help="Ki = ratio * w_c * Kc (0.001, the paper's proportion)")
    tune.add_argument("--duration", type=float, default=10.0,
                      help="length of the step responses, s (10)")
    tune.add_argument("--out", help="directory for pid-tuning.png/.csv and the runs' .rrd files")


SUBCOMMANDS = (
    Subcommand("tune", "tune a controller with python-control (PID)", add_arguments,
               "testbench.studies.tuning.command:tune_command"),
)


def register(subparsers: Any) -> None:
    """Add ``testbench tune pid`` to an argparse ``add_subparsers()`` object."""
    register_all(subparsers, SUBCOMMANDS)
