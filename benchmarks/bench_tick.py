"""Issue 15, goal 1: the marginal cost of one 0.01 s plant tick.

The 12 s PID overtake (one FMU, the lead car, a 0.1 s controller, recording off, without
the scenario's requirements: ``requirements=[]``; with them as one more case) is run for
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
controller calls, the trace) and inside the summary alone (the runner's ``_signals``, the
trace's columns, and ``summarize``: clearance, lateral acceleration, the road), the two
parts of the run that grow with its length; and ``summarize`` alone, called on a run's own
trace outside the run. With ``--summary-of REV`` these are also timed with the summary of
git revision REV (its ``metrics.summarize`` and its runner's ``_signals``, e.g. ``main``),
interleaved: the baseline of the same run; the bench checks that both summaries of the
120 s run are equal.
The run with the scenario's 5 requirements is also timed inside the requirements' monitor
alone (its ``finish``: the derived signals, the signed clearance at every row, and the
formulas); with ``--requirements-of REV`` also with REV's monitor
(``testbench/assembly/requirement_signals.py`` at REV), interleaved, after a check that
both give the same verdicts on the 120 s run (holds, time of violation; robustness within
the rounding of the coordinates).
Prints median, p95 and max per tick (us) and the ratios of the medians.

    python benchmarks/bench_tick.py [--repeats N] [--all-cores] [--summary-of REV]
                                    [--requirements-of REV]
"""

from __future__ import annotations

import argparse
import ast
import os
import subprocess
import sys
import time
import types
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
NO_REQUIREMENTS = ("requirements=[]",)
"""The tick as the goal states it: the run without the scenario's requirements, which are
judged on the whole trace at the end (their own case below)."""
TICKS = round((LONG - SHORT) / DT)


class Clock:
    """Time spent in one function the runner calls (``runner.<name>``: ``simulate``, the
    master; ``summarize``, the summary) during the last ``testbench.run``; wraps the
    runner's reference to it. ``inner`` is the function called (swapped for a baseline)."""

    def __init__(self, name: str) -> None:
        self.seconds = 0.0
        self.inner = self.own = getattr(runner, name)
        setattr(runner, name, self._timed)

    def _timed(self, *args: object, **kwargs: object) -> object:
        start = time.perf_counter()
        try:
            return self.inner(*args, **kwargs)
        finally:
            self.seconds = time.perf_counter() - start


SIGNALS = Clock("_signals")
"""The runner's ``_signals``: the trace's columns, the summary's input."""


class MonitorClock:
    """Time spent in the requirements monitor's ``finish`` (the derived signals and the
    formulas) during the last run, of whichever monitor class the runner uses."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.own = runner.RequirementMonitor
        self.timed = {}

    def use(self, monitor_class: type | None) -> None:
        """Make the runner's monitor ``monitor_class`` (None: this tree's), timed."""
        monitor_class = monitor_class or self.own
        if monitor_class not in self.timed:
            clock = self

            class Timed(monitor_class):
                def finish(self, *args: object) -> None:
                    start = time.perf_counter()
                    try:
                        super().finish(*args)
                    finally:
                        clock.seconds = time.perf_counter() - start
            self.timed[monitor_class] = Timed
        runner.RequirementMonitor = self.timed[monitor_class]


MONITOR = MonitorClock()


def pid_run(python_loop: bool, clock: tuple[Clock | MonitorClock, ...] = (),
            summary: Clock | None = None, summarize: Callable | None = None,
            overrides: tuple[str, ...] = NO_REQUIREMENTS,
            monitor: type | None = None) -> Callable[[float], object]:
    """The PID overtake for ``duration`` s, summarised by ``summarize`` (default: this
    tree's) through the clock ``summary``, its requirements judged by ``monitor`` (default:
    this tree's ``RequirementMonitor``); the time to report is the sum of ``clock``'s if
    given (the master's, the summary's with its signals', the monitor's), else the whole
    run's."""
    def run(duration: float) -> float | None:
        if python_loop:
            os.environ[OFF_VARIABLE] = "1"
        if summary is not None:
            summary.inner = summarize or summary.own
        if summarize is not None:
            SIGNALS.inner = getattr(summarize, "signals", SIGNALS.own)
        MONITOR.use(monitor)
        try:
            result = testbench.run(None, "pid", "overtake", duration=duration,
                                   overrides=overrides, record=False)
        finally:
            os.environ.pop(OFF_VARIABLE, None)
            SIGNALS.inner = SIGNALS.own
            MONITOR.use(None)
            if summary is not None:
                summary.inner = summary.own
        if not result.ok:
            raise SystemExit(f"the run failed: {result.failure}")
        return sum(c.seconds for c in clock) if clock else None
    return run


def monitor_of(revision: str) -> type:
    """``RequirementMonitor`` of ``testbench/assembly/requirement_signals.py`` at a git
    revision, loaded beside this tree's (its imports are this tree's modules)."""
    source = source_at(revision, "testbench/assembly/requirement_signals.py")
    module = types.ModuleType(f"requirement_signals_at_{revision}")
    sys.modules[module.__name__] = module
    exec(compile(source, f"{revision}:testbench/assembly/requirement_signals.py", "exec"),
         module.__dict__)
    return module.RequirementMonitor


def same_verdicts(monitor: type) -> bool:
    """Whether this tree's monitor and ``monitor`` judge the 120 s PID run alike: the same
    verdicts and times of violation, robustness equal to 1e-9 (the clearance's rounding
    differs: tests/test_signed_clearance.py)."""
    verdicts = []
    for kind in (None, monitor):
        MONITOR.use(kind)
        try:
            verdicts.append(testbench.run(None, "pid", "overtake", duration=LONG,
                                          record=False).verdicts)
        finally:
            MONITOR.use(None)
    own, base = verdicts
    return len(own) == len(base) > 0 and all(
        (a.name, a.holds, a.violated_at) == (b.name, b.holds, b.violated_at)
        and abs(a.robustness - b.robustness) <= 1e-9 for a, b in zip(own, base))


def source_at(revision: str, path: str) -> str:
    root = Path(__file__).resolve().parents[1]
    return subprocess.run(["git", "-C", str(root), "show", f"{revision}:{path}"],
                          capture_output=True, text=True, check=True).stdout


def signals_of(revision: str) -> Callable:
    """The runner's ``_signals`` (the trace's columns for the summary) at a git revision."""
    tree = ast.parse(source_at(revision, "testbench/assembly/runner.py"))
    function = next(node for node in tree.body
                    if isinstance(node, ast.FunctionDef) and node.name == "_signals")
    namespace: dict = {"np": np}
    exec(compile(ast.Module([function], []), f"{revision}:runner._signals", "exec"), namespace)
    return namespace["_signals"]


def summarize_of(revision: str) -> Callable:
    """``summarize`` of ``testbench/assembly/metrics.py`` at a git revision, loaded beside
    this tree's (its imports are this tree's modules)."""
    source = source_at(revision, "testbench/assembly/metrics.py")
    module = types.ModuleType(f"metrics_at_{revision}")
    sys.modules[module.__name__] = module  # dataclasses look their module up
    exec(compile(source, f"{revision}:testbench/assembly/metrics.py", "exec"), module.__dict__)

    def summarize(signals: dict, **settings: object) -> object:
        # as main's runner called it: the wall times as a list (an array has no truth value)
        return module.summarize(signals, **{**settings,
                                            "wall_times": list(settings["wall_times"])})
    summarize.signals = signals_of(revision)  # the run gives it the signals as REV did
    return summarize


def summary_inputs(summary: Clock, signals: Callable = SIGNALS.own
                   ) -> dict[float, tuple[dict, dict]]:
    """The arguments ``summarize`` gets at the end of the 12 s and the 120 s run, the
    trace's columns taken by ``signals`` (the runner's ``_signals`` of a revision)."""
    inputs: dict[float, tuple[dict, dict]] = {}
    for duration in (SHORT, LONG):
        def keep(columns: dict, **settings: object) -> object:
            inputs[duration] = (columns, settings)
            return summary.own(columns, **settings)
        summary.inner, SIGNALS.inner = keep, signals
        try:
            pid_run(False)(duration)
        finally:
            summary.inner, SIGNALS.inner = summary.own, SIGNALS.own
    return inputs


def summary_alone(summarize: Callable, inputs: dict[float, tuple[dict, dict]]
                  ) -> Callable[[float], float]:
    """``summarize`` on a run's own trace, without the run: the median of 5 calls (s)."""
    def run(duration: float) -> float:
        signals, settings = inputs[duration]
        spans = []
        for _ in range(5):
            start = time.perf_counter()
            summarize(signals, **settings)
            spans.append(time.perf_counter() - start)
        return float(np.median(spans))
    return run


def same_summaries(summary: Clock, baseline: Callable) -> bool:
    """Whether this tree's summary of the 120 s run equals the baseline's, field by field."""
    results = []
    for summarize in (None, baseline):
        summary.inner = summarize or summary.own
        SIGNALS.inner = getattr(summarize, "signals", SIGNALS.own)
        try:
            results.append(testbench.run(None, "pid", "overtake", duration=LONG,
                                         overrides=NO_REQUIREMENTS,
                                         record=False).summary.to_dict())
        finally:
            summary.inner, SIGNALS.inner = summary.own, SIGNALS.own
    own, base = ({k: v for k, v in r.items() if k != "controller_timing"}  # wall clock
                 for r in results)
    return own == base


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
    parser.add_argument("--summary-of", metavar="REV",
                        help="also time the run with the summary of git revision REV")
    parser.add_argument("--requirements-of", metavar="REV",
                        help="also time the run with the requirements monitor of revision REV")
    args = parser.parse_args()
    baseline = summarize_of(args.summary_of) if args.summary_of else None
    old_monitor = monitor_of(args.requirements_of) if args.requirements_of else None
    print(f"machine: {machine()}" + ("" if args.all_cores else "; pinned to one core"))
    if not args.all_cores:
        pin_to_one_core()
    with FmuPlant(cached_fmu("kinematic-bicycle", 3)) as plant:
        master, summary = Clock("simulate"), Clock("summarize")
        cases = {
            "compiled loop (default)": pid_run(False),
            "Python path (TESTBENCH_PYTHON_LOOP=1)": pid_run(True),
            "  of which the master, compiled loop": pid_run(False, (master,)),
            "  of which the master, Python path": pid_run(True, (master,)),
            "  of which the summary, compiled loop": pid_run(False, (summary, SIGNALS)),
            "  of which the summary, Python path": pid_run(True, (summary, SIGNALS)),
            "summary alone, on the run's trace": summary_alone(summary.own,
                                                                summary_inputs(summary)),
            "floor: bare ctypes set+doStep+get loop": ctypes_loop(plant),
            "floor: bare C loop (one block call)": c_loop(plant),
            "compiled loop, with the 5 requirements": pid_run(False, overrides=()),
            "  of which the requirements (monitor's finish)": pid_run(False, (MONITOR,),
                                                                       overrides=()),
        }
        if baseline is not None:
            rev = args.summary_of
            cases.update({
                f"compiled loop, summary of {rev}": pid_run(False, (), summary, baseline),
                f"Python path, summary of {rev}": pid_run(True, (), summary, baseline),
                f"  of which the summary of {rev}": pid_run(False, (summary, SIGNALS), summary,
                                                            baseline),
                f"summary of {rev} alone, on the run's trace": summary_alone(
                    baseline, summary_inputs(summary, baseline.signals)),
            })
            print(f"summaries of the 120 s run equal to {rev}'s: "
                  f"{'yes' if same_summaries(summary, baseline) else 'NO'}")
        if old_monitor is not None:
            rev = args.requirements_of
            cases.update({
                f"compiled loop, with the 5 requirements, monitor of {rev}": pid_run(
                    False, overrides=(), monitor=old_monitor),
                f"  of which the requirements, monitor of {rev}": pid_run(
                    False, (MONITOR,), overrides=(), monitor=old_monitor),
            })
            print(f"verdicts of the 120 s run as {rev}'s: "
                  f"{'yes' if same_verdicts(old_monitor) else 'NO'}")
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
    medians = [stats(np.array(values))[0] for values in times.values()]
    compiled, python, _, _, summary_c, summary_py, alone, bare_py, bare_c = medians[:9]
    print(f"\nratios of the medians: Python path / compiled {python / compiled:.2f}; "
          f"compiled / ctypes floor {compiled / bare_py:.2f}; "
          f"compiled / C floor {compiled / bare_c:.2f}; ctypes floor / C floor "
          f"{bare_py / bare_c:.2f}")
    print(f"the summary's share of the whole run's tick: compiled loop "
          f"{summary_c / compiled:.1%}, Python path {summary_py / python:.1%}; the "
          f"scenario's requirements add {(medians[9] - compiled) * 1e6:.3g} us per tick "
          f"({medians[9] / compiled:.2f}x the compiled run), the monitor's finish "
          f"{medians[10] * 1e6:.3g} us of it")
    extra = dict(zip(times, medians))
    if old_monitor is not None:
        rev = args.requirements_of
        old_run = extra[f"compiled loop, with the 5 requirements, monitor of {rev}"]
        old_finish = extra[f"  of which the requirements, monitor of {rev}"]
        print(f"against the monitor of {rev}: with the requirements, whole run "
              f"{medians[9] / old_run:.2f}x; the monitor's finish {medians[10] / old_finish:.3f}x "
              f"({old_finish * 1e6:.3g} -> {medians[10] * 1e6:.3g} us per tick)")
    if baseline is not None:
        rev = args.summary_of
        old_c, old_py, old_summary, old_alone = (extra[name] for name in (
            f"compiled loop, summary of {rev}", f"Python path, summary of {rev}",
            f"  of which the summary of {rev}", f"summary of {rev} alone, on the run's trace"))
        print(f"against the summary of {args.summary_of}: whole run, compiled loop "
              f"{compiled / old_c:.2f}x, Python path {python / old_py:.2f}x; the summary "
              f"in the run {summary_c / old_summary:.3f}x (its share then: compiled loop "
              f"{old_summary / old_c:.1%}); alone on the trace {alone / old_alone:.3f}x")


if __name__ == "__main__":
    main()
