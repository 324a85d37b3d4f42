"""Requirements (issue 16): what judging the overtake scenario's five requirements (no
collision, eq. 25a-d) adds to a 12 s run, measured interleaved with the same run without
them; and the parts: the derived signals, and rtamt's evaluation through our numpy kernels
against rtamt's own interpreter on the same parsed formulas.

With ``--derived-of REV`` the derived signals are also computed by
``testbench/assembly/requirement_signals.py`` of git revision REV, interleaved, after a
check that both give the same signals (the clearance to 1e-9 m, its sign at every row).

    python benchmarks/bench_requirements.py [--repeats N] [--all-cores] [--derived-of REV]
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import sys
import time
import types
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from _stats import machine, pin_to_one_core, row  # noqa: E402

import testbench  # noqa: E402
from testbench.assembly.requirement_signals import requirement_signals  # noqa: E402
from testbench.assembly.runner import scene_geometry  # noqa: E402
from testbench.config.scenario import load_scenario  # noqa: E402
from testbench.requirements import evaluate, signals_of  # noqa: E402
from testbench.requirements.stl import _aliased, _parse, sampling_period  # noqa: E402


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def derived_of(revision: str):
    """``requirement_signals`` of ``testbench/assembly/requirement_signals.py`` at a git
    revision, loaded beside this tree's (its imports are this tree's modules)."""
    root = Path(__file__).resolve().parents[1]
    source = subprocess.run(["git", "-C", str(root), "show",
                             f"{revision}:testbench/assembly/requirement_signals.py"],
                            capture_output=True, text=True, check=True).stdout
    module = types.ModuleType(f"requirement_signals_at_{revision}")
    sys.modules[module.__name__] = module
    exec(compile(source, f"{revision}:requirement_signals.py", "exec"), module.__dict__)
    return module.requirement_signals


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--all-cores", action="store_true", help="do not pin to one core")
    parser.add_argument("--derived-of", metavar="REV",
                        help="also time the derived signals of git revision REV")
    args = parser.parse_args()
    old_derived = derived_of(args.derived_of) if args.derived_of else None
    print(f"machine: {machine()}" + ("" if args.all_cores else "; pinned to one core"))
    if not args.all_cores:
        pin_to_one_core()
    spec = load_scenario("overtake")
    bare = dataclasses.replace(spec, requirements=())
    for controller in ("pid", "mpc-sloped"):
        runs = {"with": [], "without": []}
        for s in (spec, bare):  # warm: FMU, solver, rtamt's parser
            testbench.run(controller=controller, scenario=s, record=False)
        for _ in range(args.repeats):  # interleaved, so both see the same machine
            runs["without"].append(timed(lambda: testbench.run(
                controller=controller, scenario=bare, record=False)))
            runs["with"].append(timed(lambda: testbench.run(
                controller=controller, scenario=spec, record=False)))
        print(f"\n12 s {controller} overtake, testbench.run without recording (ms)")
        print(row("without requirements (baseline)", np.array(runs["without"]), 1e3, "ms"))
        print(row("with the scenario's 5 requirements", np.array(runs["with"]), 1e3, "ms"))
        w, wo = np.median(runs["with"]), np.median(runs["without"])
        print(f"requirements add {1e3 * (w - wo):.2f} ms ({100 * (w / wo - 1):.0f} %, medians)")

    result = testbench.run(controller="pid", scenario=bare, record=False)
    wanted = {n for r in spec.requirements for n in signals_of(r)}
    geometry = scene_geometry(spec)
    derive, derive_old = [], []
    for _ in range(args.repeats):
        derive.append(timed(lambda: requirement_signals(result.signals, geometry, 0.1, wanted)))
        if old_derived is not None:
            derive_old.append(timed(lambda: old_derived(result.signals, geometry, 0.1, wanted)))
    signals = requirement_signals(result.signals, geometry, 0.1, wanted)
    if old_derived is not None:
        old = old_derived(result.signals, geometry, 0.1, wanted)
        same = (sorted(old) == sorted(signals) and np.array_equal(old["clearance"] < 0,
                                                                   signals["clearance"] < 0)
                and all(np.allclose(old[k], signals[k], rtol=0, atol=1e-9, equal_nan=True)
                        for k in signals if k != "time"))
        print(f"derived signals as {args.derived_of}'s: {'yes' if same else 'NO'}")
    ours = [timed(lambda: evaluate(spec.requirements, signals)) for _ in range(args.repeats)]
    period = sampling_period(signals["t"])

    def stock() -> None:  # rtamt's own interpreter, the same parsed formulas
        for r in spec.requirements:
            formula, aliases = _aliased(r.formula)  # rtamt's parse: the cache's has no spec
            compiled = _parse(r.formula, formula, tuple(aliases.items()))
            data = {"time": signals["t"].tolist()}
            data.update({a: signals[n].tolist() for n, a in compiled.aliases.items()})
            compiled.spec.set_sampling_period(round(period * 1e9), "ns", 0.1)
            compiled.spec.evaluate(data)

    theirs = [timed(stock) for _ in range(max(3, args.repeats // 5))]
    print("\nparts, on the PID run's trace (ms)")
    print(row("derived signals (clearance, delta_rate)", np.array(derive), 1e3, "ms"))
    if old_derived is not None:
        print(row(f"the same, {args.derived_of}'s", np.array(derive_old), 1e3, "ms"))
        print(f"derived signals vs {args.derived_of}'s: "
              f"{np.median(derive) / np.median(derive_old):.3f}x (medians)")
    print(row("5 requirements, numpy kernels", np.array(ours), 1e3, "ms"))
    print(row("5 requirements, rtamt's interpreter", np.array(theirs), 1e3, "ms"))
    print(f"kernels vs rtamt's interpreter: {np.median(theirs) / np.median(ours):.0f} x faster")


if __name__ == "__main__":
    main()
