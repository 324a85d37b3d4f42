"""Controller FMUs: a Co-Simulation FMU (FMI 2 and 3) as a discrete block, ``--ctrl file.fmu``.

The FMU is the example PID of examples/pid_controller_fmu (C, compiled here by the README's
command). It must give the built-in PID's numbers on the 12 s overtake, from the command
line and through testbench.run; its C code is checked on its own against a sequence worked
out by hand; the refusals are one line and exit 2; a failing step is counted and its
output held.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import testbench
from testbench.core.errors import ModelError, ScenarioError
from testbench.fmi.build import compile_source_fmu, find_c_compiler
from testbench.fmi.controller_block import ControllerFmuOptions, FmuBlock
from testbench.recording import read_recording
from tests.fmu_corpus import rewrite

pytestmark = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")

ROOT = Path(__file__).resolve().parent.parent
BUILD_SCRIPT = ROOT / "examples" / "pid_controller_fmu" / "build.py"
PI_8 = math.pi / 8


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "testbench", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """The example PID FMU, FMI 2 and 3, built by the README's command."""
    out = tmp_path_factory.mktemp("pid-fmu")
    done = subprocess.run([sys.executable, str(BUILD_SCRIPT)], capture_output=True, text=True,
                          timeout=300, cwd=out)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["pid_controller-fmi2.fmu", "pid_controller-fmi3.fmu"]
    return {v: out / f"pid_controller-fmi{v}.fmu" for v in (2, 3)}


@pytest.fixture(scope="module")
def builtin_pid():
    """The built-in PID on the 12 s overtake: the numbers the FMU must give."""
    return testbench.run("kinematic-bicycle", "pid", "overtake", record=False)


def _renamed(source: Path, target: Path) -> Path:
    """The same FMU exported with foreign names: y -> meas, y_ref -> ref, delta -> u."""
    def edit(xml: str) -> str:
        for old, new in (('name="y_ref"', 'name="ref"'), ('name="y"', 'name="meas"'),
                         ('name="delta"', 'name="u"')):
            assert xml.count(old) == 1, old
            xml = xml.replace(old, new)
        return xml
    return rewrite(source, target, edit_xml=edit)


# --- the C PID on its own: a sequence worked out by hand --------------------------------------

# (y, y_ref) at t = 0, 0.1, ..., and by hand with kc = 0.13, ki = 0.001, kd = 0.035, dt = 0.1:
#   e = y_ref - y, rate = (y - y_prev) / dt (0 first), u = kc e + ki (I + e dt) - kd rate,
#   delta = clamp(u, +-pi/8), I += e dt unless saturated with u and e of one sign.
HAND = [
    # y, y_ref, error, unsaturated, delta, integral after
    (2.5, 7.5, 5.0, 0.65 + 0.0005, PI_8, 0.0),                  # saturated: no integration
    (2.6, 7.5, 4.9, 0.637 + 0.00049 - 0.035, PI_8, 0.0),        # rate 1 m/s, saturated
    (3.5, 4.0, 0.5, 0.065 + 0.00005 - 0.315, -0.24995, 0.05),   # rate 9 m/s: free, integrates
    (3.9, 4.0, 0.1, 0.013 + 0.00006 - 0.14, -0.12694, 0.06),    # rate 4 m/s
    (5.0, 4.0, -1.0, -0.13 - 0.00004 - 0.385, -PI_8, 0.06),     # saturated low, e < 0: held
    (4.0, 4.0, 0.0, 0.00006 + 0.35, 0.35006, 0.06),             # rate -10 m/s, e = 0
]


@pytest.mark.parametrize("version", [2, 3])
def test_c_pid_gives_the_hand_computed_sequence(fmus, version):
    block = FmuBlock(fmus[version], ControllerFmuOptions(period=0.1))
    assert (block.inputs, block.outputs, block.period) == (("y", "y_ref"), ("delta",), 0.1)
    for run in range(2):  # the second run after a reset must repeat the first
        block.reset()
        for k, (y, y_ref, error, unsat, delta, integral) in enumerate(HAND):
            out = block.step(round(k * 0.1, 10), np.array([y, y_ref]))
            scalars = block.diagnostics.scalars
            assert out.tolist() == pytest.approx([delta], abs=1e-15), (run, k)
            assert scalars["error"] == pytest.approx(error, abs=1e-15)
            assert scalars["unsaturated"] == pytest.approx(unsat, abs=1e-15)
            assert scalars["integral"] == pytest.approx(integral, abs=1e-15)
    block.close()


def test_c_pid_parameters_are_set_and_checked(fmus):
    block = FmuBlock(fmus[3], ControllerFmuOptions(parameters={"delta_max": 0.7, "kd": 0.0}))
    block.reset()
    out = block.step(0.0, np.array([2.5, 7.5]))
    assert out[0] == pytest.approx(0.6505, abs=1e-15)  # below 0.7: not saturated, integrates
    assert block.diagnostics.scalars["integral"] == pytest.approx(0.5, abs=1e-15)
    block.close()
    with pytest.raises(ScenarioError, match="rejected parameters delta_max=-1"):
        FmuBlock(fmus[3], ControllerFmuOptions(parameters={"delta_max": -1.0}))
    with pytest.raises(ScenarioError, match="unknown parameter 'kcc'.*did you mean 'kc'"):
        FmuBlock(fmus[3], ControllerFmuOptions(parameters={"kcc": 0.1}))


# --- the built-in PID's numbers on the overtake ------------------------------------------------

@pytest.mark.parametrize("version", [2, 3])
def test_fmu_pid_equals_the_builtin_pid_through_testbench_run(fmus, builtin_pid, version):
    result = testbench.run("kinematic-bicycle", str(fmus[version]), "overtake", record=False)
    assert result.ok, result.failure
    name = f"pid_controller-fmi{version}"
    assert list(result.blocks) == ["reference", name]  # the PID's own reference block
    for signal in ("delta", "y", "x", "theta", "y_ref"):
        np.testing.assert_array_equal(result.signals[signal], builtin_pid.signals[signal],
                                      err_msg=signal)
    fmu_calls, pid_calls = result.blocks[name], builtin_pid.blocks["pid"]
    np.testing.assert_array_equal(fmu_calls.times, pid_calls.times)  # 120 calls, 0 .. 11.9 s
    assert len(fmu_calls.wall_times) == 120 and np.all(fmu_calls.wall_times > 0)
    assert set(fmu_calls.statuses) == {"ok"}
    for scalar in ("integral", "error", "unsaturated"):
        np.testing.assert_array_equal(fmu_calls.scalars[scalar], pid_calls.scalars[scalar])
    assert result.summary.controller == str(fmus[version])
    assert result.summary.min_clearance == builtin_pid.summary.min_clearance


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("foreign_names", [False, True])
def test_fmu_pid_equals_the_builtin_pid_from_the_command_line(fmus, builtin_pid, tmp_path,
                                                              version, foreign_names):
    """The README's commands: the example FMU as it is, and exported with other names."""
    fmu, options = fmus[version], []
    if foreign_names:
        fmu = _renamed(fmu, tmp_path / f"their_pid{version}.fmu")
        options = ["--ctrl-map", "y=meas", "--ctrl-map", "y_ref=ref", "--ctrl-map", "delta=u",
                   "--ctrl-period", "0.1", "--ctrl-param", "kc=0.13"]
    out = tmp_path / "run.rrd"
    done = _cli("run", "--ctrl", fmu.name, *options, "--out", str(out), cwd=fmu.parent)
    # 3: as the built-in PID, it breaks the overtake scenario's eq. (25c) steering-rate limit
    assert done.returncode == 3 and done.stderr == "testbench: requirement violated: eq25c-steering-rate\n", done.stderr
    assert "controller calls      120" in done.stdout
    series = read_recording(out)
    for signal in ("delta", "y"):
        times, values = series[f"signals/{signal}"]
        np.testing.assert_array_equal(times, builtin_pid.times)
        np.testing.assert_array_equal(values, builtin_pid.signals[signal], err_msg=signal)
    name = fmu.stem
    wall_times = series[f"controllers/{name}/wall_time"][1]
    assert len(wall_times) == 120 and np.all(wall_times > 0)
    np.testing.assert_array_equal(series[f"controllers/{name}/integral"][1],
                                  builtin_pid.blocks["pid"].scalars["integral"])
    summary = json.loads(out.with_name("run.summary.json").read_text())
    assert summary["completed"] and summary["controller_errors"] == 0


def test_default_recording_is_named_after_the_fmu(fmus, tmp_path):
    done = _cli("run", "--ctrl", str(fmus[3]), "--duration", "1", cwd=tmp_path)
    assert done.returncode == 3, done.stderr  # the PID breaks eq. (25c) (README "Requirements")
    [recording] = list((tmp_path / "runs").glob("*.rrd"))
    assert re.fullmatch(r"overtake-pid_controller-fmi3-[\d-]+\.rrd", recording.name)


# --- refusals: one line, exit 2 ----------------------------------------------------------------

def _model_exchange_only(source: Path, target: Path) -> Path:
    def edit(xml: str) -> str:
        new, n = re.subn(r"<CoSimulation[^>]*/>|<CoSimulation.*?</CoSimulation>",
                         '<ModelExchange modelIdentifier="pid_controller"/>', xml, flags=re.S)
        assert n == 1
        return new
    return rewrite(source, target, edit_xml=edit)


def _refused(done: subprocess.CompletedProcess, *words: str) -> None:
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("testbench: error: "), done.stderr
    for word in words:
        assert word in lines[0], lines[0]


def test_an_fmu_without_co_simulation_is_refused(fmus, tmp_path):
    me_only = _model_exchange_only(fmus[3], tmp_path / "me_only.fmu")
    _refused(_cli("run", "--ctrl", str(me_only), "--no-record"), str(me_only),
             "no Co-Simulation interface (Model Exchange only)",
             "a controller FMU must be exported for Co-Simulation")


def test_a_map_naming_a_missing_variable_is_refused(fmus):
    _refused(_cli("run", "--ctrl", str(fmus[2]), "--ctrl-map", "y=mess", "--no-record"),
             "--ctrl-map y=mess", "no input or output 'mess'", "inputs: y, y_ref",
             "outputs: delta")


def test_a_period_off_the_base_step_is_refused(fmus):
    _refused(_cli("run", "--ctrl", str(fmus[3]), "--ctrl-period", "0.015", "--no-record"),
             "period = 0.015 s is not a whole multiple of the base step 0.01 s",
             "--ctrl-period")


@pytest.mark.parametrize("args, words", [
    (["--ctrl-map", "y=y_ref", "--ctrl-map", "y_ref=y_ref"], ["maps both 'y' and 'y_ref'"]),
    (["--ctrl-map", "y=meas", "--ctrl-map", "y=other"], ["--ctrl-map y= is given twice"]),
    (["--ctrl-param", "kc=fast"], ["--ctrl-param kc=fast: the value must be a number"]),
])
def test_conflicting_options_are_refused(fmus, args, words):
    _refused(_cli("run", "--ctrl", str(fmus[3]), *args, "--no-record"), *words)


def test_controller_options_without_a_controller_fmu_are_refused():
    _refused(_cli("run", "--ctrl", "pid", "--ctrl-period", "0.1", "--no-record"),
             "are for a controller FMU", "not for 'pid'")


def test_refusals_through_testbench_run(fmus, tmp_path):
    with pytest.raises(ModelError, match="no Co-Simulation interface"):
        testbench.run(controller=str(_model_exchange_only(fmus[2], tmp_path / "me.fmu")),
                      record=False)
    with pytest.raises(ScenarioError, match="no input or output 'meas'"):
        testbench.run(controller=str(fmus[2]), controller_map={"y": "meas"}, record=False)


# --- a step that fails: counted, output held ---------------------------------------------------

def _failing_from(source: Path, target: Path, at: float) -> Path:
    """The FMU with one patch in its C sources: doStep fails from ``at`` on; recompiled."""
    marker = "    const double y = s[VR_Y], y_ref = s[VR_Y_REF];\n"
    patch = (f"    if (t >= {at!r}) {{\n"
             f"        model_log_error(m, \"injected failure at t=%g\", t);\n"
             f"        return MODEL_ERROR;\n    }}\n")

    def edit(name: str, data: bytes) -> bytes:
        if name != "sources/model.c":
            return data
        text = data.decode()
        assert text.count(marker) == 1
        return text.replace(marker, marker + patch).encode()
    return compile_source_fmu(rewrite(source, target, edit_file=edit))


@pytest.mark.parametrize("version", [2, 3])
def test_a_failing_step_is_counted_and_the_output_held(fmus, builtin_pid, tmp_path, version):
    failing = _failing_from(fmus[version], tmp_path / f"failing{version}.fmu", 3.0)
    result = testbench.run(controller=str(failing), record=False)
    assert result.ok  # the run goes on, as with a controller that raises
    t, delta = result.signals["time"], result.signals["delta"]
    before = t < 3.0 - 1e-9
    np.testing.assert_array_equal(delta[before], builtin_pid.signals["delta"][before])
    assert np.all(delta[~before] == delta[before][-1])  # held from the call at 2.9 s
    assert result.summary.controller_errors == 90  # calls at 3.0, 3.1, ..., 11.9
    assert "injected failure at t=3" in result.summary.last_controller_error
    assert "not called since its step failed" in result.summary.last_controller_error
    statuses = result.blocks[f"failing{version}"].statuses
    assert statuses[:30] == ["ok"] * 30 and statuses[30:] == ["error"] * 90
    again = testbench.run(controller=str(failing), record=False, duration=2.0)
    assert again.summary.controller_errors == 0  # reset: the next run starts afresh


# --- a [system] component used as a controller: stepped as a plant, one period later ------------

def test_fmu_as_a_system_component_acts_one_period_later(fmus, tmp_path):
    """The example scenario: the plant gets the component's delta, which is the PID sample of
    the bus one period earlier (checked against the Python PID, controllers/pid.py)."""
    from controllers.pid import Pid, PidSettings

    scenario = ROOT / "examples" / "pid_controller_fmu" / "overtake-component.toml"
    for fmu in fmus.values():
        (tmp_path / fmu.name).write_bytes(fmu.read_bytes())
    out = tmp_path / "component.rrd"
    done = _cli("run", "--scenario", str(scenario), "--out", str(out), cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    series = read_recording(out)
    t, delta = series["signals/delta"]
    y, y_ref = series["signals/y"][1], series["signals/y_ref"][1]
    samples = np.arange(0, 1200, 10)  # ticks of the calls at 0, 0.1, ..., 11.9 s
    pid = Pid(PidSettings())
    expected = np.array([pid.step(t[k], np.array([y[k], y_ref[k]]))[0] for k in samples])
    assert np.all(delta[:10] == 0.0)  # the FMU's start value until its first step is read
    for i, k in enumerate(samples[1:]):
        np.testing.assert_array_equal(delta[k:k + 10], expected[i], err_msg=f"t = {t[k]}")
    summary = json.loads(out.with_name("component.summary.json").read_text())
    assert summary["controller"] == "reference" and summary["completed"]
    assert summary["collision"]  # the paper's gains do not survive the extra 0.1 s delay


def test_foreign_names_through_testbench_run(fmus, builtin_pid, tmp_path):
    """The README's Python form: controller_map, controller_period, controller_parameters."""
    foreign = _renamed(fmus[2], tmp_path / "their_pid.fmu")
    result = testbench.run("kinematic-bicycle", str(foreign), "overtake", record=False,
                           controller_map={"y": "meas", "y_ref": "ref", "delta": "u"},
                           controller_period=0.1, controller_parameters={"kc": 0.13})
    np.testing.assert_array_equal(result.signals["delta"], builtin_pid.signals["delta"])
    np.testing.assert_array_equal(result.signals["y"], builtin_pid.signals["y"])
    slower = testbench.run("kinematic-bicycle", str(foreign), "overtake", record=False,
                           controller_map={"y": "meas", "y_ref": "ref", "delta": "u"},
                           controller_period=0.2)
    assert len(slower.blocks["their_pid"].times) == 60  # 0, 0.2, ..., 11.8 s
    assert not np.array_equal(slower.signals["y"], builtin_pid.signals["y"])


def test_a_scenario_table_sets_the_map_period_and_parameters(fmus, builtin_pid, tmp_path):
    """[controller_fmu] in a scenario gives what the --ctrl-* options give; --set reaches it,
    the command line wins over it, and its keys are checked like any table's."""
    foreign = _renamed(fmus[3], tmp_path / "their_pid.fmu")
    scenario = tmp_path / "overtake-their-pid.toml"
    overtake = (ROOT / "testbench/scenarios/overtake.toml").read_text()
    assert 'controller = "pid"' in overtake
    readme = (ROOT / "README.md").read_text()
    shown = next(block for block in readme.split("```toml\n")[1:]
                 if block.startswith('controller = "their_pid.fmu"')).split("```")[0]
    table = shown.split("\n", 1)[1]  # the README's [controller_fmu] table, as shown
    scenario.write_text(overtake.replace('controller = "pid"', f"controller = {str(foreign)!r}")
                        + "\n" + table)
    result = testbench.run(scenario=scenario, record=False)
    np.testing.assert_array_equal(result.signals["delta"], builtin_pid.signals["delta"])
    np.testing.assert_array_equal(result.signals["y"], builtin_pid.signals["y"])
    slower = testbench.run(scenario=scenario, overrides=["controller_fmu.period=0.2"],
                           record=False)
    assert len(slower.blocks["their_pid"].times) == 60
    cli_wins = testbench.run(scenario=scenario, overrides=["controller_fmu.period=0.2"],
                             controller_period=0.1, record=False)
    np.testing.assert_array_equal(cli_wins.signals["y"], builtin_pid.signals["y"])
    gains = testbench.run(scenario=scenario, overrides=["controller_fmu.parameters.kc=0.05"],
                          record=False)
    assert not np.array_equal(gains.signals["y"], builtin_pid.signals["y"])
    _refused(_cli("run", "--scenario", str(scenario), "--set", "controller_fmu.perod=0.1",
                  "--no-record"), "unknown key 'controller_fmu.perod'",
             "did you mean 'controller_fmu.period'?")
    _refused(_cli("run", "--scenario", str(scenario), "--ctrl", "pid", "--no-record"),
             "unknown key 'controller_fmu'")
