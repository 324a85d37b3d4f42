"""``testbench falsify``: search a study's ranges for the run that violates its requirement.

Exit codes: 3 when a run violated the requirement (the requirement is falsified, as
``testbench run`` exits 3 on a violation), 0 when no run did, 2 for a bad study or option,
130 when interrupted (the table keeps every finished run: the same command continues).
"""

from __future__ import annotations

import argparse

from testbench.core.errors import ScenarioError
from testbench.studies.falsify.engine import FalsifyOptions, falsify
from testbench.studies.falsify.study import load_falsify_study
from testbench.studies.sweep.commands import INTERRUPTED, resumable

FALSIFIED = 3


def falsify_command(args: argparse.Namespace) -> int:
    options = {key: value for key, value in (
        ("budget", args.budget), ("seed", args.seed), ("baseline", args.baseline),
        ("stop_at_violation", True if args.stop_at_violation else None)) if value is not None}
    for name in ("budget", "seed"):
        if options.get(name) is not None and options[name] < (1 if name == "budget" else 0):
            raise ScenarioError(f"--{name} {options[name]}: need a whole number >= "
                                f"{1 if name == 'budget' else 0}")
    study = load_falsify_study(args.study, options)
    options = FalsifyOptions(workers=args.workers, dask=args.dask, out=args.out,
                             progress=not args.quiet)
    result = resumable(lambda: falsify(study, options), args)
    if result is None:
        return INTERRUPTED
    if not args.quiet:
        print(result.text())
    return FALSIFIED if result.falsified else 0
