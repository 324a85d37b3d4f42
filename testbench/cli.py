"""The ``testbench`` command. Errors are one line and an exit code; ``--debug`` shows tracebacks.

Exit codes: 0 success, 2 usage or scenario/model error (before the run), 1 failure during
the run (or a viewer that cannot start), 3 a requirement violated (``testbench run``),
130 interrupted, 141 output pipe closed (as a Unix tool killed by SIGPIPE:
``testbench list | head -1``).

Every subcommand is one entry of a table (name, help, how to add its arguments, the function
that runs it; ``subcommands()``): the command's own in ``COMMANDS``, the studies' in their
``cli`` modules, imported only when their parsers are built; a subcommand's modules are
imported only when it runs.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
import typing
from collections.abc import Sequence

from testbench.core.errors import TestbenchError
from testbench.studies.subcommand import Subcommand, one_line, register_all


def add_run_arguments(run: argparse.ArgumentParser) -> None:
    run.add_argument("plant", nargs="?", metavar="PLANT",
                     help="built-in model name, .fmu file, .ssp system, or your own class as "
                     "file.py:ClassName (default: the scenario's plant.model)")
    run.add_argument("--ctrl", help="controller name (see 'testbench list'), or your own as "
                     "file.py:ClassName or module:ClassName (default: the scenario's)")
    run.add_argument("--scenario", default="overtake",
                     help="built-in scenario name or TOML file (default: overtake)")
    run.add_argument("--out", metavar="PATH.rrd", help="recording path, ending in .rrd; missing "
                     "folders are made (default: a new file under runs/)")
    run.add_argument("--duration", type=float, metavar="S",
                     help="simulated time in s (overrides the scenario)")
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
    run.add_argument("--view", action="store_true", help="also stream to a live Rerun viewer "
                     "(without a display: one line, and the run goes on without it)")
    run.add_argument("--no-record", action="store_true", help="write no recording")
    run.add_argument("--require", action="append", default=[], metavar="FORMULA",
                     help="an STL requirement, e.g. --require 'always (clearance > 0.5)' "
                     "(repeatable; replaces the scenario's [[requirements]]); exit 3 if violated")
    run.add_argument("--junit", metavar="FILE", help="write the requirements' verdicts as a "
                     "JUnit XML report")


def add_inspect_arguments(inspect: argparse.ArgumentParser) -> None:
    inspect.add_argument("fmu", metavar="FMU", help="path of an .fmu file")


def add_fmu_build_arguments(build: argparse.ArgumentParser) -> None:
    build.add_argument("model", nargs="?", default="kinematic-bicycle", metavar="MODEL",
                       help="built-in model name ('testbench list') or a source .fmu to "
                       "complete with binaries (default: kinematic-bicycle)")
    build.add_argument("--fmi", choices=["2", "3"], action="append",
                       help="FMI version (repeatable; default: 3)")
    build.add_argument("--out", help="directory for the .fmu (default: the current directory; "
                                     "a source .fmu is completed in place)")


def add_view_arguments(view: argparse.ArgumentParser) -> None:
    view.add_argument("recording", metavar="RECORDING",
                      help="a .rrd file written by 'testbench run'")
    view.add_argument("--web", action="store_true",
                      help="serve Rerun's web viewer with the recording and print its URL "
                      "(no display needed; Ctrl-C stops it)")
    view.add_argument("--web-port", type=int, default=0, metavar="PORT",
                      help="--web: port of the viewer's page (default: a free one)")
    view.add_argument("--grpc-port", type=int, default=0, metavar="PORT",
                      help="--web: port the page loads the recording from (default: a free one)")


COMMANDS: tuple[Subcommand, ...] = (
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
)
"""The command's own subcommands, in the order ``testbench --help`` lists them."""


def subcommands() -> tuple[Subcommand, ...]:
    """Every subcommand, in the order ``testbench --help`` lists them: ``COMMANDS``, then
    the studies' (their parsers' modules imported now)."""
    from testbench.studies.falsify.cli import FALSIFY
    from testbench.studies.reproduce.cli import SUBCOMMANDS as REPRODUCE
    from testbench.studies.sweep.cli import SUBCOMMANDS as SWEEP
    from testbench.studies.tuning.cli import SUBCOMMANDS as TUNING

    return (*COMMANDS, *TUNING, *REPRODUCE, *SWEEP, FALSIFY)


class _Parser(argparse.ArgumentParser):
    """A usage error is one line naming the subcommand and where its help is, not the whole
    usage block (subcommands' parsers are made of the same class)."""

    def error(self, message: str) -> typing.NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


class _Version(argparse.Action):
    """``--version``: the installed package's version, looked up only when asked."""

    def __init__(self, option_strings: Sequence[str], dest: str, **kwargs: typing.Any) -> None:
        super().__init__(option_strings, dest, nargs=0, help="print the version and exit")

    def __call__(self, parser: argparse.ArgumentParser, *_: typing.Any) -> None:
        from importlib.metadata import PackageNotFoundError, version

        try:
            text = version("testbench")
        except PackageNotFoundError:  # run from a source tree that was never installed
            text = "unknown (not installed: pip install -e .)"
        print(f"testbench {text}")
        parser.exit(0)


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The command's parser; with ``only`` (one of ``COMMANDS``) that subcommand alone, which
    parses its command lines as the whole parser does, for a fraction of the cost."""
    parser = _Parser(
        prog="testbench",
        description="FMU co-simulation testbench for vehicle controllers, recorded to Rerun.",
    )
    parser.add_argument("--version", action=_Version)
    parser.add_argument("--debug", action="store_true",
                        help="show Python tracebacks on errors (the exit code stays the same)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    chosen = [s for s in COMMANDS if s.name == only]
    register_all(sub, tuple(chosen) if chosen else subcommands())
    return parser


def _named(argv: Sequence[str]) -> str | None:
    """The subcommand of ``COMMANDS`` a command line starts with, or None (options first, a
    study, or no such name: then the whole parser reads it, for its help and its choices)."""
    first = argv[0] if argv else None
    return first if any(s.name == first for s in COMMANDS) else None


def main(argv: Sequence[str] | None = None) -> int:
    """The ``testbench`` command; ``argv`` None: this process's own command line (``python
    -m testbench`` and the installed script), whose start is kept out of the garbage
    collector (``_pause_collector``)."""
    line = sys.argv[1:] if argv is None else list(argv)
    paused = _pause_collector(whole_process=argv is None)
    args = build_parser(_named(line)).parse_args(line)
    try:
        subcommand = args.func.load()
        _keep_start(paused)
        code = subcommand(args)
        sys.stdout.flush()  # a closed pipe shows here, not as an error at interpreter exit
        return code
    except BrokenPipeError:
        return _pipe_closed()
    except TestbenchError as error:
        _traceback_if(args.debug)
        print(f"testbench: error: {one_line(error)}", file=sys.stderr)
        return error.exit_code
    except KeyboardInterrupt as error:
        _traceback_if(args.debug)
        result = getattr(error, "result", None)
        if result is not None and result.recording is not None:
            print(result.summary.table())
            print(f"recording: {result.recording}")
            print(f"summary:   {result.summary_path}")
        print("testbench: interrupted; the recording and summary so far are kept", file=sys.stderr)
        return 130
    except Exception as error:  # noqa: BLE001 - a bug of ours: still one line, not a traceback
        _traceback_if(args.debug)
        print(f"testbench: internal error: {type(error).__name__}: {one_line(error)} (a bug "
              f"in testbench: run again with --debug for the traceback and report it)",
              file=sys.stderr)
        return 1


def _pause_collector(whole_process: bool) -> bool:
    """No collection while a whole process's start imports: it makes ~10^5 objects that live
    until exit, and collecting them finds nothing. True if paused (``_keep_start`` resumes);
    a call from Python (tests, scripts) keeps its collector as it is. Should the start fail,
    the collector stays off for the few lines left before the process ends."""
    if not whole_process or not gc.isenabled():
        return False
    gc.disable()
    return True


def _keep_start(paused: bool) -> None:
    """After the start: what it imported is frozen out of the collector (``gc.freeze``), so
    neither the run's collections nor the interpreter's last one at exit walk it again
    (40-60 ms of CPU of a plain run, most of it at exit), and the collector resumes."""
    if paused:
        gc.freeze()
        gc.enable()


def _traceback_if(debug: bool) -> None:
    """``--debug``: the traceback on stderr, above the one-line error and the same exit code."""
    if debug:
        import traceback  # only for --debug

        traceback.print_exc()


PIPE_CLOSED = 141
"""Exit code when the reader of stdout went away: 128 + SIGPIPE, as ``seq 9 | head -1``."""


def _pipe_closed() -> int:
    """The reader of stdout is gone (``| head -1``): stop quietly, as Unix tools do. What is
    still buffered goes to /dev/null, so Python's own flush at exit does not fail again."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)
    return PIPE_CLOSED


if __name__ == "__main__":
    sys.exit(main())
