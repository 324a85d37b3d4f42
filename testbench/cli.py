"""The ``testbench`` command. Errors are one line and an exit code; ``--debug`` shows tracebacks.

Exit codes: 0 success, 2 usage or scenario/model error (before the run), 1 failure during
the run, 3 a requirement violated (``testbench run``), 130 interrupted.

Every subcommand is one entry of ``SUBCOMMANDS`` (name, help, how to add its arguments,
the function that runs it); a subcommand's modules are imported only when it runs.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from testbench.core.errors import TestbenchError
from testbench.studies.falsify.cli import FALSIFY
from testbench.studies.reproduce.cli import SUBCOMMANDS as REPRODUCE
from testbench.studies.subcommand import Subcommand, one_line, register_all
from testbench.studies.sweep.cli import SUBCOMMANDS as SWEEP
from testbench.studies.tuning.cli import SUBCOMMANDS as TUNING


def add_run_arguments(run: argparse.ArgumentParser) -> None:
    run.add_argument("plant", nargs="?", help="built-in model name, .fmu or .ssp file, or your "
                     "own class as file.py:ClassName (default: the scenario's)")
    run.add_argument("--ctrl", help="controller name (see 'testbench list'), or your own as "
                     "file.py:ClassName or module:ClassName (default: the scenario's)")
    run.add_argument("--scenario", default="overtake", help="built-in scenario name or TOML file")
    run.add_argument("--out", help="recording path (default: a new file under runs/)")
    run.add_argument("--duration", type=float, help="simulated time in s (overrides the scenario)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario field, e.g. --set plant.v=25 --set mpc.N=20")
    run.add_argument("--map", action="append", default=[], metavar="SIGNAL=VARIABLE",
                     help="map a testbench signal to an FMU variable, e.g. --map delta=steer")
    run.add_argument("--ctrl-map", action="append", default=[], metavar="SIGNAL=VARIABLE",
                     help="controller FMU: the FMU variable of a signal, e.g. --ctrl-map y=meas")
    run.add_argument("--ctrl-period", type=float, metavar="S",
                     help="controller FMU: call period (default: its DefaultExperiment stepSize)")
    run.add_argument("--ctrl-param", action="append", default=[], metavar="NAME=VALUE",
                     help="controller FMU: set a parameter, e.g. --ctrl-param kc=0.2")
    run.add_argument("--latency", help="'zero' (default), 'measured' or a delay in seconds")
    run.add_argument("--interface", choices=["auto", "cs", "me"],
                     help="FMU interface: co-simulation, model exchange, or auto (default: CS if present)")
    run.add_argument("--view", action="store_true", help="also stream to a live Rerun viewer")
    run.add_argument("--no-record", action="store_true", help="write no recording")
    run.add_argument("--require", action="append", default=[], metavar="FORMULA",
                     help="an STL requirement, e.g. --require 'always (clearance > 0.5)' "
                     "(repeatable; replaces the scenario's [[requirements]]); exit 3 if violated")
    run.add_argument("--junit", metavar="FILE", help="write the requirements' verdicts as a "
                     "JUnit XML report")


def add_inspect_arguments(inspect: argparse.ArgumentParser) -> None:
    inspect.add_argument("fmu")


def add_fmu_build_arguments(build: argparse.ArgumentParser) -> None:
    build.add_argument("model", nargs="?", default="kinematic-bicycle")
    build.add_argument("--fmi", choices=["2", "3"], action="append",
                       help="FMI version (repeatable; default: 3)")
    build.add_argument("--out", help="directory for the .fmu (default: the current directory; "
                                     "a source .fmu is completed in place)")


def add_view_arguments(view: argparse.ArgumentParser) -> None:
    view.add_argument("recording")


SUBCOMMANDS: tuple[Subcommand, ...] = (
    Subcommand("run", "one closed-loop run -> .rrd recording + summary", add_run_arguments,
               "testbench.commands.run:run_command"),
    Subcommand("list", "built-in models, controllers and scenarios",
               runs="testbench.commands.listing:list_command"),
    Subcommand("inspect", "what an FMU offers: version, interfaces, variables",
               add_inspect_arguments, "testbench.commands.fmu:inspect_command"),
    Subcommand("fmu", "FMU tools", children=(
        Subcommand("build", "compile a built-in model into a binary .fmu", add_fmu_build_arguments,
                   "testbench.commands.fmu:build_command"),
    )),
    Subcommand("view", "open a recording in the Rerun viewer", add_view_arguments,
               "testbench.commands.view:view_command"),
    *TUNING,
    *REPRODUCE,
    *SWEEP,
    FALSIFY,
)
"""Every subcommand, in the order ``testbench --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="testbench",
        description="FMU co-simulation testbench for vehicle controllers, recorded to Rerun.",
    )
    parser.add_argument("--debug", action="store_true", help="show Python tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    register_all(sub, SUBCOMMANDS)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except TestbenchError as error:
        if args.debug:
            raise
        print(f"testbench: error: {one_line(error)}", file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt as error:
        if args.debug:
            raise
        result = getattr(error, "result", None)
        if result is not None and result.recording is not None:
            print(result.summary.table())
            print(f"recording: {result.recording}")
            print(f"summary:   {result.summary_path}")
        print("testbench: interrupted; the recording and summary so far are kept", file=sys.stderr)
        return 130
    except Exception as error:  # noqa: BLE001 - a bug of ours: still one line, not a traceback
        if args.debug:
            raise
        print(f"testbench: internal error: {type(error).__name__}: {one_line(error)} (a bug "
              f"in testbench: run again with --debug for the traceback and report it)",
              file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
