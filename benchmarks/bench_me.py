"""Per-communication-step cost of Model Exchange against the Co-Simulation doStep.

The kinematic bicycle FMU carries both interfaces, so the same model is stepped by its own
doStep (FmuPlant, CS) and integrated by the master (FmuMePlant, ME): RK4 with the same 1 ms
substeps, and CVODE (BDF and Adams). Prints microseconds per set_inputs + do_step +
get_outputs (median, p95 and max over repeated runs of 1200 steps, dt = 0.01 s), each with its
ratio to the CS baseline of the same FMI version measured in the same run, and the largest
deviation of x, y from the CS trajectory.

Two steering inputs: the recorded closed-loop PID of the overtake (it changes every 0.1 s,
so 118 input events in 12 s) and a sine that changes every step (1200 input events: every
step is an event iteration, and for CVODE a restart).

    python benchmarks/bench_me.py [--repeats N] [--all-cores] [--input pid|sine|both]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _stats import machine, pin_to_one_core, repeat, row  # noqa: E402

import testbench  # noqa: E402
from testbench.fmi.build import build_fmu  # noqa: E402
from testbench.fmi.me_plant import FmuMePlant  # noqa: E402
from testbench.fmi.me_settings import MeSolverSettings  # noqa: E402
from testbench.fmi.cs_plant import FmuPlant  # noqa: E402

STEPS = 1200
DT = 0.01

ME_CONFIGS: tuple[tuple[str, MeSolverSettings], ...] = (
    ("ME RK4, 1 ms substeps", MeSolverSettings()),
    ("ME CVODE BDF, rtol 1e-6", MeSolverSettings(solver="cvode", rtol=1e-6)),
    ("ME CVODE BDF, rtol 1e-8 (default)", MeSolverSettings(solver="cvode")),
    ("ME CVODE BDF, rtol 1e-10", MeSolverSettings(solver="cvode", rtol=1e-10)),
    ("ME CVODE Adams, rtol 1e-8", MeSolverSettings(solver="cvode", method="adams", rtol=1e-8)),
)


def steering(kind: str) -> np.ndarray:
    if kind == "sine":
        return np.array([0.05 * math.sin(0.8 * k * DT) + 0.01 * math.cos(3.0 * k * DT)
                         for k in range(STEPS)])
    result = testbench.run("kinematic-bicycle", "pid", "overtake", record=False)
    return np.asarray(result.signals["delta"])[:STEPS]


def plant_loop(plant, delta: np.ndarray):
    def loop() -> None:
        plant.reset()
        u = np.zeros(1)
        for k in range(STEPS):
            u[0] = delta[k]
            plant.set_inputs(u)
            plant.do_step(k * DT, DT)
            plant.get_outputs()
    return loop


def trajectory(plant, delta: np.ndarray) -> np.ndarray:
    plant.reset()
    rows = [plant.get_outputs()]
    u = np.zeros(1)
    for k in range(STEPS):
        u[0] = delta[k]
        plant.set_inputs(u)
        plant.do_step(k * DT, DT)
        rows.append(plant.get_outputs())
    return np.array(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    parser.add_argument("--input", choices=("pid", "sine", "both"), default="both")
    args = parser.parse_args()
    print(f"machine: {machine()}" + ("" if args.all_cores else "; pinned to one core"))
    if not args.all_cores:
        pin_to_one_core()
    n = args.repeats
    per_step = 1e6 / STEPS
    inputs = ("pid", "sine") if args.input == "both" else (args.input,)
    with tempfile.TemporaryDirectory() as tmp:
        fmus = {v: build_fmu("kinematic-bicycle", v, Path(tmp)) for v in (3, 2)}
        for kind in inputs:
            delta = steering(kind)
            changes = int(np.count_nonzero(np.diff(delta))) + 1
            print(f"\n{kind} steering ({changes} input changes in {STEPS} steps); "
                  f"{STEPS} steps of set inputs + do_step + get outputs, dt = {DT} s")
            for version in (3, 2):
                with FmuPlant(fmus[version]) as cs:
                    base = repeat(plant_loop(cs, delta), n)
                    reference = trajectory(cs, delta)
                print(row(f"FMI {version}.0 CS doStep (baseline)", base, per_step, "us"))
                for label, settings in ME_CONFIGS:
                    with FmuMePlant(fmus[version], settings=settings) as me:
                        times = repeat(plant_loop(me, delta), n)
                        deviation = np.abs(trajectory(me, delta) - reference)[:, :2].max()
                    ratio = np.median(times) / np.median(base)
                    print(row(f"  {label}", times, per_step, "us")
                          + f"   x{ratio:5.1f} of CS   |dxy| {deviation:.1e} m")


if __name__ == "__main__":
    main()
