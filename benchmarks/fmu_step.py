"""Per-step cost of the plant path the master calls 1200 times per 12 s run.

Prints microseconds per set_inputs + do_step + get_outputs (median, p95 and max over
repeated runs) for FmuPlant (FMI 2 and 3), the same through fmpy's setReal/doStep/getReal
(what FmuPlant avoids), the Python twins, the dynamic single-track FMU and the
commonroad-vehicle-models plants, each with its ratio to the baseline (the kinematic
bicycle's FmuPlant, FMI 3.0) measured in the same run. Every plant steps with dt = 0.01 s
and its default 1 ms RK4 substeps, under a gentle sine steer (the linear range).

    python benchmarks/fmu_step.py [--repeats N] [--all-cores]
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

from models.commonroad import CommonRoadKS, CommonRoadMB, CommonRoadST  # noqa: E402
from models.dynamic_single_track import DynamicSingleTrack  # noqa: E402
from models.kinematic_bicycle import KinematicBicycle  # noqa: E402
from testbench.fmi.build import build_fmu  # noqa: E402
from testbench.fmi.cs_plant import FmuPlant  # noqa: E402

STEPS = 1200
DT = 0.01
STEERING = [0.01 * math.sin(0.8 * k * DT) for k in range(STEPS)]


def plant_loop(plant, steps: int = STEPS):
    def loop() -> None:
        plant.reset()
        u = np.zeros(1)
        for k in range(steps):
            u[0] = STEERING[k]
            plant.set_inputs(u)
            plant.do_step(k * DT, DT)
            plant.get_outputs()
    return loop


def fmpy_loop(plant: FmuPlant, version: int):
    """The same work through fmpy's list-based setters and getters."""
    slave = plant._state["slave"]
    set_real = slave.setFloat64 if version == 3 else slave.setReal
    get_real = slave.getFloat64 if version == 3 else slave.getReal

    def loop() -> None:
        plant.reset()
        for k in range(STEPS):
            set_real([4], [STEERING[k]])
            slave.doStep(k * DT, DT)
            np.array(get_real([1, 2, 3]))
    return loop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    args = parser.parse_args()
    print(f"machine: {machine()}" + ("" if args.all_cores else "; pinned to one core"))
    if not args.all_cores:
        pin_to_one_core()
    n = args.repeats
    per_step = 1e6 / STEPS
    print(f"\n{STEPS} steps of set inputs + doStep + get outputs, dt = {DT} s (us per step)")
    with tempfile.TemporaryDirectory() as tmp:
        bicycle = {v: build_fmu("kinematic-bicycle", v, Path(tmp)) for v in (3, 2)}
        dynamic = {v: build_fmu("dynamic-single-track", v, Path(tmp)) for v in (3, 2)}
        with FmuPlant(bicycle[3]) as plant:
            base = repeat(plant_loop(plant), n)
        print(row("kinematic-bicycle FmuPlant, FMI 3.0 (baseline)", base, per_step, "us"))

        def report(label: str, times: np.ndarray, steps: int = STEPS) -> None:
            ratio = np.median(times) / steps / (np.median(base) / STEPS)
            print(row(label, times, 1e6 / steps, "us") + f"   x{ratio:.2f} of baseline")

        with FmuPlant(bicycle[2]) as plant:
            report("kinematic-bicycle FmuPlant, FMI 2.0", repeat(plant_loop(plant), n))
        for version in (3, 2):
            with FmuPlant(bicycle[version]) as plant:
                report(f"  same through fmpy setReal/doStep, FMI {version}",
                       repeat(fmpy_loop(plant, version), n))
        report("kinematic-bicycle Python twin", repeat(plant_loop(KinematicBicycle()), n))
        for version in (3, 2):
            with FmuPlant(dynamic[version], outputs=DynamicSingleTrack.outputs) as plant:
                report(f"dynamic-single-track FmuPlant, FMI {version}.0",
                       repeat(plant_loop(plant), n))
        report("dynamic-single-track Python twin", repeat(plant_loop(DynamicSingleTrack()), n))
    # The commonroad plants are pure Python; the multi-body model is slow, so fewer steps.
    for label, plant, steps, reps in (("commonroad-ks (Python)", CommonRoadKS(), STEPS, n),
                                      ("commonroad-st (Python)", CommonRoadST(), STEPS, n),
                                      ("commonroad-mb (Python)", CommonRoadMB(), 200,
                                       max(3, n // 3))):
        report(label, repeat(plant_loop(plant, steps), reps, warmup=1), steps)


if __name__ == "__main__":
    main()
