"""Issue 15, goal 1: the marginal cost of one 0.01 s plant tick.

The 12 s PID overtake (one FMU, the lead car, a 0.1 s controller, recording off) is run for
120 s and for 12 s; (t_120 - t_12) / 10800 is the cost of one tick, everything included
(controller calls, trace, observers), without the fixed cost of a run. Measured, interleaved
repeat by repeat, for:

- the compiled loop (the default: ``testbench.master.fast_loop``);
- the Python path (``TESTBENCH_PYTHON_LOOP=1``);
- the floor in Python: the same FMU stepped by a bare loop over its ctypes calls
  (``FmuPlant.set_inputs`` + ``do_step`` + ``get_outputs``, prebuilt arguments), no master;
- the floor in C: the compiled loop with one block call at t = 0 and no lead car (then one
  C call for the whole run: set + doStep + get + the trace row per tick).

The two PID cases are also timed inside the master alone (``simulate``: the tick loop, the
controller calls, the trace), without the setup and the summary of the run around it.
Prints median, p95 and max per tick (us) and the ratios of the medians.

    python benchmarks/bench_tick.py [--repeats N] [--all-cores]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _stats import machine, pin_to_one_core, row, stats  # noqa: E402

import testbench  # noqa: E402
from testbench.assembly import runner  # noqa: E402
from testbench.fmi.build import cached_fmu  # noqa: E402
from testbench.fmi.cs_plant import FmuPlant  # noqa: E402
from testbench.master.algorithm import simulate  # noqa: E402
from testbench.master.fast_loop import OFF_VARIABLE  # noqa: E402

SHORT, LONG, DT = 12.0, 120.0, 0.01
TICKS = round((LONG - SHORT) / DT)


class MasterClock:
    """Time spent in the master (``simulate``) during the last ``testbench.run``: wraps the
    runner's reference to it, so the rest of the run (setup, summary) can be told apart."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self._simulate = runner.simulate
        runner.simulate = self._timed

    def _timed(self, *args: object, **kwargs: object) -> object:
        start = time.perf_counter()
        try:
            return self._simulate(*args, **kwargs)
        finally:
            self.seconds = time.perf_counter() - start


def pid_run(python_loop: bool, clock: MasterClock | None = None,
            master_only: bool = False) -> Callable[[float], object]:
    """The PID overtake for ``duration`` s; with ``master_only`` the time to report is the
    master's alone (``clock``), else the whole run's."""
    def run(duration: float) -> float | None:
        if python_loop:
            os.environ[OFF_VARIABLE] = "1"
        try:
            result = testbench.run(None, "pid", "overtake", duration=duration, record=False)
        finally:
            os.environ.pop(OFF_VARIABLE, None)
        if not result.ok:
            raise SystemExit(f"the run failed: {result.failure}")
        return clock.seconds if master_only else None
    return run


def ctypes_loop(plant: FmuPlant) -> Callable[[float], object]:
    """The FMU's own calls in a bare Python loop, as the master's Python path makes them."""
    def run(duration: float) -> None:
        plant.reset()
        u = np.zeros(1)
        set_inputs, do_step, get_outputs = plant.set_inputs, plant.do_step, plant.get_outputs
        for k in range(round(duration / DT)):
            u[0] = 0.001 * (k % 7)
            set_inputs(u)
            do_step(k * DT, DT)
            get_outputs()
    return run


class HeldSteer:
    """A block called once, at t = 0 (its period is longer than the run): delta = 0.001."""

    name, inputs, outputs, period, diagnostics = "held", (), ("delta",), 1000.0, None

    def reset(self) -> None:
        pass

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        return np.array([0.001])


def c_loop(plant: FmuPlant) -> Callable[[float], object]:
    """The compiled loop alone: one block call at t = 0, then one C call for the whole run."""
    def run(duration: float) -> None:
        trace = simulate([plant], [HeldSteer()], duration, DT)
        if trace.failure:
            raise SystemExit(trace.failure)
    return run


def marginal(fn: Callable[[float], float | None]) -> float:
    """Seconds per tick: (t_long - t_short) / ticks; the time is the wall time of ``fn``
    unless it returns its own."""
    spans = []
    for duration in (SHORT, LONG):
        start = time.perf_counter()
        own = fn(duration)
        spans.append(own if own is not None else time.perf_counter() - start)
    return (spans[1] - spans[0]) / TICKS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    args = parser.parse_args()
    print(f"machine: {machine()}" + ("" if args.all_cores else "; pinned to one core"))
    if not args.all_cores:
        pin_to_one_core()
    with FmuPlant(cached_fmu("kinematic-bicycle", 3)) as plant:
        clock = MasterClock()
        cases = {
            "compiled loop (default)": pid_run(False),
            "Python path (TESTBENCH_PYTHON_LOOP=1)": pid_run(True),
            "  of which the master, compiled loop": pid_run(False, clock, True),
            "  of which the master, Python path": pid_run(True, clock, True),
            "floor: bare ctypes set+doStep+get loop": ctypes_loop(plant),
            "floor: bare C loop (one block call)": c_loop(plant),
        }
        for fn in cases.values():  # warm up: builds, caches, first-call costs
            marginal(fn)
        times: dict[str, list[float]] = {name: [] for name in cases}
        for _ in range(args.repeats):
            for name, fn in cases.items():
                times[name].append(marginal(fn))
    print(f"\nmarginal cost of one {DT} s tick ({LONG:g} s run minus {SHORT:g} s run), us, "
          f"{args.repeats} interleaved repeats")
    for name, values in times.items():
        print(row(name, np.array(values), 1e6, "us"))
    medians = {name: stats(np.array(values))[0] for name, values in times.items()}
    compiled, python, _, _, bare_py, bare_c = medians.values()
    print(f"\nratios of the medians: Python path / compiled {python / compiled:.2f}; "
          f"compiled / ctypes floor {compiled / bare_py:.2f}; "
          f"compiled / C floor {compiled / bare_c:.2f}; ctypes floor / C floor "
          f"{bare_py / bare_c:.2f}")


if __name__ == "__main__":
    main()
