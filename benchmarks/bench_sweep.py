"""Sweep figures: runs per second on 1 and 2 workers, local process pool and Dask.

Run: python benchmarks/bench_sweep.py [--repeats N] [--lead-speeds N] [--controllers A,B]
     [--executors inline,local,dask] [--keep-rrd] [--vs OTHER_CHECKOUT [--cpu]]

The fixed set: the 12 s overtake under PID and mpc-sloped, lead speed x gap grid (64 runs
by default), through ``testbench.studies.sweep.run_study`` into a fresh table each time, exactly
as ``testbench sweep`` runs them (the parent's checks, table writes and progress
bookkeeping included). Every executor is started and warmed up by one untimed sweep; then
``--repeats`` rounds, each a timed sweep on every executor in turn (interleaved, so a
busy spell of the shared machine hits all alike), timed from the first dispatch to the
last row written; the median is reported, and the 2-vs-1 ratio of each round. Also: the
per-run wall time inside the worker (median / p95 / max), the bound those per-run times
set on the speedup, the cost of a full check of one point in the parent and of a table
rewrite, and a free-core check (how many cores two busy processes got) before each round.

``--controllers mpc-sloped --executors local,dask --vs /tmp/main`` compares this checkout
with another (issue 15: runs/s at least 2 x main's), one child process per checkout and
round, in turn; ``--keep-rrd`` records every run, for the cost of a recording in a sweep.
With ``--cpu`` each child instead runs the points in its own process (``run_point``, as a
worker does, after 4 to warm up) and reports the CPU time per point (process time, median):
the figure a loaded machine still measures, where runs/s of a pool also count the waits
for a core.

Goal (issue 5): 2 workers at least 1.8 x the runs/s of 1 worker. The machine has 2 cores
and is shared: the parent process (and Dask's scheduler in it) competes with 2 workers.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _stats import machine, stats  # noqa: E402

from testbench.studies.sweep import SweepSettings, load_study, read_table, run_study  # noqa: E402
from testbench.studies.sweep.executors import DaskExecutor, InlineExecutor, LocalExecutor  # noqa: E402
from testbench.studies.sweep.study import check_points  # noqa: E402
from testbench.studies.sweep.table import ResultTable  # noqa: E402


FREE = 1.85
"""Free-core check from which a round counts as run with both cores free."""


def study_file(directory: Path, lead_speeds: int, controllers: list[str]) -> Path:
    speeds = ", ".join(f"{v:.1f}" for v in np.linspace(14.0, 24.0, lead_speeds))
    path = directory / "bench.toml"
    names = ", ".join(f'"{c}"' for c in controllers)
    path.write_text(f'scenario = "overtake"\ncontrollers = [{names}]\n'
                    f'[grid]\n"lead.v" = [{speeds}]\n"lead.gap" = [35.0, 45.0, 55.0, 65.0]\n')
    return path


def timed_sweep(executor, study: Path, table: Path, keep_rrd: bool = False
                ) -> tuple[float, list[float], int, float]:
    """One sweep into a fresh table: runs/s, per-run seconds, table writes and their time."""
    result = run_study(study, SweepSettings(table=table, progress=False, keep_rrd=keep_rrd),
                       executor=executor)
    if result.failed:
        raise SystemExit(f"{len(result.failed)} runs failed: the benchmark needs all")
    per_run = [r["elapsed_s"] for r in read_table(table).to_pylist()]
    table.unlink()
    shutil.rmtree(table.with_name(f"{table.stem}-runs"), ignore_errors=True)
    return result.runs_per_second, per_run, result.writes, result.write_time


def table_rewrite_ms(study: Path, directory: Path, template: dict, rows: int = 1000) -> float:
    """One atomic rewrite of a table of ``rows`` copies of a real row (ms)."""
    columns = load_study(study).parameter_columns()
    table = ResultTable(directory / "rewrite.parquet", columns)
    for i in range(rows):
        table.rows[f"{i:016x}"] = {**template, "point_id": f"{i:016x}"}
    times = []
    for _ in range(5):
        start = time.perf_counter()
        table.write()
        times.append(time.perf_counter() - start)
    return float(np.median(times)) * 1e3


def _spin(seconds: float) -> int:
    """Pure-Python work for ``seconds``; the number of loop iterations done."""
    end = time.perf_counter() + seconds
    n = 0
    while time.perf_counter() < end:
        n += 1
    return n


def free_cores(seconds: float = 0.5) -> float:
    """How many cores two busy processes got: their work over one alone's (2.0 = two free).

    The machine is shared: this says whether a 2-worker figure could reach 2 x at all.
    """
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(2) as pool:
        pool.map(_spin, [0.05, 0.05])
        one = pool.apply(_spin, (seconds,))
        two = sum(pool.map(_spin, [seconds, seconds], chunksize=1))
    return two / one


EXECUTORS = ("inline", "local", "dask")


def make_executors(kinds: list[str]) -> dict:
    configs: dict = {}
    if "inline" in kinds:
        configs["in-process", 0] = InlineExecutor()
    if "local" in kinds:
        configs.update({("local pool", n): LocalExecutor(n) for n in (1, 2)})
    if "dask" in kinds:
        configs.update({("dask", n): DaskExecutor("local", n) for n in (1, 2)})
    return configs


def measure(args, directory: Path, study: Path, report: bool = True) -> dict:
    """Start and warm up every executor, then ``args.repeats`` interleaved timed rounds."""
    configs = make_executors(args.executors)
    results: dict = {key: {"rates": [], "per_run": [], "writes": []} for key in configs}
    cores = []
    try:
        for key, executor in configs.items():  # start and warm up every executor
            started = time.perf_counter()
            executor.start()
            results[key]["startup"] = time.perf_counter() - started
            warm = directory / f"warm-{key[0]}-{key[1]}.parquet"
            # With --keep-rrd too: the first recording in a worker imports rerun (~0.1-0.3 s).
            run_study(study, SweepSettings(table=warm, progress=False, keep_rrd=args.keep_rrd),
                      executor=executor)
            results[key]["template"] = read_table(warm).to_pylist()[0]
        for k in range(args.repeats):  # interleaved, so a busy spell hits all alike
            if report:
                cores.append(free_cores(0.3))
            for key, executor in configs.items():
                rate, per_run, writes, write_time = timed_sweep(
                    executor, study, directory / f"timed-{k}.parquet", args.keep_rrd)
                results[key]["rates"].append(rate)
                results[key]["per_run"].extend(per_run)
                results[key]["writes"].append((writes, write_time))
    finally:
        for executor in configs.values():
            executor.close()
    results["cores"] = cores
    return results


def report(results: dict, args, directory: Path, study: Path, check_ms: float) -> None:
    cores = results.pop("cores")
    template = next(iter(results.values()))["template"]
    for (name, n), r in results.items():
        rates = np.array(r["rates"])
        med, p95, mx = stats(np.array(r["per_run"]), 1e3)
        writes = np.mean([w for w, _ in r["writes"]])
        write_ms = np.mean([t for _, t in r["writes"]]) * 1e3
        print(f"{name:<10} {n} worker(s): {np.median(rates):6.1f} runs/s "
              f"(min {rates.min():.1f}, max {rates.max():.1f}); start-up "
              f"{r['startup']:.2f} s; per run median {med:.1f} p95 {p95:.1f} max "
              f"{mx:.1f} ms; table {writes:.0f} writes, {write_ms:.1f} ms per sweep")
    print()
    clean = np.array(cores) >= FREE
    for name in ("local pool", "dask"):
        if (name, 1) not in results:
            continue
        one, two = (np.array(results[name, n]["rates"]) for n in (1, 2))
        ratio = np.median(two) / np.median(one)
        per_round = two / one
        print(f"{name:<10} speedup 2 vs 1 workers: {ratio:.2f} x of the medians (rounds: "
              f"{', '.join(f'{x:.2f}' for x in per_round)})")
        # Two runs side by side each take longer than one alone (shared caches and
        # memory, the other tenants): no executor can beat 2 x that ratio.
        bound = 2 * np.median(results[name, 1]["per_run"]) / np.median(
            results[name, 2]["per_run"])
        print(f"{'':<10} bound from the per-run times, 2 x median(1 worker) / median(2 "
              f"workers): {bound:.2f} x; the executor reaches {ratio / bound:.0%} of it")
        if clean.any():
            calm = float(np.median(per_round[clean]))
            verdict = "meets" if calm >= 1.8 else "misses"
            print(f"{'':<10} in the {clean.sum()} round(s) that began with both cores free: "
                  f"{calm:.2f} x ({verdict} the 1.8 x goal)")
    print(f"free cores before each round: {', '.join(f'{c:.2f}' for c in cores)} "
          f"(a round counts as free from {FREE})")
    print(f"free-core check after: {free_cores():.2f} cores")
    print(f"\nfull check of a point in the parent (--dry-run does it for every point; a "
          f"sweep for one per controller and plant): {check_ms:.2f} ms")
    print(f"table rewrite, 1000 rows: {table_rewrite_ms(study, directory, template):.1f} ms")


def cpu_per_point(study: Path, keep_rrd: bool, directory: Path) -> float:
    """Median CPU time (s) of ``run_point`` over the study's points, in this process."""
    from testbench.studies.sweep.worker import run_point, warm_up

    points = load_study(study).points()
    if keep_rrd:
        points = [dataclasses.replace(p, out=str(directory / f"{p.point_id}.rrd"))
                  for p in points]
    warm_up()
    for point in points[:4]:
        run_point(point)
    spans = []
    for point in points:
        start = time.process_time()
        run_point(point)
        spans.append(time.process_time() - start)
    return float(np.median(spans))


def versus(args) -> None:
    """This checkout against ``args.vs``, round by round: each round one ``--one-round``
    child per checkout (in turn, its own executors warmed up), runs/s of each executor."""
    trees = {"this": Path(__file__).resolve().parent.parent, "vs": args.vs.resolve()}
    rates: dict = {}
    for k in range(args.repeats):
        for tree_name, tree in (trees.items() if k % 2 == 0 else reversed(trees.items())):
            env = {**os.environ, "PYTHONPATH": str(tree)}
            command = [sys.executable, __file__, "--one-round", "--lead-speeds",
                       str(args.lead_speeds), "--controllers", ",".join(args.controllers),
                       "--executors", ",".join(args.executors)] + (
                ["--keep-rrd"] if args.keep_rrd else []) + (["--cpu"] if args.cpu else [])
            out = subprocess.run(command, env=env, cwd=tree, capture_output=True, text=True)
            if out.returncode != 0:
                raise SystemExit(f"{tree}: {out.stderr}")
            for key, rate in json.loads(out.stdout.splitlines()[-1]).items():
                rates.setdefault(key, {}).setdefault(tree_name, []).append(rate)
    runs = 4 * args.lead_speeds * len(args.controllers)
    print(f"sweep throughput, this checkout vs {args.vs}: {runs} runs (12 s overtake, "
          f"{', '.join(args.controllers)}){', --keep-rrd' if args.keep_rrd else ''}, "
          f"{args.repeats} rounds in turn; {machine()}")
    for key, by_tree in rates.items():
        this, vs = np.array(by_tree["this"]), np.array(by_tree["vs"])
        if args.cpu:  # CPU ms per point: the ratio is vs / this (runs per CPU second)
            print(f"CPU per point, in one process: this {np.median(this):.2f} ms (min "
                  f"{this.min():.2f}, max {this.max():.2f}), vs {np.median(vs):.2f} (min "
                  f"{vs.min():.2f}, max {vs.max():.2f}); vs / this, of the medians "
                  f"{np.median(vs) / np.median(this):.2f}, round by round "
                  f"{', '.join(f'{x:.2f}' for x in vs / this)}")
            continue
        print(f"{key:<14} this {np.median(this):6.1f} runs/s (min {this.min():.1f}, max "
              f"{this.max():.1f}), vs {np.median(vs):6.1f} (min {vs.min():.1f}, max "
              f"{vs.max():.1f}); ratio of medians {np.median(this) / np.median(vs):.2f}, "
              f"round by round {', '.join(f'{x:.2f}' for x in this / vs)}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=8, help="timed rounds")
    parser.add_argument("--lead-speeds", type=int, default=8,
                        help="lead speeds of the grid (runs = 4 x this x controllers)")
    parser.add_argument("--controllers", default="pid,mpc-sloped",
                        type=lambda text: text.split(","), help="comma-separated (pid,mpc-sloped)")
    parser.add_argument("--executors", default=",".join(EXECUTORS),
                        type=lambda text: text.split(","), help="of inline,local,dask (all)")
    parser.add_argument("--keep-rrd", action="store_true", help="record every run (--keep-rrd)")
    parser.add_argument("--vs", type=Path, help="another checkout to compare, round by round")
    parser.add_argument("--cpu", action="store_true",
                        help="with --vs: CPU time per point in one process, not runs/s")
    parser.add_argument("--one-round", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.vs is not None:
        return versus(args)

    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        study = study_file(directory, args.lead_speeds, args.controllers)
        if args.one_round and args.cpu:  # a child of --vs --cpu: ms of CPU per point
            print(json.dumps({"cpu": 1e3 * cpu_per_point(study, args.keep_rrd, directory)}))
            return
        if args.one_round:  # a child of --vs: one warmed-up round, runs/s as JSON
            args.repeats = 1
            results = measure(args, directory, study, report=False)
            results.pop("cores")
            print(json.dumps({f"{name} {n}": r["rates"][0] for (name, n), r in results.items()}))
            return
        points = load_study(study).points()
        start = time.perf_counter()
        check_points(load_study(study), points)
        check_ms = (time.perf_counter() - start) / len(points) * 1e3

        print(f"sweep benchmark: {len(points)} runs (12 s overtake, "
              f"{', '.join(args.controllers)}){', --keep-rrd' if args.keep_rrd else ''}, "
              f"{args.repeats} rounds; {machine()}")
        print(f"the machine is shared and noisy; free-core check before: two busy processes "
              f"got {free_cores():.2f} cores (2.00 = both free)\n")
        report(measure(args, directory, study), args, directory, study, check_ms)


if __name__ == "__main__":
    main()
