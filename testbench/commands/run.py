"""``testbench run``: one closed-loop run, its summary printed."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from testbench.assembly.runner import run
from testbench.commands.display import missing_display
from testbench.core.errors import ScenarioError
from testbench.studies.subcommand import one_line


def mapping_pairs(items: Sequence[str], option: str) -> dict[str, str]:
    """``--map signal=variable`` items as a dict; a name given twice is refused."""
    result = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip() or not value.strip():
            raise ScenarioError(f"{option} {item!r}: write it as signal=variable, e.g. {option} delta=steer")
        key, value = key.strip(), value.strip()
        if key in result:
            raise ScenarioError(f"{option} {key}={value}: {key!r} is already mapped ({option} "
                                f"{key}={result[key]}); give each signal or role once")
        result[key] = value
    return result


def controller_options(args: argparse.Namespace) -> dict:
    """``--ctrl-map``, ``--ctrl-period`` and ``--ctrl-param`` as keyword arguments of ``run``;
    a signal or parameter given twice is refused."""
    found: dict[str, dict] = {"--ctrl-map": {}, "--ctrl-param": {}}
    for option, items in (("--ctrl-map", args.ctrl_map), ("--ctrl-param", args.ctrl_param)):
        for item in items:
            pair = mapping_pairs([item], option)
            key, value = next(iter(pair.items()))
            if key in found[option]:
                raise ScenarioError(f"{option} {key}= is given twice ({key}="
                                    f"{found[option][key]}, {key}={value}): give it once")
            found[option][key] = value
    parameters = {}
    for key, value in found["--ctrl-param"].items():
        try:
            parameters[key] = float(value)
        except ValueError:
            raise ScenarioError(f"--ctrl-param {key}={value}: the value must be a number, "
                                f"e.g. --ctrl-param {key}=0.1") from None
    return {"controller_map": found["--ctrl-map"], "controller_period": args.ctrl_period,
            "controller_parameters": parameters}


REQUIREMENT_VIOLATED = 3
"""Exit code of a run that completed but violated a requirement (1: the run failed)."""


def checked_out(out: str | None) -> tuple[str | None, Path | None]:
    """``--out`` if it names a .rrd file, and the first of its folders that does not exist
    yet (the run makes it; the paths below the summary say so), or None."""
    if out is None:
        return None, None
    path = Path(out)
    if path.suffix.lower() != ".rrd":
        raise ScenarioError(f"--out {out}: a recording is a .rrd file (Rerun's format): "
                            f"use e.g. --out {path.with_suffix('.rrd')}")
    missing = None
    for folder in path.parents:
        if folder.exists():
            break
        missing = folder
    return out, missing


def run_command(args: argparse.Namespace) -> int:
    overrides = list(args.set)
    if args.interface:
        overrides.append(f'plant.interface="{args.interface}"')
    if args.out is not None and args.no_record:
        raise ScenarioError(f"--out {args.out} with --no-record: nothing would be written there; "
                            f"drop one of them")
    out, new_folder = checked_out(args.out)
    view = args.view
    if view and (reason := missing_display()) is not None:
        later = ("with --no-record nothing is kept to view" if args.no_record else "view "
                 "its recording in a browser afterwards: `testbench view RUN.rrd --web`")
        print(f"testbench: {reason} for the live viewer: the run goes on without it; {later}",
              file=sys.stderr)
        view = False
    requirements = None
    if args.require:
        from testbench.requirements import from_command_line

        requirements = from_command_line(args.require)
    started = time.perf_counter()
    result = run(
        args.plant, args.ctrl, args.scenario, duration=args.duration, overrides=overrides,
        mapping=mapping_pairs(args.map, "--map"), latency=args.latency,
        out=out, record=not args.no_record, view=view, requirements=requirements,
        **controller_options(args),
    )
    print(result.summary.table())
    if result.recording is not None:
        made = f" (made the folder {new_folder})" if new_folder is not None else ""
        print(f"recording: {result.recording}{made}")
        print(f"summary:   {result.summary_path}")
    if args.junit:
        from testbench.requirements.junit import SuiteRun, write_junit

        suite = f"{result.scenario.name}/{result.summary.controller}"
        report = SuiteRun(suite, result.verdicts, result.failure, time.perf_counter() - started)
        print(f"junit:     {write_junit(args.junit, [report])}")
    if result.failure:
        print(f"testbench: run failed: {one_line(result.failure)}", file=sys.stderr)
        return 1
    violated = [v.name for v in result.verdicts if not v.holds]
    if violated:
        print(f"testbench: requirement violated: {', '.join(violated)}", file=sys.stderr)
        return REQUIREMENT_VIOLATED
    return 0
