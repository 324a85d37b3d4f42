"""``testbench inspect`` and ``testbench fmu build``: the FMU tools."""

from __future__ import annotations

import argparse
from pathlib import Path

from testbench.fmi.build import build_fmu
from testbench.fmi.description import describe_fmu


def inspect_command(args: argparse.Namespace) -> int:
    print(describe_fmu(args.fmu))
    return 0


def build_command(args: argparse.Namespace) -> int:
    # No --out: a built-in model goes to the current directory, a source .fmu is completed
    # in place (so the advice "build one with `testbench fmu build PATH`" makes PATH runnable).
    out_dir = Path(args.out) if args.out is not None else None
    for version in args.fmi or ["3"]:  # default: FMI 3
        print(build_fmu(args.model, int(version), out_dir))
    return 0
