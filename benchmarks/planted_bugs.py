"""The eight bugs issue 13 found uncaught, put back one at a time: each must fail its tests.

Each bug is a one-line change a reviewer could miss; the suite missed all eight before issue
13. For each, the committed tree is exported (``git archive HEAD``) into a scratch folder, the
bug is written into that copy, and the tests named for it are run there (``-n 0``, their own
FMU cache); a bug whose tests all pass is reported MISSED and the script exits 1. The
checkout itself is never modified.

    python benchmarks/planted_bugs.py            # all eight, ~1-3 min
    python benchmarks/planted_bugs.py lead-y     # some of them

Not part of CI (it runs the suite's slowest fixture, the reduced reproduction, once).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


@dataclass(frozen=True)
class PlantedBug:
    """A bug of the issue: the text replaced in one file, and the tests that must catch it."""

    name: str
    what: str
    file: str
    old: str
    new: str
    tests: tuple[str, ...]


BUGS: tuple[PlantedBug, ...] = (
    PlantedBug("sensor-copy", "with a sensor fault, block outputs not copied into what later "
               "blocks of the tick read", "testbench/master/algorithm.py",
               "            if sensed:\n                seen[port.output_idx] = out\n",
               "            pass\n",
               ("tests/test_master_exact.py::test_a_block_listed_first_feeds_the_next_in_the_"
                "same_tick_even_under_a_sensor_fault",
                "tests/test_faults.py::test_a_zero_size_fault_reproduces_the_fault_free_run_bit_"
                "for_bit")),
    PlantedBug("anti-windup", "the PID's anti-windup removed", "controllers/pid.py",
               "if delta == unsat or (unsat > 0) != (error > 0):", "if True:",
               ("tests/test_pid_exact.py::test_the_pid_follows_the_hand_computed_sequence_with_"
                "anti_windup",
                "tests/test_pid.py::test_commands_and_integral_follow_the_hand_computed_sequence")),
    PlantedBug("mpc-friction", "road.friction not passed to the MPC",
               "testbench/config/scenario.py", '"friction": s.road.friction,', '"friction": 0.8,',
               ("tests/test_overrides_reach.py::test_friction_sets_the_mpcs_safety_distance_and_"
                "keeps_it_in_the_passing_lane",)),
    PlantedBug("pid-reference-friction", "the PID's overtake reference ignoring road.friction",
               "testbench/assembly/registry.py",
               "greibe_distance(scenario.ego_speed, scenario.road.friction)",
               "greibe_distance(scenario.ego_speed, 0.8)",
               ("tests/test_overrides_reach.py::test_friction_sets_when_the_pids_overtake_"
                "reference_returns",)),
    PlantedBug("lead-y", "a lead.y override ignored", "testbench/assembly/runner.py",
               "y0=lead.y,", "y0=2.5,",
               ("tests/test_overrides_reach.py::test_lead_y_places_the_lead_car",)),
    PlantedBug("theta0", "the C bicycle ignoring theta0", "models/kinematic_bicycle/model.c",
               "m->values[VR_THETA] = m->values[VR_THETA0];", "m->values[VR_THETA] = 0.0;",
               ("tests/test_overrides_reach.py::test_constant_steering_drives_the_analytic_"
                "circle_from_any_start",)),
    PlantedBug("lane-tolerance", "the lane-change time's tolerance widened from 5 % to 50 % of "
               "a lane", "testbench/assembly/metrics.py", "<= 0.05 * lane_width",
               "<= 0.5 * lane_width",
               ("tests/test_metrics_exact.py::test_the_lane_change_time_is_the_first_row_within_"
                "5_percent_of_a_lane",
                "tests/test_metrics.py::test_summary_figures_of_a_synthetic_trace")),
    PlantedBug("claim-inverted", "a non-structural reproduction claim (F10-some-oscillation) "
               "with its condition inverted", "testbench/studies/reproduce/claims_fig10.py",
               '*verdict(ok, "they approach monotonically")',
               '*verdict(not ok, "they approach monotonically")',
               ("tests/test_reproduce.py::test_every_claim_has_its_golden_verdict_and_figures",)),
)
BY_NAME = {b.name: b for b in BUGS}


def _export(into: Path) -> None:
    archive = subprocess.run(["git", "archive", "HEAD"], cwd=ROOT, check=True,
                             capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)


def _plant(tree: Path, bug: PlantedBug) -> None:
    path = tree / bug.file
    text = path.read_text()
    if text.count(bug.old) != 1:
        raise SystemExit(f"planted_bugs.py: {bug.name}: the text to replace is not found once in "
                         f"{bug.file}; update BUGS to the code")
    path.write_text(text.replace(bug.old, bug.new))


def _failing_tests(tree: Path, bug: PlantedBug, cache: Path) -> list[str]:
    """The bug's tests that fail in the planted tree (one pytest run per test)."""
    env = {**os.environ, "PYTHONPATH": str(tree), "TESTBENCH_CACHE_DIR": str(cache)}
    failing = []
    for test in bug.tests:
        run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                              "-n", "0", "-x", test], cwd=tree, env=env, capture_output=True)
        if run.returncode == 1:  # 1: tests failed (5 would be: none collected)
            failing.append(test)
        elif run.returncode != 0:
            raise SystemExit(f"planted_bugs.py: {bug.name}: pytest exited {run.returncode} on "
                             f"{test}:\n{run.stdout.decode()[-2000:]}")
    return failing


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("bugs", nargs="*", help=f"of {', '.join(BY_NAME)} (default: all)")
    args = parser.parse_args(argv)
    unknown = [b for b in args.bugs if b not in BY_NAME]
    if unknown:
        parser.error(f"unknown bug {unknown[0]!r}: use one of {', '.join(BY_NAME)}")
    missed = 0
    with tempfile.TemporaryDirectory(prefix="planted-bugs-") as scratch:
        cache = Path(scratch) / "cache"
        for bug in (BY_NAME[b] for b in args.bugs) if args.bugs else BUGS:
            tree = Path(scratch) / bug.name
            tree.mkdir()
            _export(tree)
            _plant(tree, bug)
            start = time.monotonic()
            failing = _failing_tests(tree, bug, cache)
            took = time.monotonic() - start
            caught = "caught" if failing else "MISSED"
            missed += not failing
            print(f"{bug.name:24s} {caught} by {len(failing)} of {len(bug.tests)} tests "
                  f"({took:.0f} s): {bug.what}", flush=True)
            for test in failing:
                print(f"    {test}")
    return 1 if missed else 0


if __name__ == "__main__":
    sys.exit(main())
