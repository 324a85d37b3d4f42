"""Table II with general-purpose solvers: the thesis' tool chain, as near as CasADi gets.

The thesis built each call's problem in YALMIP and handed it to bnb (mixed integer), fmincon
(elliptical) or a QP solver. Our default family (DAQP) condenses the QP once, hot-starts it,
solves the ellipse as sequential QPs and reduces the MIQP exactly to one QP: its orderings
come from that design. This family runs the same overtake with ``mpc.solver`` = ipopt (the
QPs and the elliptical NLP) or bonmin (the big-M MIQP with real binaries, branch and
bound) and ``mpc.rebuild = true`` (formulated and handed to the solver anew at every call,
as YALMIP does), so the two families show which of Table II's orderings depend on the tools.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from testbench.studies.reproduce.studies import (FORMULATIONS, PAPER_TABLE_II, TABLE_II_LABELS,
                                                 ReproduceSettings, TimingRow, overtake)
from testbench.studies.reproduce.sweep import RunData, RunSpec

TOOL_SOLVER = {"mpc-mixed-integer": "bonmin", "mpc-elliptical": "ipopt", "mpc-straight": "ipopt",
               "mpc-sloped": "ipopt"}
"""The CasADi solver of each formulation (the nearest to the thesis' bnb / fmincon / QP)."""

PAPER_CALLS = 40
"""Calls of the 12 s overtake at T = 0.3 s: Table II's times are over these."""


def tools_specs(settings: ReproduceSettings) -> dict[str, RunSpec]:
    """One run per formulation with its CasADi solver, rebuilt at every call."""
    if settings.tools_duration is None:
        return {}
    return {c: overtake(c, settings.tools_duration,
                        extra=(f"mpc.solver={TOOL_SOLVER[c]!r}", "mpc.rebuild=true"),
                        tag=f"-{TOOL_SOLVER[c]}-rebuild")
            for c in FORMULATIONS}


def tools_rows(specs: dict[str, RunSpec], runs: dict[str, RunData]) -> list[TimingRow]:
    """Table II rows of the CasADi family. ``ours`` is the time of the 40 calls of the 12 s
    overtake: measured when the run is that long, else the median call x 40 (the first call
    also loads the solver's plug-in, so a short run's mean would overstate it)."""
    rows = []
    for controller, spec in specs.items():
        run = runs[spec.key]
        walls = np.asarray(run.wall_times, dtype=float)
        calls = len(walls)
        total = float(walls.sum()) if calls >= PAPER_CALLS else float(np.median(walls)) * PAPER_CALLS
        rows.append(TimingRow(controller, f"{TABLE_II_LABELS[controller]} ({TOOL_SOLVER[controller]})",
                              PAPER_TABLE_II[controller], total, [total], calls,
                              run.totals.get("solver_iterations", math.nan), float(calls),
                              solver=TOOL_SOLVER[controller]))
    return rows


def write_tools_csv(rows: list[TimingRow], path: Path) -> None:
    with path.open("w", encoding="utf-8", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["constraint_type", "controller", "solver", "paper_s", "ours_40_calls_s",
                         "calls_run", "ours_per_call_ms", "solver_iterations", "ratio_ours_to_paper"])
        for r in rows:
            writer.writerow([r.label, r.controller, r.solver, repr(r.paper), repr(r.ours), r.calls,
                             repr(1e3 * r.ours / PAPER_CALLS), repr(r.iterations), repr(r.ratio)])
