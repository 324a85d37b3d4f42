"""Master overhead per communication step with 1, 3 and 10 FMUs in one system.

Systems (12 s at 0.01 s = 1200 steps, an open-loop steer block every 0.1 s, no recording):

- 1 FMU: the ego kinematic bicycle;
- 3 FMUs: ego + lead-vehicle-fmu + steering-actuator between the block and the ego;
- 10 FMUs: ego + lead + 8 steering actuators in a chain (each declares direct feedthrough,
  so all 8 go through the scheduler's feedthrough pass every tick: the worst case).

Overhead per FMU per step = (wall time of ``simulate`` - time inside the FMUs - time inside
the block) / steps / FMUs, with the FMU time measured in the same run by timing every call
the scheduler makes into each plant. Two accountings:

- ``C calls``: only the FMI functions themselves (fmi3DoStep / SetFloat64 / GetFloat64 through
  ctypes): the master includes FmuPlant's Python wrapper;
- ``plant calls``: FmuPlant's set_inputs / do_step / get_outputs (the wrapper counts as the
  FMU's).

The timing wrappers (two perf_counter calls each) are counted as overhead, so the figures
err high. Goal: under 20 us per FMU per step.

    python benchmarks/bench_system.py [--repeats N] [--all-cores]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).parent.parent))

from _stats import machine, pin_to_one_core, row  # noqa: E402

from controllers.open_loop import OpenLoop, OpenLoopSettings  # noqa: E402
from testbench.assembly.runner import build_plants  # noqa: E402
from testbench.config.scenario import scenario_from_dict  # noqa: E402
from testbench.master.algorithm import simulate  # noqa: E402
from testbench.assembly.system import build_system  # noqa: E402
from testbench.config.system import parse_system  # noqa: E402

GOAL_US = 20.0
DURATION = 12.0
STEP = 0.01


def system_table(n_fmus: int) -> dict:
    """The [system] table of an ego + lead + (n_fmus - 2) chained actuators system."""
    if n_fmus == 1:
        return {}
    n_act = n_fmus - 2
    components = [{"name": "lead", "model": "lead-vehicle-fmu"}]
    components += [{"name": f"act{i}", "model": "steering-actuator",
                    "parameters": {"tau": 0.05, "rate_max": 1.0}} for i in range(1, n_act + 1)]
    connections = [{"from": "controller.delta", "to": "act1.u"}]
    connections += [{"from": f"act{i}.y", "to": f"act{i + 1}.u"} for i in range(1, n_act)]
    connections.append({"from": f"act{n_act}.y", "to": "plant.delta"})
    return {"components": components, "connections": connections}


class _Clock:
    """Accumulates time spent inside wrapped calls."""

    def __init__(self) -> None:
        self.total = 0.0

    def wrap(self, fn):
        perf = time.perf_counter

        def timed(*args):
            start = perf()
            out = fn(*args)
            self.total += perf() - start
            return out

        return timed


def _instrument(plants, mode: str, clock: _Clock) -> None:
    for p in plants:
        if mode == "c":
            for attr in ("_fmi_set", "_fmi_get", "_fmi_step"):
                setattr(p, attr, clock.wrap(getattr(p, attr)))
        else:
            for attr in ("set_inputs", "do_step", "get_outputs"):
                setattr(p, attr, clock.wrap(getattr(p, attr)))


def one_run(n_fmus: int, mode: str) -> float:
    """Overhead per FMU per step (s) of one run."""
    scenario = scenario_from_dict({"duration": DURATION, "base_step": STEP,
                                   "lead": {"enabled": False}}, "bench")
    block = OpenLoop(OpenLoopSettings(times=[0.0], values=[0.0], amplitude=0.05,
                                      frequency=0.2, period=0.1))
    plants, wiring = build_system(scenario, build_plants(scenario), [block],
                          parse_system(system_table(n_fmus), "bench"))
    if len(plants) != n_fmus:
        raise RuntimeError(f"built {len(plants)} plants, wanted {n_fmus}")
    clock = _Clock()
    # reset runs inside simulate; it is the FMU's time too, so it goes through the clock
    for p in plants:
        p.reset = clock.wrap(p.reset)
    _instrument(plants, mode, clock)
    try:
        start = time.perf_counter()
        trace = simulate(plants, [block], DURATION, STEP, wiring=wiring)
        wall = time.perf_counter() - start
    finally:
        for p in plants:
            p.close()
    if trace.failure:
        raise RuntimeError(trace.failure)
    blocks = sum(trace.calls[block.name].wall_times)
    steps = round(DURATION / STEP)
    return (wall - clock.total - blocks) / steps / n_fmus


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    args = parser.parse_args()
    if not args.all_cores:
        pin_to_one_core()
    print(f"# master overhead per FMU per communication step; {machine()}")
    print(f"# {DURATION:g} s at {STEP:g} s = {round(DURATION / STEP)} steps, "
          f"{args.repeats} runs each; goal < {GOAL_US:g} us")
    for mode, label in (("c", "C calls"), ("plant", "plant calls")):
        medians = {}
        for n in (1, 3, 10):
            one_run(n, mode)  # warm-up: builds and caches the FMUs, loads libraries
            values = np.array([one_run(n, mode) for _ in range(args.repeats)])
            medians[n] = float(np.median(values))
            verdict = "ok" if np.percentile(values, 95) * 1e6 < GOAL_US else "OVER GOAL"
            print(row(f"{n:>2} FMU(s), FMU = {label}", values, 1e6, "us") +
                  f"  x{medians[n] / medians[1]:.2f} of 1 FMU  {verdict}")


if __name__ == "__main__":
    main()
