"""Mutation testing of the core with mutmut, in bounded time on a small shared machine.

Each module group (GROUPS below) is mutated in a scratch copy of the tree under
``build/mutation/<group>/`` against only the fast test files that exercise it; mutmut then
runs, for each mutant, just the tests that cover the mutated function. One worker, under
``nice``, a CPU-time limit per mutant and a wall-clock budget per invocation: interrupted
runs resume where they stopped (mutmut keeps every verdict in ``mutants/*.meta``).

    pip install -e '.[mutation]'
    python benchmarks/mutation.py                   # every group, in priority order
    python benchmarks/mutation.py metrics master    # some groups
    python benchmarks/mutation.py --budget 1800     # stop after 30 min (resume later)
    python benchmarks/mutation.py --retest metrics  # re-run the survivors after adding tests
    python benchmarks/mutation.py --report          # only rewrite the results file

Writes ``benchmarks/mutation-results.md``: the score per group and every survivor (file,
line, the mutation), with the survivors judged equivalent (``mutation_equivalent.toml``)
listed apart with their reason. A group with no mutation state in this checkout keeps the
row and survivor lines the file already holds (another checkout ran it). Not part of CI.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRATCH = ROOT / "build" / "mutation"
RESULTS = ROOT / "benchmarks" / "mutation-results.md"
EQUIVALENT = ROOT / "benchmarks" / "mutation_equivalent.toml"


@dataclass(frozen=True)
class Group:
    """Modules mutated together and the fast test files that exercise them."""

    name: str
    modules: tuple[str, ...]
    tests: tuple[str, ...]


# Priority order: the master, metrics, faults, PID, configuration, then the rest. Tests that
# run the CLI in a subprocess are left out: mutmut cannot see what a child process covers.
GROUPS: tuple[Group, ...] = (
    Group("master", ("testbench/master/algorithm.py", "testbench/master/connections.py",
                     "testbench/master/feedthrough.py", "testbench/master/trace.py"),
          ("tests/test_master_exact.py", "tests/test_scheduler.py", "tests/test_golden.py",
           "tests/test_fast_loop.py")),
    Group("metrics", ("testbench/assembly/metrics.py", "testbench/assembly/clearance.py"),
          ("tests/test_metrics_exact.py", "tests/test_clearance_exact.py", "tests/test_metrics.py",
           "tests/test_summary_speed_equivalence.py", "tests/test_reproduce_measures.py")),
    Group("faults", ("testbench/config/faults.py", "testbench/master/fault_stages.py"),
          ("tests/test_faults_exact.py", "tests/test_master_exact.py")),
    Group("pid", ("controllers/pid.py", "controllers/reference.py"),
          ("tests/test_pid_exact.py", "tests/test_scheduler.py", "tests/test_golden.py")),
    Group("config", ("testbench/config/scenario.py", "testbench/core/tables.py"),
          ("tests/test_config_exact.py", "tests/test_scenario.py", "tests/test_bad_scenarios.py",
           "tests/test_fuzz.py")),
    # The DAQP formulations and their settings (casadi_solvers.py is the next group). Exact
    # tests against hand values and the uncondensed reference (tests/oracles), plus the
    # bit-identical goldens.
    Group("mpc", ("controllers/mpc/qp.py", "controllers/mpc/elliptical.py",
                  "controllers/mpc/mixed_integer.py", "controllers/mpc/prediction.py",
                  "controllers/mpc/ocp.py", "controllers/mpc/dynamic.py",
                  "controllers/mpc/lane_change.py", "controllers/mpc/settings.py",
                  "controllers/mpc/__init__.py"),
          ("tests/test_mpc_exact.py", "tests/test_mpc_qp.py", "tests/test_mpc_settings.py",
           "tests/test_mpc_elliptical.py", "tests/test_mpc_fallback.py", "tests/test_golden.py",
           "tests/test_diagnostic_arrays.py")),
    # The same formulations solved by ipopt/bonmin through CasADi: its own group, as its
    # tests are slower (each ipopt/bonmin call costs ms); the exact tests build its problem's
    # pieces by hand for a small horizon.
    Group("casadi", ("controllers/mpc/casadi_solvers.py",),
          ("tests/test_mpc_casadi_exact.py", "tests/test_mpc_casadi.py",
           "tests/test_mpc_exact.py")),
    Group("binding", ("testbench/fmi/binding.py", "testbench/assembly/plant_roles.py"),
          ("tests/test_binding_exact.py", "tests/test_fmu_plant.py", "tests/test_ssp.py",
           "tests/test_system.py", "tests/test_run.py")),
    Group("recorder", ("testbench/recording/recorder.py",),
          ("tests/test_recording_exact.py", "tests/test_recording.py", "tests/test_determinism.py")),
    Group("models", ("models/kinematic_bicycle/twin.py", "models/dynamic_single_track/twin.py",
                     "models/steering_actuator/twin.py", "models/lead_vehicle.py",
                     "models/stepping.py"),
          ("tests/test_models_exact.py", "tests/test_fmu_plant.py", "tests/test_actuator.py",
           "tests/test_dynamic_single_track.py", "tests/test_golden.py")),
)
BY_NAME = {g.name: g for g in GROUPS}


def _status(code: int | None) -> str:
    """mutmut's verdict for an exit code; the suite dying by a signal (a segfault, or an
    abort: DAQP given rows it cannot hold) is a kill."""
    from mutmut.stats import status_by_exit_code

    status = status_by_exit_code[code]
    if status == "segfault" or (status == "suspicious" and code is not None and code < 0):
        return "killed"
    return status


def _tracked_files() -> list[str]:
    out = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT,
                         check=True, capture_output=True, text=True).stdout
    return [line for line in out.splitlines() if (ROOT / line).is_file()]


def _sync(group: Group, workdir: Path) -> None:
    """Copy the tree into the scratch dir (changed files only) and write mutmut's config."""
    for rel in _tracked_files():
        src, dst = ROOT / rel, workdir / rel
        if not dst.exists() or dst.read_bytes() != src.read_bytes():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    modules = sorted({str(p.relative_to(ROOT)) for m in group.modules for p in ROOT.glob(m)
                      if p.name != "__init__.py" or p.stat().st_size > 0})
    tests = [t for t in group.tests if (ROOT / t).exists()]
    config = "\n".join([
        "", "[tool.mutmut]",
        'source_paths = ["testbench", "controllers", "models"]',
        f"only_mutate = {json.dumps(modules)}",
        f"pytest_add_cli_args_test_selection = {json.dumps(tests)}",
        'also_copy = ["README.md", "examples", "benchmarks"]',
        'pytest_add_cli_args = ["-p", "no:cacheprovider", "-n", "0", "-q"]',
        # CPU-seconds limit per mutant: (tests' time + 1 s) x 2 x multiplier.
        "timeout_multiplier = 5.0",
        "use_git_change_detection = false",
        # Children forked from a server that never ran a test: rerun's threads are not
        # fork-safe, and a recording test in a forked test process can hang.
        'process_isolation = "forkserver"', ""])
    (workdir / "pyproject.toml").write_text((ROOT / "pyproject.toml").read_text() + config)


# mutmut's fork-server runner hands a mutant's tests to pytest in set order; its plain fork
# runner sorts them fastest first, which is what makes a kill cheap. Same here.
_FAST_FIRST = """
import sys
from mutmut.__main__ import cli
from mutmut.state import state
from mutmut.workers.isolation import ForkServerRunner
submit = ForkServerRunner.submit
def fast_first(self, name, tests, *args):
    return submit(self, name, sorted(tests, key=lambda t: state().duration_by_test[t]), *args)
ForkServerRunner.submit = fast_first
sys.argv[0] = "mutmut"
cli()
"""


def _mutmut(workdir: Path, args: list[str], deadline: float, niceness: int) -> bool:
    """Run mutmut under nice until it ends or the deadline; True if it finished."""
    cmd = ["nice", "-n", str(niceness), sys.executable, "-c", _FAST_FIRST, *args]
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}  # mutmut sets the path
    with open(workdir / "mutmut.log", "a") as log:
        proc = subprocess.Popen(cmd, cwd=workdir, stdout=log, stderr=subprocess.STDOUT,
                                env=env, start_new_session=True)
        try:
            proc.wait(timeout=max(1.0, deadline - time.monotonic()))
            return True
        except subprocess.TimeoutExpired:
            # every verdict so far is already in mutants/*.meta: stop the whole group
            for sig, grace in ((signal.SIGINT, 20), (signal.SIGTERM, 10), (signal.SIGKILL, 0)):
                os.killpg(proc.pid, sig)
                try:
                    proc.wait(timeout=grace or None)
                    break
                except subprocess.TimeoutExpired:
                    continue
            return False


def _exit_codes(workdir: Path) -> dict[str, int | None]:
    codes: dict[str, int | None] = {}
    for meta in (workdir / "mutants").rglob("*.py.meta"):
        codes.update(json.loads(meta.read_text())["exit_code_by_key"])
    return codes


def run_group(group: Group, deadline: float, retest: bool, niceness: int) -> None:
    workdir = SCRATCH / group.name
    workdir.mkdir(parents=True, exist_ok=True)
    _sync(group, workdir)
    names: list[str] = []
    if retest:
        # New tests are unknown to the recorded coverage: collect it again, re-run survivors.
        (workdir / "mutants" / "mutmut-stats.json").unlink(missing_ok=True)
        # Those judged equivalent cannot be killed: re-running them costs their whole tests.
        known = _equivalents()
        names = [n for n, c in _exit_codes(workdir).items()
                 if _status(c) in ("survived", "no tests")
                 and not _equivalent_reason(_survivor(group, workdir, n, _status(c)), known)]
        if not names:
            return
    start = time.monotonic()
    done = _mutmut(workdir, ["run", "--max-children", "1", *names], deadline, niceness)
    took = time.monotonic() - start
    with open(workdir / "timing.json", "a") as f:
        f.write(json.dumps({"seconds": round(took), "finished": done, "retest": retest}) + "\n")
    print(f"{group.name}: {'done' if done else 'stopped at the budget'} in {took:.0f} s",
          flush=True)


@dataclass
class Survivor:
    group: str
    name: str
    file: str
    line: int
    removed: str
    added: str
    status: str
    reason: str = ""


def _diff(workdir: Path, name: str) -> tuple[str, str, str]:
    out = subprocess.run([sys.executable, "-m", "mutmut", "show", name], cwd=workdir,
                         capture_output=True, text=True).stdout
    lines = out.splitlines()
    path = next((l[4:] for l in lines if l.startswith("--- ")), "?")
    removed = "\n".join(l[1:] for l in lines if l.startswith("-") and not l.startswith("---"))
    added = "\n".join(l[1:] for l in lines if l.startswith("+") and not l.startswith("+++"))
    return path, removed, added


def _survivor(group: Group, workdir: Path, name: str, status: str) -> Survivor:
    path, removed, added = _diff(workdir, name)
    return Survivor(group.name, name, path, _line_of(ROOT / path, name, removed), removed, added,
                    status)


def _line_of(path: Path, name: str, removed: str) -> int:
    """Line of the mutated statement in the original source (its function's, if unclear)."""
    func = re.sub(r"__mutmut_\d+$", "", name.rsplit(".", 1)[-1])
    func = func.split("ǁ")[-1] if "ǁ" in func else func.removeprefix("x_")
    text = path.read_text().splitlines()
    start = next((i for i, l in enumerate(text) if re.match(rf"\s*(async )?def {func}\(", l)), 0)
    first = removed.splitlines()[0] if removed else ""
    for i in range(start, len(text)):
        if first and text[i] == first:
            return i + 1
    return start + 1


def _equivalents() -> list[dict]:
    if not EQUIVALENT.exists():
        return []
    return tomllib.loads(EQUIVALENT.read_text()).get("equivalent", [])


def _equivalent_reason(s: Survivor, known: list[dict]) -> str:
    for e in known:
        if (e["file"] == s.file and e["removed"].strip() == s.removed.strip()
                and e["added"].strip() == s.added.strip()):
            return e["reason"]
    return ""


def _owner(file: str) -> str:
    """The group whose modules hold this file."""
    return next((g.name for g in GROUPS for m in g.modules if Path(file).match(m)), "")


def _kept_from_last_report() -> tuple[dict[str, str], dict[str, list[str]]]:
    """The last report's table rows and survivor lines (by section), per group: a group with
    no mutation state here (another checkout ran it) keeps what was written of it."""
    rows: dict[str, str] = {}
    lines: dict[str, list[str]] = {}
    if not RESULTS.exists():
        return rows, lines
    section = ""
    for line in RESULTS.read_text().splitlines():
        if line.startswith("## "):
            section = line
        elif line.startswith("| ") and line.split(" | ")[0][2:] in BY_NAME:
            rows[line.split(" | ")[0][2:]] = line
        elif line.startswith("- ") and section:
            group = _owner(line[2:].split(":", 1)[0])
            lines.setdefault(group, []).append(f"{section}\n{line}")
    return rows, lines


def report() -> None:
    known = _equivalents()
    kept_rows, kept_lines = _kept_from_last_report()
    rows, survivors, kept = [], [], []
    for group in GROUPS:
        workdir = SCRATCH / group.name
        codes = _exit_codes(workdir) if (workdir / "mutants").exists() else {}
        if not codes and group.name in kept_rows:
            rows.append(kept_rows[group.name])
            kept += kept_lines.get(group.name, [])
            continue
        counts: dict[str, int] = {}
        for name, code in sorted(codes.items()):
            status = _status(code)
            if status in ("survived", "no tests", "suspicious", "skipped"):
                s = _survivor(group, workdir, name, status)
                s.reason = _equivalent_reason(s, known)
                if s.reason:
                    status = "equivalent"
                survivors.append(s)
            counts[status] = counts.get(status, 0) + 1
        rows.append((group, counts, _timing(workdir)))
    RESULTS.write_text(_markdown(rows, survivors, kept))
    print(f"wrote {RESULTS.relative_to(ROOT)}")


def _timing(workdir: Path) -> int:
    f = workdir / "timing.json"
    return sum(json.loads(l)["seconds"] for l in f.read_text().splitlines()) if f.exists() else 0


def _markdown(rows, survivors: list[Survivor], kept: list[str]) -> str:
    """The results file; ``rows`` holds a group's counts, or its row kept as written."""
    out = ["# Mutation testing: results", "",
           "Written by `python benchmarks/mutation.py` (mutmut 3). Score = (killed + timeout) /",
           "(mutants - equivalent); a mutant no selected test reaches counts as a survivor.", "",
           "| group | modules | mutants | killed | timeout | survived | no tests | equivalent "
           "| not checked | score | run time |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        if isinstance(row, str):
            out.append(row)
            continue
        group, c, seconds = row
        total = sum(c.values())
        if not total:
            out.append(f"| {group.name} | {', '.join(group.modules)} | not run | | | | | | | | |")
            continue
        killed = c.get("killed", 0) + c.get("timeout", 0)
        judged = total - c.get("equivalent", 0) - c.get("not checked", 0)
        score = f"{100 * killed / judged:.1f} %" if judged else "-"
        out.append(f"| {group.name} | {', '.join(group.modules)} | {total} | "
                   f"{c.get('killed', 0)} | {c.get('timeout', 0)} | {c.get('survived', 0)} | "
                   f"{c.get('no tests', 0)} | {c.get('equivalent', 0)} | "
                   f"{c.get('not checked', 0)} | {score} | {seconds // 60} min |")
    for title, keep in (("Survivors", lambda s: not s.reason),
                        ("Equivalent mutants (not counted)", lambda s: bool(s.reason))):
        out += ["", f"## {title}", ""]
        for s in (s for s in survivors if keep(s)):
            change = f"`{_one_line(s.removed)}` -> `{_one_line(s.added)}`"
            why = f": {s.reason}" if s.reason else f" ({s.status})"
            out.append(f"- {s.file}:{s.line} {change}{why}")
        out += [k.split("\n", 1)[1] for k in kept if k.startswith(f"## {title}\n")]
    return "\n".join(out) + "\n"


def _one_line(code: str) -> str:
    return " / ".join(l.strip() for l in code.splitlines()).replace("`", "'") or "(nothing)"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("groups", nargs="*", help=f"of {', '.join(BY_NAME)} (default: all)")
    parser.add_argument("--budget", type=float, default=4 * 3600,
                        help="wall-clock seconds for this invocation (default 4 h)")
    parser.add_argument("--retest", action="store_true",
                        help="re-run only the survivors not listed as equivalent (after adding "
                             "tests)")
    parser.add_argument("--nice", type=int, default=10, help="niceness of mutmut (default 10)")
    parser.add_argument("--report", action="store_true", help="only rewrite the results")
    args = parser.parse_args(argv)
    unknown = [g for g in args.groups if g not in BY_NAME]
    if unknown:
        parser.error(f"unknown group {unknown[0]!r}: use one of {', '.join(BY_NAME)}")
    if not args.report:
        deadline = time.monotonic() + args.budget
        for name in args.groups or list(BY_NAME):
            if time.monotonic() >= deadline:
                print(f"{name}: not run (budget spent)")
                continue
            run_group(BY_NAME[name], deadline, args.retest, args.nice)
    report()
    return 0


if __name__ == "__main__":
    sys.exit(main())
