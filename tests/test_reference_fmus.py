"""The Modelica Reference-FMU cases, on small C FMUs after them (tests/reference_fmus.py):

- Feedthrough: a plant output that depends directly on its input shows the input in the
  same tick, with no ``[system]`` table (the ego plant's ModelStructure always holds);
- Stair: an FMU that asks to end the simulation ends the run normally at that time (exit 0,
  recording and summary up to it, the summary saying the FMU ended it), for FMI 2 (discard,
  then fmi2Terminated) and FMI 3 (terminateSimulation of doStep), Co-Simulation and Model
  Exchange (terminateSimulation of the event update); fmpy's own simulation is the
  independent truth of where it ends;
- VanDerPol: an FMU with no inputs is refused under a controller in one line that says so,
  and runs open loop under ``--ctrl none`` with its outputs recorded, equal to SciPy's
  solution of the Van der Pol equation;
- ``testbench inspect`` prints no Python ``None`` for what the FMU leaves out.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from scipy.integrate import solve_ivp

import testbench
from controllers.open_loop import OpenLoop, OpenLoopSettings
from reference_fmus import MODELS, build
from testbench.core.blocks import SimulationEnded
from testbench.core.errors import RunError, ScenarioError
from testbench.fmi.build import find_c_compiler
from testbench.fmi.cs_plant import FmuPlant
from testbench.master.algorithm import simulate
from testbench.recording import read_recording

pytestmark = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")

VERSIONS = (2, 3)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, int], Path]:
    out = tmp_path_factory.mktemp("reference")
    return {(name, v): build(name, v, out) for name in MODELS for v in VERSIONS}


def run_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "testbench", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def _signal(recording: dict, name: str) -> tuple[np.ndarray, np.ndarray]:
    times, values = recording[f"signals/{name}"]
    return times, np.asarray(values, dtype=float).ravel()


# --- Feedthrough: the ego plant's direct feedthrough, without a [system] table -------------

FEEDTHROUGH_SCENARIO = """\
name = "feedthrough"
duration = 1.0
controller = "none"
[plant]
v = 30.0
[lead]
enabled = false
[open_loop]
times = [0.0, 1.0]
values = [0.0, 0.1]
"""


@pytest.mark.parametrize("version", VERSIONS)
def test_feedthrough_output_shows_the_input_in_the_same_tick(fmus, tmp_path, version):
    scenario = tmp_path / "feedthrough.toml"
    scenario.write_text(FEEDTHROUGH_SCENARIO)
    out = tmp_path / "ft.rrd"
    done = run_cli("run", str(fmus["feedthrough", version]), "--scenario", str(scenario),
                   "--out", str(out))
    assert done.returncode == 0, done.stderr
    recording = read_recording(out)
    t, theta = _signal(recording, "theta")
    t_delta, delta = _signal(recording, "delta")
    assert len(t) == 101 and np.array_equal(t, t_delta)
    # theta = delta of the same tick (a one-tick lag would give theta[k] = delta[k - 1])
    assert np.count_nonzero(np.diff(delta)) == 99  # held at the last tick (no call there)
    assert np.array_equal(theta, delta)
    np.testing.assert_allclose(delta[:-1], 0.1 * t[:-1], atol=1e-12)  # the open-loop ramp


# --- Stair: the FMU ends the run -----------------------------------------------------------

def _fmpy_end(fmu: Path, interface: str, **start: float) -> tuple[float, float]:
    """Where fmpy's own simulation ends, and the counter there (the independent truth)."""
    result = fmpy.simulate_fmu(str(fmu), stop_time=12.0, output_interval=0.01,
                               fmi_type=interface, start_values=start)
    return float(result["time"][-1]), float(result["counter"][-1])


@pytest.mark.parametrize("interface", ["cs", "me"])
@pytest.mark.parametrize("version", VERSIONS)
def test_an_fmu_that_ends_the_simulation_ends_the_run_normally(fmus, tmp_path, version,
                                                               interface):
    fmu = fmus["stair", version]
    out = tmp_path / "stair.rrd"
    done = run_cli("run", str(fmu), "--ctrl", "none", "--interface", interface,
                   "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    ended_line = next(line for line in done.stdout.splitlines() if line.startswith("ended by"))
    assert "the FMU asked to end the simulation at t = 9 s" in ended_line
    summary = json.loads((tmp_path / "stair.summary.json").read_text())
    assert summary["completed"] is True and summary["failure"] is None
    assert summary["simulated_time"] == 9.0 and summary["ended_at"] == pytest.approx(9.0)
    assert summary["ended_by"] == f"{fmu}: the FMU asked to end the simulation"
    t, counter = _signal(read_recording(out), "counter")
    assert len(t) == 901 and t[-1] == 9.0
    assert counter[-1] == 10.0 and counter[-2] == 9.0 and counter[0] == 1.0
    fmpy_time, fmpy_counter = _fmpy_end(fmu, "CoSimulation" if interface == "cs"
                                        else "ModelExchange")
    assert fmpy_time == pytest.approx(t[-1], abs=1e-9)
    if interface == "cs":  # fmpy's ME loop records before the event at its last point
        assert fmpy_counter == counter[-1]


@pytest.mark.parametrize("version", VERSIONS)
def test_an_fmu_that_ends_between_ticks_keeps_the_last_whole_tick(fmus, version):
    # interval 0.955 s: the 10th step of the counter is at 8.595 s, inside the 8.59 .. 8.60 step
    result = testbench.run(str(fmus["stair", version]), "none", "overtake",
                           overrides=["plant.interval=0.955"], record=False)
    assert result.ok and result.summary.completed
    assert result.times[-1] == pytest.approx(8.59, abs=1e-12)
    assert result.summary.ended_at == pytest.approx(8.595, abs=1e-9)
    assert result.summary.simulated_time == pytest.approx(8.59, abs=1e-12)
    assert result.signals["counter"][-1] == 9.0  # the row of 8.59 s, before the last step


def test_a_slower_plant_that_ends_the_run_ends_it_at_the_end_of_its_step(fmus):
    # Stair at a 0.1 s period on a 0.01 s clock: its step from 8.9 s ends the run at 9.0 s,
    # after the blocks ran for the ticks in between; the last tick calls no block.
    plant = FmuPlant(fmus["stair", 3], inputs=(), outputs=("counter",), period=0.1)
    block = OpenLoop(OpenLoopSettings())
    with plant:
        trace = simulate([plant], [block], 12.0, 0.01)
    assert trace.failure is None and trace.ended is not None
    assert trace.ended.time == pytest.approx(9.0) and trace.last_tick == 900
    assert len(trace.calls[block.name].ticks) == 900  # ticks 0 .. 899
    counter = trace.signal("counter")
    assert counter[-1] == 10.0 and counter[-11] == 9.0


@pytest.mark.parametrize("version", VERSIONS)
def test_a_plant_that_ended_refuses_to_step_until_reset(fmus, version):
    plant = FmuPlant(fmus["stair", version], inputs=(), outputs=("counter",))
    with plant:
        for k in range(80):
            plant.do_step(k * 0.1, 0.1)
        with pytest.raises(SimulationEnded) as ended:
            for k in range(80, 200):
                plant.do_step(k * 0.1, 0.1)
        assert ended.value.time == pytest.approx(9.0)
        with pytest.raises(RunError, match="ended the simulation"):
            plant.do_step(9.0, 0.1)
        plant.reset()
        plant.do_step(0.0, 0.1)
        assert plant.get_outputs()[0] == 1.0


# --- VanDerPol: no inputs -----------------------------------------------------------------

@pytest.mark.parametrize("version", VERSIONS)
def test_an_fmu_with_no_inputs_under_a_controller_is_one_line(fmus, tmp_path, version):
    fmu = fmus["vanderpol", version]
    done = run_cli("run", str(fmu), "--ctrl", "pid", "--no-record")
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr
    assert (f"{fmu}: the FMU has no inputs (outputs: x0, x1), so controller 'pid' cannot "
            f"steer it; run it open loop with --ctrl none, which records its outputs"
            in done.stderr)
    with pytest.raises(ScenarioError, match="the FMU has no inputs, so nothing can feed "
                                            "input signal 'delta'; run it open loop"):
        FmuPlant(fmu)


@pytest.mark.parametrize("version", VERSIONS)
def test_an_fmu_with_no_inputs_runs_open_loop_with_its_outputs_recorded(fmus, tmp_path,
                                                                        version):
    out = tmp_path / "vdp.rrd"
    done = run_cli("run", str(fmus["vanderpol", version]), "--ctrl", "none", "--out", str(out))
    assert done.returncode == 0, done.stderr
    recording = read_recording(out)
    t, x0 = _signal(recording, "x0")
    t1, x1 = _signal(recording, "x1")
    assert len(t) == 1201 and np.array_equal(t, t1) and t[-1] == 12.0

    def van_der_pol(_t: float, x: np.ndarray) -> list[float]:
        return [x[1], (1.0 - x[0] ** 2) * x[1] - x[0]]

    truth = solve_ivp(van_der_pol, (0.0, 12.0), [2.0, 0.0], t_eval=t, method="DOP853",
                      rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(x0, truth.y[0], atol=1e-6)
    np.testing.assert_allclose(x1, truth.y[1], atol=1e-6)
    assert np.ptp(x0) > 3.5  # it oscillates (between about -2 and 2)
    summary = json.loads((tmp_path / "vdp.summary.json").read_text())
    assert summary["completed"] is True and summary["final_y"] is None
    # no lead car, no vehicle: no collision, road or control to judge (the table's "-")
    assert summary["collision"] is None and summary["min_clearance"] is None
    assert summary["left_road"] is None and summary["lost_control"] is None


# --- the README's commands, as written -----------------------------------------------------

def test_the_readme_commands_of_the_reference_cases(fmus, tmp_path):
    shutil.copy(fmus["stair", 2], tmp_path / "Stair.fmu")
    shutil.copy(fmus["vanderpol", 3], tmp_path / "VanDerPol.fmu")
    readme = (Path(__file__).parents[1] / "README.md").read_text()
    commands = ("testbench run Stair.fmu --ctrl none",
                "testbench run VanDerPol.fmu --ctrl none", "testbench inspect Stair.fmu")
    for command in commands:
        assert f"    {command}\n" in readme
        done = run_cli(*command.split()[1:], cwd=tmp_path)
        assert done.returncode == 0, done.stderr
    stair = run_cli("run", "Stair.fmu", "--ctrl", "none", "--no-record", cwd=tmp_path).stdout
    assert "ended by" in stair and ("Stair.fmu: the FMU asked to end the simulation at t = 9 s"
                                    in stair)
    assert "Stair.fmu: the FMU asked to end the simulation at t = 9 s" in readme.replace(
        "\n", " ").replace("  ", " ")
    assert "default exp.  stop 10.0" in run_cli("inspect", "Stair.fmu", cwd=tmp_path).stdout
    assert len(list((tmp_path / "runs").glob("*.rrd"))) == 2


# --- inspect -------------------------------------------------------------------------------

@pytest.mark.parametrize("name", sorted(MODELS))
def test_inspect_prints_no_none_for_what_the_fmu_leaves_out(fmus, name):
    for version in VERSIONS:
        done = run_cli("inspect", str(fmus[name, version]))
        assert done.returncode == 0, done.stderr
        assert "None" not in done.stdout, done.stdout
        if MODELS[name].stop_time is not None:
            assert f"default exp.  stop {MODELS[name].stop_time}" in done.stdout
        else:
            assert "default exp." not in done.stdout
