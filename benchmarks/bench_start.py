"""The command's start (issue 15, goal 2): `testbench run --no-record`, whole process.

A = ``python -m testbench run --no-record`` (the built-in plant, overtake, its default
controller; ``--ctrl`` to choose another), B = ``python -c "import numpy, fmpy, daqp"``,
the imports any run needs. They run in turn, A B A B ..., and the ratio A/B is taken pair
by pair, so a busy spell of the shared machine hits both alike. ``--baseline DIR`` adds C,
the same command from another checkout (e.g. main, exported with ``git archive``), in the
same rotation; a second ``--baseline`` adds D. Figures: CPU seconds (user + system, the
children's own accounting, the steadiest on a shared machine) and wall seconds, median /
p95 / max, and the pair ratios.

Bytecode is written and used (``PYTHONDONTWRITEBYTECODE`` is dropped), as in an
installed tool; one warm-up round fills the caches.

    python benchmarks/bench_start.py [-n 20] [--ctrl mpc-sloped] [--baseline /tmp/main ...]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _stats import machine, stats  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


def timed(command: list[str], tree: Path | None) -> tuple[float, float]:
    """(cpu s, wall s) of one whole process; ``tree`` on PYTHONPATH, run from a temp dir."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    if tree is not None:
        env["PYTHONPATH"] = str(tree)
    start = time.perf_counter()
    process = subprocess.Popen(command, env=env, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, cwd=tree or ROOT)
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode not in (0, 3):  # 3: a requirement violated (PID's eq. (25c))
        raise SystemExit(f"{' '.join(command)} failed: {process.stderr.read().decode()}")
    process.stderr.close()
    return usage.ru_utime + usage.ru_stime, wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-n", type=int, default=20, help="rounds (default 20)")
    parser.add_argument("--ctrl", help="controller (default: the scenario's)")
    parser.add_argument("--baseline", type=Path, action="append", default=[],
                        help="another checkout to time as C (repeat: D)")
    options = parser.parse_args()
    run = [sys.executable, "-m", "testbench", "run", "--no-record"]
    if options.ctrl:
        run += ["--ctrl", options.ctrl]
    commands = {"A testbench run --no-record": (run, ROOT),
                "B python -c 'import numpy, fmpy, daqp'":
                    ([sys.executable, "-c", "import numpy, fmpy, daqp"], None)}
    for letter, tree in zip("CD", options.baseline):
        commands[f"{letter} the same, {tree.name}"] = (run, tree.resolve())
    figures: dict[str, list[tuple[float, float]]] = {name: [] for name in commands}
    for round_ in range(options.n + 1):
        for name, (command, tree) in commands.items():
            figure = timed(command, tree)
            if round_:  # round 0 is the warm-up: bytecode and page caches
                figures[name].append(figure)
    print(f"# {machine()}, {options.n} rounds, controller {options.ctrl or 'scenario default'}")
    print(f"{'':<40} {'cpu median / p95 / max (ms)':>30} {'wall median / p95 / max (ms)':>30}")
    for name, values in figures.items():
        cpu, wall = np.array(values).T
        print(f"{name:<40} {'%7.1f %7.1f %7.1f' % stats(cpu, 1e3):>30} "
              f"{'%7.1f %7.1f %7.1f' % stats(wall, 1e3):>30}")
    b = np.array(figures["B python -c 'import numpy, fmpy, daqp'"]).T
    for name, values in figures.items():
        if name.startswith("B"):
            continue
        ratio = np.array(values).T / b
        print(f"{name[0]}/B pair by pair {'':<23} {'%7.2f %7.2f %7.2f' % stats(ratio[0]):>30} "
              f"{'%7.2f %7.2f %7.2f' % stats(ratio[1]):>30}")
    a = np.array(figures["A testbench run --no-record"]).T
    for name, values in figures.items():
        if name[0] in "CD":
            ratio = a / np.array(values).T
            print(f"A/{name[0]} pair by pair {'':<23} {'%7.2f %7.2f %7.2f' % stats(ratio[0]):>30} "
                  f"{'%7.2f %7.2f %7.2f' % stats(ratio[1]):>30}")


if __name__ == "__main__":
    main()
