"""Falsification (issue 16): runs to the first violation, optimiser against random sampling.

For each known-failing case, ``testbench falsify`` runs with ``stop_at_violation`` over
``--seeds`` seeds, the optimiser and the random baseline on the same budget, and the
figures are reported as ARCH-COMP's falsification reports do: the success rate (runs that
found a violation within the budget) and the runs to the first violation (median over all
seeds, a seed without a violation counted as more than the budget; mean over the
successful ones). The goal of issue 16: the optimiser's median at most a third of random's.

The cost is counted in runs, not seconds, so the machine's load does not enter the figures.

    python benchmarks/bench_falsify.py [--seeds 10] [--budget 300] [--batch 1] [--case NAME ...]
                                       [--optimizer NAME ...] [--workers N]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from testbench.studies.falsify import FalsifyOptions, falsify, load_falsify_study  # noqa: E402
from testbench.studies.sweep.executors import make_executor  # noqa: E402

CASES = {
    # The paper's PID under a late measurement of y (it collides at 0.1 s): here the delay
    # stays below 0.08 s, which alone leaves 0.6 m, so the cars touch only where the delay
    # is long, the passing lane's reference low and the lead car far left in its lane
    # (a corner of the box, about 1 % of it), and slow enough to be overtaken.
    "pid-delay": """\
scenario = "overtake"
controller = "pid"
set = ['faults=[{kind = "delay", signal = "y", delay = 0.0}]']

[search]
"faults.0.delay" = {min = 0.0, max = 0.08}
"reference.passing_y" = {min = 7.0, max = 9.5}
"lead.y" = {min = 1.0, max = 3.5}
"lead.v" = {min = 10.0, max = 30.0}

[falsify]
requirement = "no-collision"
""",
    # The sloped-edge MPC against a lead car that cuts into the passing lane: it collides
    # only when the lead car moves far and fast enough (y high, duration short) while the
    # ego car is beside it, a time that depends on the gap and the lead car's speed
    # (about gap / (30 - lead.v) s): a thin region of the box, away from its centre.
    "mpc-lead-cut-in": """\
scenario = "overtake"
controller = "mpc-sloped"
set = ['faults=[{kind = "lead-lane-change", at = 3.0, y = 7.5, duration = 2.0}]']

[search]
"faults.0.at" = {min = 0.0, max = 12.0}
"faults.0.y" = {min = 2.5, max = 7.5}
"faults.0.duration" = {min = 0.5, max = 4.0}
"lead.v" = {min = 10.0, max = 28.0}
"lead.gap" = {min = 30.0, max = 100.0}

[falsify]
requirement = "no-collision"
""",
}


def run_case(name: str, text: str, args: argparse.Namespace, executor, work: Path) -> dict:
    study_file = work / f"{name}.toml"
    study_file.write_text(text, encoding="utf-8")
    found: dict[str, list[int | None]] = {}
    started = time.perf_counter()
    for seed in range(args.seeds):
        searches = []
        for i, optimizer in enumerate(args.optimizer):  # random sampling once, with the first
            study = load_falsify_study(study_file, {
                "seed": seed, "budget": args.budget, "batch": args.batch, "optimizer": optimizer,
                "stop_at_violation": True, "baseline": "random" if i == 0 else "none"})
            result = falsify(study, FalsifyOptions(out=work / f"{name}-{seed}-{optimizer}",
                                                   replay=False, progress=False),
                             executor=executor)
            searches += result.searches
        for search in searches:
            found.setdefault(search.method, []).append(search.first_violation)
        print(f"  seed {seed}: " + ", ".join(f"{s.method} {s.first_violation or '-'}"
                                             for s in searches), flush=True)
    return {"found": found, "seconds": time.perf_counter() - started}


def figures(runs: list[int | None], budget: int) -> tuple[str, float, str, str]:
    """Success rate, median (a miss counts as more than the budget), mean of successes."""
    hits = [r for r in runs if r is not None]
    ranked = sorted(r if r is not None else math.inf for r in runs)
    median = statistics.median(ranked)
    median_text = f"> {budget}" if math.isinf(median) else f"{median:g}"
    mean = f"{statistics.mean(hits):.1f}" if hits else "-"
    return f"{len(hits)}/{len(runs)}", median, median_text, mean


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--budget", type=int, default=300, help="runs per method and seed")
    parser.add_argument("--batch", type=int, default=1, help="runs asked at a time")
    parser.add_argument("--case", action="append", choices=list(CASES))
    parser.add_argument("--optimizer", action="append",
                        help="an optimiser, repeatable (default: RandomCobyla, the default; "
                             "OnePlusOne, the old one; RCobyla)")
    parser.add_argument("--workers", type=int, default=0,
                        help="worker processes (default 0: this process; runs are counted, "
                             "not timed)")
    args = parser.parse_args()
    args.optimizer = args.optimizer or ["RandomCobyla", "OnePlusOne", "RCobyla"]
    executor = make_executor(args.workers)
    executor.start()
    rows = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            for name in args.case or list(CASES):
                print(f"{name}: {args.seeds} seeds, budget {args.budget}, batch {args.batch}")
                case = run_case(name, CASES[name], args, executor, Path(tmp))
                rows.append((name, case))
    finally:
        executor.close()
    print("\n| case | method | success | median runs to violation | mean (successes) | "
          "median vs random |")
    print("|---|---|---|---|---|---|")
    for name, case in rows:
        random_median = figures(case["found"]["random"], args.budget)[1]
        for method, runs in case["found"].items():
            success, median, median_text, mean = figures(runs, args.budget)
            ratio = "1" if method == "random" else (
                f"{median / random_median:.2f}" if math.isfinite(median)
                and math.isfinite(random_median) else "-")
            print(f"| {name} | {method} | {success} | {median_text} | {mean} | {ratio} |")
        print(f"| {name} | (wall time) | | {case['seconds']:.0f} s | | |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
