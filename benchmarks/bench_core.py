"""Core figures: FMU step cost, the master's overhead, and a 12 s PID overtake with and
without recording (real-time factor). Run: python benchmarks/bench_core.py [--repeats N]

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

import testbench  # noqa: E402
from models.kinematic_bicycle import KinematicBicycle  # noqa: E402
from testbench.fmu_build import cached_fmu  # noqa: E402
from testbench.fmu_plant import FmuPlant  # noqa: E402

STEPS = 1200
DT = 0.01


def raw_fmpy_loop(path: Path) -> callable:
    """Baseline: fmpy's own FMU3Slave calls, no testbench code in between."""
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    unzip = extract(str(path))
    slave = FMU3Slave(guid=md.guid, unzipDirectory=unzip,
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench")
    slave.instantiate()
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    inp, out = [vr["delta"]], [vr["x"], vr["y"], vr["theta"]]

    def loop():
        slave.reset()
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        for k in range(STEPS):
            slave.setFloat64(inp, [0.01])
            slave.doStep(k * DT, DT)
            slave.getFloat64(out)
    return loop


def plant_loop(plant) -> callable:
    u = np.array([0.01])

    def loop():
        plant.reset()
        for k in range(STEPS):
            plant.set_inputs(u)
            plant.do_step(k * DT, DT)
            plant.get_outputs()
    return loop


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    args = parser.parse_args()
    print(f"machine: {machine()}" + ("" if args.all_cores else "; pinned to one core"))
    if not args.all_cores:
        pin_to_one_core()
    n = args.repeats
    per_step = 1e6 / STEPS

    print("\nplant stepping, 1200 steps of set inputs + doStep + get outputs (us per step)")
    fmu3, fmu2 = cached_fmu("kinematic-bicycle", 3), cached_fmu("kinematic-bicycle", 2)
    base = repeat(raw_fmpy_loop(fmu3), n)
    print(row("fmpy FMU3Slave directly (baseline)", base, per_step, "us"))
    for label, plant in (("FmuPlant, FMI 3.0", FmuPlant(fmu3)), ("FmuPlant, FMI 2.0", FmuPlant(fmu2)),
                         ("Python twin", KinematicBicycle())):
        times = repeat(plant_loop(plant), n)
        ratio = np.median(times) / np.median(base)
        print(row(label, times, per_step, "us") + f"   x{ratio:.2f} of baseline")
    plant_only = repeat(plant_loop(FmuPlant(fmu3)), n)

    print("\n12 s PID overtake, whole testbench.run in-process (ms)")
    quiet = repeat(lambda: testbench.run(controller="pid", scenario="overtake", record=False), n)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.rrd"
        loud = repeat(lambda: testbench.run(controller="pid", scenario="overtake", out=out), n)
    print(row("without recording", quiet, 1e3, "ms"))
    print(row("with recording (.rrd + summary)", loud, 1e3, "ms"))
    q, l_ = np.median(quiet), np.median(loud)
    print(f"recording adds {100 * (l_ / q - 1):.1f} % (median; goal <= 30 %)")
    print(f"real-time factor with recording: {12.0 / l_:.0f} x (goal > 200 x, i.e. < 50 ms)")
    overhead = (q - np.median(plant_only)) / STEPS * 1e6
    print(f"master overhead beyond the FMU's own stepping: {overhead:.1f} us per base step "
          f"(setup, PID, lead car, trace, metrics included)")
    med, p95, mx = stats(loud, 1e3)
    print(f"\nsummary: PID 12 s with recording median {med:.1f} ms, p95 {p95:.1f} ms, max {mx:.1f} ms")


if __name__ == "__main__":
    main()
