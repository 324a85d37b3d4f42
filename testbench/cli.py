"""The ``testbench`` command. Errors are one line and an exit code; ``--debug`` shows tracebacks.

Exit codes: 0 success, 2 usage or scenario/model error (before the run), 1 failure during
the run, 130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from testbench.core.errors import ScenarioError, TestbenchError


def _pairs(items: Sequence[str], option: str) -> dict[str, str]:
    result = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ScenarioError(f"{option} {item!r}: write it as signal=variable, e.g. {option} delta=steer")
        result[key.strip()] = value.strip()
    return result


def _cmd_run(args: argparse.Namespace) -> int:
    from testbench.assembly.runner import run

    overrides = list(args.set)
    if args.interface:
        overrides.append(f'plant.interface="{args.interface}"')
    result = run(
        args.plant, args.ctrl, args.scenario, duration=args.duration, overrides=overrides,
        mapping=_pairs(args.map, "--map"), latency=args.latency,
        out=args.out, record=not args.no_record, view=args.view,
    )
    print(result.summary.table())
    if result.recording is not None:
        print(f"recording: {result.recording}")
        print(f"summary:   {result.summary_path}")
    if result.failure:
        print(f"testbench: run failed: {_one_line(result.failure)}", file=sys.stderr)
        return 1
    return 0


def _cmd_list(args: argparse.Namespace) -> int:
    from models import BUILTIN_MODELS
    from testbench.assembly.registry import CONTROLLERS
    from testbench.config.scenario import SCENARIO_DIR, builtin_scenarios, load_scenario

    print("models:")
    for name, spec in BUILTIN_MODELS.items():
        print(f"  {name:<20} {spec.description}")
    print("controllers:")
    for name, text in CONTROLLERS.items():
        print(f"  {name:<20} {text}")
    print(f"scenarios ({SCENARIO_DIR}):")
    for name in builtin_scenarios():
        print(f"  {name:<20} {load_scenario(name).description}")
    return 0


def _cmd_inspect(args: argparse.Namespace) -> int:
    from testbench.fmi.description import describe_fmu

    print(describe_fmu(args.fmu))
    return 0


def _cmd_fmu_build(args: argparse.Namespace) -> int:
    from pathlib import Path

    from testbench.fmi.build import build_fmu

    # No --out: a built-in model goes to the current directory, a source .fmu is completed
    # in place (so the advice "build one with `testbench fmu build PATH`" makes PATH runnable).
    out_dir = Path(args.out) if args.out is not None else None
    for version in args.fmi:
        print(build_fmu(args.model, int(version), out_dir))
    return 0


def _cmd_view(args: argparse.Namespace) -> int:
    from testbench.recording import open_viewer

    open_viewer(args.recording)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="testbench",
        description="FMU co-simulation testbench for vehicle controllers, recorded to Rerun.",
    )
    parser.add_argument("--debug", action="store_true", help="show Python tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="one closed-loop run -> .rrd recording + summary")
    run.add_argument("plant", nargs="?", help="built-in model name or .fmu file (default: the scenario's)")
    run.add_argument("--ctrl", help="controller name (see 'testbench list'; default: the scenario's)")
    run.add_argument("--scenario", default="overtake", help="built-in scenario name or TOML file")
    run.add_argument("--out", help="recording path (default: a new file under runs/)")
    run.add_argument("--duration", type=float, help="simulated time in s (overrides the scenario)")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                     help="override a scenario field, e.g. --set plant.v=25 --set mpc.N=20")
    run.add_argument("--map", action="append", default=[], metavar="SIGNAL=VARIABLE",
                     help="map a testbench signal to an FMU variable, e.g. --map delta=steer")
    run.add_argument("--latency", help="'zero' (default), 'measured' or a delay in seconds")
    run.add_argument("--interface", choices=["auto", "cs", "me"],
                     help="FMU interface: co-simulation, model exchange, or auto (default: CS if present)")
    run.add_argument("--view", action="store_true", help="also stream to a live Rerun viewer")
    run.add_argument("--no-record", action="store_true", help="write no recording")
    run.set_defaults(func=_cmd_run)

    lst = sub.add_parser("list", help="built-in models, controllers and scenarios")
    lst.set_defaults(func=_cmd_list)

    inspect = sub.add_parser("inspect", help="what an FMU offers: version, interfaces, variables")
    inspect.add_argument("fmu")
    inspect.set_defaults(func=_cmd_inspect)

    fmu = sub.add_parser("fmu", help="FMU tools")
    fmu_sub = fmu.add_subparsers(dest="fmu_command", required=True, metavar="COMMAND")
    build = fmu_sub.add_parser("build", help="compile a built-in model into a binary .fmu")
    build.add_argument("model", nargs="?", default="kinematic-bicycle")
    build.add_argument("--fmi", choices=["2", "3"], action="append",
                       help="FMI version (repeatable; default: 3)")
    build.add_argument("--out", help="directory for the .fmu (default: the current directory; "
                                     "a source .fmu is completed in place)")
    build.set_defaults(func=_cmd_fmu_build)

    view = sub.add_parser("view", help="open a recording in the Rerun viewer")
    view.add_argument("recording")
    view.set_defaults(func=_cmd_view)

    from testbench.studies import reproduce, sweep, tuning

    tuning.register(sub)
    reproduce.register(sub)
    sweep.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "fmi", None) is None and args.command == "fmu":
        args.fmi = ["3"]
    try:
        return args.func(args)
    except TestbenchError as error:
        if args.debug:
            raise
        print(f"testbench: error: {_one_line(error)}", file=sys.stderr)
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
        print(f"testbench: internal error: {type(error).__name__}: {_one_line(error)} (a bug "
              f"in testbench: run again with --debug for the traceback and report it)",
              file=sys.stderr)
        return 1


def _one_line(error: BaseException | str) -> str:
    """A message on one line (an FMU's log text may bring its own line breaks)."""
    return " ".join(part.strip() for part in str(error).splitlines() if part.strip())


if __name__ == "__main__":
    sys.exit(main())
