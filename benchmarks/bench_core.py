"""Core figures: a 12 s PID overtake, the whole `testbench.run` in-process, with and
without recording; the real-time factor; and the master's overhead beyond the FMU's own
stepping (measured in the same run). Per-step plant costs are in fmu_step.py.

    python benchmarks/bench_core.py [--repeats N] [--all-cores]

Goals (issue 2): the whole 12 s PID run with recording under 50 ms in-process (over 200 x
faster than real time); recording adds at most 30 %.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _stats import machine, pin_to_one_core, repeat, row, stats  # noqa: E402
from fmu_step import STEPS, plant_loop  # noqa: E402

import testbench  # noqa: E402
from testbench.fmi.build import cached_fmu  # noqa: E402
from testbench.fmi.cs_plant import FmuPlant  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    args = parser.parse_args()
    print(f"machine: {machine()}" + ("" if args.all_cores else "; pinned to one core"))
    if not args.all_cores:
        pin_to_one_core()
    n = args.repeats

    with FmuPlant(cached_fmu("kinematic-bicycle", 3)) as plant:
        stepping = repeat(plant_loop(plant), n)
    quiet = repeat(lambda: testbench.run(controller="pid", scenario="overtake", record=False), n)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.rrd"
        loud = repeat(lambda: testbench.run(controller="pid", scenario="overtake", out=out), n)

    print("\n12 s PID overtake (ms)")
    print(row("FMU stepping alone, 1200 steps (baseline)", stepping, 1e3, "ms"))
    print(row("testbench.run without recording", quiet, 1e3, "ms"))
    print(row("testbench.run with recording (.rrd + summary)", loud, 1e3, "ms"))
    q, r = np.median(quiet), np.median(loud)
    print(f"recording adds {100 * (r / q - 1):.1f} % (median; goal <= 30 %)")
    print(f"real-time factor with recording: {12.0 / r:.0f} x (goal > 200 x, i.e. < 50 ms)")
    overhead = (q - np.median(stepping)) / STEPS * 1e6
    print(f"master overhead beyond the FMU's stepping: {overhead:.1f} us per base step "
          "(scenario, blocks, PID and reference, lead car, trace, summary; the FMU instance is "
          "reused across runs in one process, as sweeps do)")
    med, p95, mx = stats(loud, 1e3)
    print(f"\nsummary: PID 12 s with recording median {med:.1f} ms, p95 {p95:.1f} ms, "
          f"max {mx:.1f} ms; without {1e3 * q:.1f} ms")


if __name__ == "__main__":
    main()
