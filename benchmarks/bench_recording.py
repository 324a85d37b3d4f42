"""How much recording to Rerun adds to a run.

A synthetic 12 s run at 0.01 s (1201 ticks x 10 signals, a fake MPC called every 0.1 s
with prediction and keep-out, a second block every 0.5 s) is driven N times without and
with a ``RerunRecorder`` writing a real .rrd file. Printed: the recording overhead
(recorded run minus the median unrecorded run) as median / p95 / max, the ratio against the
unrecorded synthetic run and against the ~35 ms real run the budget is set for, and where
the recorder spends its time (start: stream, sinks, blueprint, static scene; run: buffering
rows and calls, and any chunk sent while running; finish: the last chunk, the outcome, and
flushing and closing the file).

The first recorded run in a process also pays one-time initialisation inside rerun and
pyarrow; it is printed separately and left out of the statistics. On a machine shared with
other work the spread is wide: the minimum is the best estimate of the uncontended cost,
the CPU time (all threads) the steadiest figure of the work done.

``--per-second`` records with a chunk every simulated second whatever the wall clock
(``min_flush_wall=0``), to show what the wall-clock gate saves.

``--real`` (issue 15, goal 3) times the real 12 s PID overtake through ``testbench.run``
without and with recording, interleaved, beside Rerun's own floor: an empty recording with
the same sink and blueprint (a memory sink written at the end, as a fast run is now; and the
file sink every run used before). ``--vs OTHER_CHECKOUT`` adds that checkout's recorder as
an observer of the same runs (its module loaded from the file), for a same-run baseline.
The CPU figures (all threads, pair by pair) are the ones to read on a shared machine.

``--sweep`` (issue 15, goal 3) times what a sweep worker runs per point (``run_point``) for
12 s overtake points under mpc-sloped, alternating without and with a kept recording
(``--keep-rrd``), in one process: the cost of a recording in a sweep. It runs the
``testbench`` that is imported, so ``PYTHONPATH=OTHER_CHECKOUT`` gives another checkout's.

    python benchmarks/bench_recording.py [-n 50] [--per-second] [--real [--vs /tmp/main]]
    python benchmarks/bench_recording.py --sweep [-n 60]
"""

from __future__ import annotations

import argparse
import importlib.util
import statistics
import sys
import tempfile
import time
import uuid
from pathlib import Path

import numpy as np
import rerun as rr

import testbench
from testbench.core.observers import Geometry
from testbench.recording import APP_ID, RerunRecorder
from testbench.recording.blueprint import send_blueprint
from testbench.recording.demo import drive, make_run, overtaking_trace

REAL_RUN_MS = 35.0
_RECORDER_OPTIONS: dict = {}


class _PhaseTimer:
    """Wraps a recorder and adds up the time spent in each of its observer calls."""

    def __init__(self, inner: RerunRecorder) -> None:
        self.inner = inner
        self.start_s = self.run_s = self.finish_s = 0.0

    def start(self, info):
        t0 = time.perf_counter()
        self.inner.start(info)
        self.start_s += time.perf_counter() - t0

    def step_complete(self, tick):
        t0 = time.perf_counter()
        self.inner.step_complete(tick)
        self.run_s += time.perf_counter() - t0

    def block_stepped(self, tick, block, wall_time):
        t0 = time.perf_counter()
        self.inner.block_stepped(tick, block, wall_time)
        self.run_s += time.perf_counter() - t0

    def finish(self, last_tick, failure):
        t0 = time.perf_counter()
        self.inner.finish(last_tick, failure)
        self.finish_s += time.perf_counter() - t0


def _timed_run(path: Path | None, phases: bool = True) -> tuple[float, float, _PhaseTimer | None]:
    """(wall s, CPU s of the whole process incl. rerun's threads, phase times) of one run."""
    info = make_run()
    observers = []
    if path is not None:
        recorder = RerunRecorder(path, **_RECORDER_OPTIONS)
        observers = [_PhaseTimer(recorder) if phases else recorder]
    c0, t0 = time.process_time(), time.perf_counter()
    drive(info, observers)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return wall, cpu, (observers[0] if phases and observers else None)


def _stats(ms: list[float]) -> str:
    a = np.asarray(ms)
    return (f"median {np.median(a):6.2f}  p95 {np.percentile(a, 95):6.2f}  max {a.max():6.2f}"
            f"  (min {a.min():6.2f}) ms")


def _recorder_of(checkout: Path) -> type:
    """The ``RerunRecorder`` class of another checkout, loaded from its file."""
    file = checkout / "testbench" / "recording" / "recorder.py"
    spec = importlib.util.spec_from_file_location("baseline_recorder", file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up here
    spec.loader.exec_module(module)
    return module.RerunRecorder


def _empty_recording(path: Path, memory: bool, names: list[str], blocks: list[str]) -> None:
    """Rerun's floor: a stream, its sink, the recording name and the blueprint, closed."""
    rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4(),
                             batcher_config=rr.ChunkBatcherConfig.NEVER())
    stored = rec.memory_recording() if memory else None
    if not memory:
        rec.set_sinks(rr.FileSink(path))
    rec.send_recording_name("overtake / pid")
    send_blueprint(rec, names, blocks, Geometry())
    if stored is not None:
        path.write_bytes(stored.drain_as_bytes())
    rec.disconnect()


def real_runs(n: int, vs: Path | None) -> None:
    """The 12 s PID overtake without and with recording, and the floor, interleaved."""
    folder = Path(tempfile.mkdtemp())
    result = testbench.run(controller="pid", scenario="overtake", out=folder / "w.rrd")
    names, blocks = list(result.signals)[1:], list(result.blocks)

    def plain() -> None:
        testbench.run(controller="pid", scenario="overtake", record=False)

    def recorded() -> None:
        testbench.run(controller="pid", scenario="overtake", out=folder / "r.rrd")

    variants = {"without recording": plain, "with recording": recorded,
                "floor: empty recording, memory sink":
                    lambda: _empty_recording(folder / "m.rrd", True, names, blocks),
                "floor: empty recording, file sink":
                    lambda: _empty_recording(folder / "f.rrd", False, names, blocks)}
    if vs is not None:
        baseline = _recorder_of(vs)
        variants[f"with {vs}'s recorder"] = lambda: testbench.run(
            controller="pid", scenario="overtake", record=False,
            observers=[baseline(folder / "b.rrd")])
    for fn in variants.values():  # warm-up: rerun's one-time start, the reused blueprint
        fn(), fn()
    times: dict[str, list[float]] = {name: [] for name in variants}
    cpu: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(n):
        for name, fn in variants.items():
            c0, start = time.process_time(), time.perf_counter()
            fn()
            times[name].append((time.perf_counter() - start) * 1e3)
            cpu[name].append((time.process_time() - c0) * 1e3)
    print(f"real 12 s PID overtake, testbench.run in-process, {n} rounds interleaved")
    for name, ms in times.items():
        print(f"  {name:<40} {_stats(ms)}; CPU (all threads) median {np.median(cpu[name]):.2f}")
    for label, table in (("wall", times), ("CPU", cpu)):
        plain_ms = table["without recording"]
        added = [r - p for r, p in zip(table["with recording"], plain_ms)]
        ratios = [r / p for r, p in zip(table["with recording"], plain_ms)]
        floor = float(np.median(table["floor: empty recording, memory sink"]))
        print(f"  {label}: recording adds {_stats(added)} (pair by pair); ratio with / without "
              f"median {np.median(ratios):.2f} (goal 1.30); floor + 2 ms = {floor + 2:.2f} ms "
              f"against {np.median(added):.2f} ms added")
        if vs is not None:
            old = [r - p for r, p in zip(table[f"with {vs}'s recorder"], plain_ms)]
            print(f"  {label}: {vs}'s recorder adds median {np.median(old):.2f} ms; this one / "
                  f"that one, pair by pair: {np.median([a / b for a, b in zip(added, old)]):.2f}")


def sweep_points(n: int) -> None:
    """CPU per sweep point (``run_point``) without and with a kept recording, alternating."""
    from testbench.studies.sweep.study import Point
    from testbench.studies.sweep.worker import run_point

    folder = Path(tempfile.mkdtemp())
    speeds = [14.0 + 10.0 * (i % 8) / 7 for i in range(n)]

    def point(i: int, out: Path | None) -> Point:
        sets = (f"lead.v={speeds[i]}",)
        return Point(f"p{i}", i, "overtake", "mpc-sloped", sets, {}, "", None if out is None else str(out))

    for i in range(3):  # warm-up: rerun's one-time start, the blueprint, the MPC build
        run_point(point(i, None)), run_point(point(i, folder / f"w{i}.rrd"))
    cpu: dict[str, list[float]] = {"without recording": [], "with recording": []}
    for i in range(n):
        for name, out in (("without recording", None), ("with recording", folder / f"p{i}.rrd")):
            c0 = time.process_time()
            row = run_point(point(i, out))
            cpu[name].append((time.process_time() - c0) * 1e3)
            if not row.get("completed", True) or "failure_kind" in row:
                raise SystemExit(f"point {i} failed: {row.get('failure')}")
    print(f"run_point, 12 s overtake under mpc-sloped, {n} points alternating, CPU (all threads)")
    for name, ms in cpu.items():
        print(f"  {name:<20} {_stats(ms)}")
    added = [r - p for r, p in zip(cpu["with recording"], cpu["without recording"])]
    print(f"  a recording costs   {_stats(added)} (pair by pair)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-n", type=int, default=50, help="repeats (default 50)")
    parser.add_argument("--per-second", action="store_true", help="a chunk every simulated second")
    parser.add_argument("--real", action="store_true", help="the real 12 s PID run and the floor")
    parser.add_argument("--vs", type=Path, help="with --real: another checkout's recorder too")
    parser.add_argument("--sweep", action="store_true", help="per sweep point, with --keep-rrd")
    args = parser.parse_args()
    if args.sweep:
        return sweep_points(args.n)
    if args.real:
        return real_runs(args.n, args.vs)
    global _RECORDER_OPTIONS
    _RECORDER_OPTIONS = {"min_flush_wall": 0.0} if args.per_second else {}
    overtaking_trace(make_run().times)  # warm numpy

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        cold, _, cold_phases = _timed_run(folder / "cold.rrd")
        base, rec, base_cpu, rec_cpu, phases = [], [], [], [], []
        for i in range(args.n):
            wall, cpu, _ = _timed_run(None)
            base.append(wall * 1e3)
            base_cpu.append(cpu * 1e3)
            # Plain recorder for the totals; a second, wrapped one for the phase split.
            wall, cpu, _ = _timed_run(folder / f"run{i}.rrd", phases=False)
            rec.append(wall * 1e3)
            rec_cpu.append(cpu * 1e3)
            phases.append(_timed_run(folder / f"phases{i}.rrd")[2])
        size = (folder / "run0.rrd").stat().st_size

    base_ms = statistics.median(base)
    over = [r - base_ms for r in rec]
    mode = "a chunk every simulated second" if args.per_second else "default chunking"
    print(f"synthetic 12 s run, {args.n} repeats, {mode}, .rrd of {size / 1024:.0f} KiB")
    print(f"  without recording   {_stats(base)}")
    print(f"  with recording      {_stats(rec)}")
    print(f"  recording overhead  {_stats(over)}")
    cpu_over = np.median(rec_cpu) - np.median(base_cpu)
    print(f"  recording CPU time (all threads; steadier on a busy machine): median {cpu_over:.2f} ms")
    med = float(np.median(over))
    print(f"  ratio recorded / unrecorded synthetic run: {np.median(rec) / base_ms:.2f}")
    print(f"  ratio against a {REAL_RUN_MS:.0f} ms real run: {(REAL_RUN_MS + med) / REAL_RUN_MS:.2f}"
          f" (budget 1.30)")
    print("  phases (a separate, instrumented run each):")
    for name in ("start", "run", "finish"):
        vals = [getattr(p, f"{name}_s") * 1e3 for p in phases]
        print(f"    {name:<7} {_stats(vals)}")
    print(f"  first run in the process (one-time init): {(cold * 1e3) - base_ms:.1f} ms overhead "
          f"(start {cold_phases.start_s * 1e3:.1f}, run {cold_phases.run_s * 1e3:.1f}, "
          f"finish {cold_phases.finish_s * 1e3:.1f})")


if __name__ == "__main__":
    main()
