"""Per-step cost of the plant path the master calls 1200 times per 12 s run.

Prints microseconds per set_inputs + do_step + get_outputs for FmuPlant (FMI 2 and 3), the
same through fmpy's setReal/doStep/getReal (what FmuPlant avoids), and the Python twin.
Best of several repeats, so the figure is the cost and not the machine's noise.

    python benchmarks/fmu_step.py
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from models.kinematic_bicycle import KinematicBicycle
from testbench.fmu_build import build_fmu
from testbench.fmu_plant import FmuPlant

STEPS = 1200
REPEATS = 15
DT = 0.01


def best_us_per_step(run) -> float:
    best = math.inf
    for _ in range(REPEATS):
        start = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - start)
    return best / STEPS * 1e6


def plant_loop(plant) -> None:
    plant.reset()
    u = np.array([0.01])
    for k in range(STEPS):
        plant.set_inputs(u)
        plant.do_step(k * DT, DT)
        plant.get_outputs()


def fmpy_loop(plant: FmuPlant, version: int) -> None:
    """The same work through fmpy's list-based setters and getters."""
    slave = plant._state["slave"]
    set_real = slave.setFloat64 if version == 3 else slave.setReal
    get_real = slave.getFloat64 if version == 3 else slave.getReal
    plant.reset()
    u = np.array([0.01])
    for k in range(STEPS):
        set_real([4], [float(u[0])])
        slave.doStep(k * DT, DT)
        np.array(get_real([1, 2, 3]))


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        for version in (2, 3):
            path = build_fmu("kinematic-bicycle", version, Path(tmp))
            with FmuPlant(path) as plant:
                fast = best_us_per_step(lambda: plant_loop(plant))
                slow = best_us_per_step(lambda: fmpy_loop(plant, version))
            print(f"FMI {version}: FmuPlant {fast:5.2f} us/step   "
                  f"(fmpy setReal/doStep/getReal: {slow:5.2f} us/step)")
    twin = KinematicBicycle()
    print(f"Python twin: {best_us_per_step(lambda: plant_loop(twin)):5.2f} us/step")


if __name__ == "__main__":
    main()
