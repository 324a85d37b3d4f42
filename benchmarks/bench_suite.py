"""Wall time of the default test suite (`python -m pytest`, what CI runs), interleaved
against a baseline tree measured in the same session (issue 13: under 3 minutes here).

    python benchmarks/bench_suite.py --baseline /path/to/other/worktree --rounds 2 [--no-serial]

Each round runs the baseline tree's suite and this tree's (in alternating order), each as
CI does, then this tree's with ``-n 0`` (one process: what the parallelism buys). Prints
wall time, the CPU time of pytest and its children, and the load average before each run:
the machine is shared, so a figure is only as good as the load beside it.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent.parent


def run_suite(tree: Path, extra: list[str]) -> tuple[float, float, int, float]:
    """(wall s, CPU s of the children, exit code, 1-min load before) of one suite run."""
    load = os.getloadavg()[0]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    code = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                           *extra], cwd=tree, env=dict(os.environ, PYTHONPATH=str(tree)),
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, code, load


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, required=True, help="the tree to compare with")
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--no-serial", action="store_true", help="leave out the -n 0 run")
    args = parser.parse_args()
    cases = {"baseline": (args.baseline.resolve(), []), "this tree": (HERE, [])}
    if not args.no_serial:
        cases["this tree, -n 0"] = (HERE, ["-n", "0"])
    results: dict[str, list[tuple[float, float, int, float]]] = {name: [] for name in cases}
    for i in range(args.rounds):
        order = list(cases)
        if i % 2:  # the pair in the other order
            order[:2] = order[1::-1]
        for name in order:
            tree, extra = cases[name]
            results[name].append(run_suite(tree, extra))
            wall, cpu, code, load = results[name][-1]
            print(f"round {i + 1} {name:<16} wall {wall:6.1f} s  cpu {cpu:6.1f} s  "
                  f"exit {code}  load before {load:.1f}", flush=True)
    base = statistics.median(r[0] for r in results["baseline"])
    print(f"\n{'case':<16} {'median wall':>12} {'max wall':>9} {'median cpu':>11} {'ratio':>6}")
    for name, rows in results.items():
        walls = [r[0] for r in rows]
        print(f"{name:<16} {statistics.median(walls):10.1f} s {max(walls):7.1f} s "
              f"{statistics.median(r[1] for r in rows):9.1f} s {statistics.median(walls) / base:6.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
