"""What a plain ``testbench run --no-record`` loads (issue 15): only what the subcommand
and its controller use. The start of the command is most of a short run's cost, and one
careless top-level import (python-control, scipy, rerun, ...) adds 50-150 ms to every run
of every sweep and script; this catches it without timing anything."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

NOT_FOR_A_PLAIN_RUN = (
    "control", "scipy", "casadi", "matplotlib", "pyarrow", "pandas", "dask", "distributed",
    "rerun", "numpy.ma", "importlib.metadata", "testbench.recording", "testbench.config.ssp",
    "lxml", "rtamt", "antlr4", "traceback", "hashlib", "testbench.config.faults", "difflib",
    "models.actuator",
)
"""Packages and modules a run without recording, with a built-in controller, never needs
(numpy.ma comes with np.median/np.percentile; importlib.metadata with the entry points;
lxml, fmpy's XML parser, once the built-in FMU's description is kept beside its build;
rtamt and its ANTLR runtime once every requirement's parse is in the parse cache; traceback
only for --debug or your own code's error; hashlib, OpenSSL's 3 ms, once the FMU's and the
compiled loop's sources are stamped and the parse cache's entries are named by zlib; the
fault types, for a scenario without [[faults]], as the overtake; difflib, for an error's
hint only; the steering actuator, for a [plant.actuator] only)."""

STUDY_PARSERS = {"testbench.studies", "testbench.studies.subcommand"}
"""What of the studies a plain run may load: the shape of a subcommand. The parser of
``run`` is built alone, without the studies' subcommands and their arguments."""

NOT_FOR_A_CO_SIMULATION_RUN_OF_THE_BICYCLE = (
    "models.commonroad", "models.dynamic_single_track", "models.steering_actuator",
    "models.lead_vehicle_fmu", "testbench.fmi.me_plant", "testbench.fmi.integrators",
    "testbench.fmi.me_integration", "sysconfig",
)
"""The registry's other twins (the registry names them, issue 15), Model Exchange's
integrators, and sysconfig (the compiled loop's library name is found without it)."""


VERDICT_EXIT = {"pid": 3, "mpc-sloped": 0}
"""The runs' exit codes: the overtake's PID breaks its eq. (25c) requirement."""


def modules_after(*argv: str) -> tuple[int, set[str]]:
    """The exit code of ``testbench ARGV`` run in a fresh interpreter, and every module
    loaded by the time it returned."""
    exit_code, modules, _ = run_in_a_fresh_interpreter(*argv)
    return exit_code, modules


def run_in_a_fresh_interpreter(*argv: str) -> tuple[int, set[str], str]:
    """``modules_after``, and what the command printed."""
    code = ("import contextlib, io, json, sys\n"
            "from testbench.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()) as printed:\n"
            f"    code = main({list(argv)!r})\n"
            "print(json.dumps([code, sorted(sys.modules), printed.getvalue()]))\n")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env=env, check=True).stdout
    exit_code, modules, printed = json.loads(out.splitlines()[-1])
    return exit_code, set(modules), printed


def unwanted(modules: set[str]) -> list[str]:
    return sorted(m for m in modules
                  if any(m == name or m.startswith(name + ".") for name in
                         NOT_FOR_A_PLAIN_RUN + NOT_FOR_A_CO_SIMULATION_RUN_OF_THE_BICYCLE)
                  or (m.startswith("testbench.studies") and m not in STUDY_PARSERS))


@pytest.mark.parametrize("controller", ["pid", "mpc-sloped"])
def test_a_plain_run_loads_neither_studies_nor_recording_nor_other_solvers(controller):
    modules_after("run", "--no-record", "--duration", "0.1")  # builds and keeps the FMU
    exit_code, modules = modules_after("run", "--no-record", "--ctrl", controller)
    assert exit_code == VERDICT_EXIT[controller]
    assert "testbench.master.algorithm" in modules  # it did run
    assert {"models.kinematic_bicycle.twin", "testbench.fmi.cs_plant"} <= modules  # its plant
    assert ("daqp" in modules) == (controller == "mpc-sloped")  # the QP solver: MPC only
    # and its settings: a PID run checks [mpc] against config.scenario's MPC_KEYS
    assert ("controllers.mpc.settings" in modules) == (controller == "mpc-sloped")
    assert unwanted(modules) == []


def test_the_other_plants_and_the_studies_load_when_they_are_used(tmp_path):
    """The other side of the lists above: a Model Exchange run loads the integrators, a run
    of the dynamic single-track's twin its module, and the studies' parsers load for help."""
    exit_code, modules = modules_after("run", "--interface", "me", "--no-record",
                                       "--duration", "0.2")
    assert exit_code in (0, 3)
    assert {"testbench.fmi.me_plant", "testbench.fmi.integrators"} <= modules
    exit_code, modules = modules_after("run", "dynamic-single-track", "--set",
                                       'plant.implementation="python"', "--no-record",
                                       "--duration", "0.2")
    assert exit_code in (0, 3) and "models.dynamic_single_track.twin" in modules
    exit_code, modules = modules_after("list")
    assert exit_code == 0 and "testbench.studies.sweep.cli" not in modules
    code = ("import contextlib, io, json, sys\n"
            "from testbench.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
            "    main(['--help'])\n"
            "print(json.dumps(sorted(sys.modules)))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True).stdout
    assert {"testbench.studies.sweep.cli", "testbench.studies.falsify.cli"} <= set(
        json.loads(out.splitlines()[-1]))


def test_a_recorded_run_does_load_rerun(tmp_path):
    """The other side: the check above would pass vacuously if recording never loaded rerun."""
    exit_code, modules = modules_after("run", "--duration", "0.5", "--out",
                                       str(tmp_path / "run.rrd"))
    assert exit_code == VERDICT_EXIT["pid"]
    assert "rerun" in modules and "testbench.recording" in modules


def test_a_cold_run_parses_with_rtamt_and_a_warm_one_gives_the_same_verdicts(fmu_cache):
    """The parse cache's two sides, whole processes: the first run after the cache is emptied
    parses the scenario's requirements with rtamt; the next loads no rtamt and prints the
    same verdicts (the check above alone would pass if requirements were never parsed)."""
    shutil.rmtree(fmu_cache / "stl", ignore_errors=True)
    runs = [run_in_a_fresh_interpreter("run", "--no-record", "--duration", "3")
            for _ in range(2)]
    (cold_exit, cold, cold_out), (warm_exit, warm, warm_out) = runs
    assert "rtamt" in cold and "antlr4" in cold
    assert "rtamt" not in warm and "antlr4" not in warm
    assert warm_exit == cold_exit == VERDICT_EXIT["pid"]
    verdicts = [out.split("\nrequirements\n")[1] for out in (cold_out, warm_out)]
    assert verdicts[0] == verdicts[1] and "VIOLATED" in verdicts[0]


def test_a_run_judged_by_requirements_keeps_the_compiled_tick_loop(monkeypatch):
    """The requirement monitor judges the trace at the end: it must take rows in stretches,
    or every run with requirements (the overtake's five) falls back to the Python loop."""
    import testbench
    from testbench.master import algorithm

    loops = []

    def recorded(run):
        loops.append(compiled_loop(run))
        return loops[-1]

    compiled_loop = algorithm.compiled_loop
    monkeypatch.setattr(algorithm, "compiled_loop", recorded)
    result = testbench.run(controller="pid", scenario="overtake", record=False)
    assert len(result.verdicts) == 5
    assert loops and loops[0] is not None


def _collector_after(code: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env=env, check=True).stdout
    return json.loads(out.splitlines()[-1])


def test_the_command_keeps_its_start_out_of_the_collector_and_collects_during_the_run():
    """A whole process (argv from sys.argv, as ``python -m testbench`` and the script): what
    the start imported is frozen out of the collector (the plain run's CPU at exit), the
    collector is on while the run runs (a long run's cycles are still collected)."""
    code = ("import gc, json, sys\n"
            "import testbench.master.algorithm as algorithm\n"
            "seen = {}\n"
            "simulate = algorithm.simulate\n"
            "def watched(*args, **kwargs):\n"
            "    seen.update(enabled=gc.isenabled(), frozen=gc.get_freeze_count())\n"
            "    return simulate(*args, **kwargs)\n"
            "import testbench.assembly.runner as runner\n"
            "runner.simulate = watched\n"
            "sys.argv = ['testbench', 'run', '--no-record', '--duration', '0.5']\n"
            "from testbench.cli import main\n"
            "code = main()\n"
            "print(json.dumps({**seen, 'code': code, 'after': gc.isenabled()}))\n")
    seen = _collector_after(code)
    assert seen["code"] in (0, 3) and seen["enabled"] and seen["after"]
    assert seen["frozen"] > 10_000  # the start's objects: modules, functions, classes


def test_a_call_from_python_leaves_the_collector_as_it_is():
    code = ("import contextlib, gc, io, json\n"
            "from testbench.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    code = main(['run', '--no-record', '--duration', '0.5'])\n"
            "gc.disable()\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    main(['list'])\n"
            "print(json.dumps({'code': code, 'frozen': gc.get_freeze_count(),\n"
            "                  'disabled_stays': not gc.isenabled()}))\n")
    seen = _collector_after(code)
    assert seen == {"code": 3, "frozen": 0, "disabled_stays": True}
