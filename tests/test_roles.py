"""A vehicle FMU from another exporter runs the built-in scenarios with nothing but ``--map``.

The scenario describes the car by roles (speed v, wheelbase l, initial state x0, y0, theta0;
signals x, y, theta, delta) and the map binds them to a foreign FMU's names
(``tests/foreign_vehicle.py``: one in C, FMI 2 and 3, one exported by pythonfmu). The truth
is the built-in plant's trajectory recorded before any of this (``tests/golden``): the
foreign FMUs integrate the same equations the same way, so they must reproduce it within
1e-6 m under the PID and every MPC, from the command line (read back from the .rrd) and
through ``testbench.run``. Each refusal is one line with the exit code 2.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import testbench
from foreign_vehicle import c_vehicle_fmu, pythonfmu_vehicle_fmu
from testbench.cli import main
from testbench.core.errors import ScenarioError
from testbench.fmi.build import find_c_compiler
from testbench.recording import read_recording

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = Path(__file__).resolve().parent / "golden" / "traces.npz"
CONTROLLERS = ["pid", "mpc-straight", "mpc-sloped", "mpc-mixed-integer", "mpc-elliptical"]
CLI_PAIRS = [("c-fmi2", "pid"), ("c-fmi3", "mpc-straight"), ("pythonfmu", "mpc-sloped"),
             ("pythonfmu", "mpc-mixed-integer"), ("c-fmi2", "mpc-elliptical")]
"""What the command line runs: every controller once, every FMU (``testbench.run`` takes
every pair); a process each, side by side, costs the suite 1-2 s of CPU a pair."""
SIGNALS = {"x": "pos_x", "y": "pos_y", "theta": "yaw", "delta": "steer"}
ROLES = {"v": "speed", "l": "wheelbase"}
MAPS = {  # what a user writes for each FMU: the C one starts y0 as pos_y's start value
    "c-fmi2": {**SIGNALS, **ROLES},
    "c-fmi3": {**SIGNALS, **ROLES},
    "pythonfmu": {**SIGNALS, **ROLES, "y0": "y_init"},
}

needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory) -> dict[str, Path]:
    if find_c_compiler() is None:
        pytest.skip("needs a C compiler")
    root = tmp_path_factory.mktemp("foreign")
    return {"c-fmi2": c_vehicle_fmu(root / "their_car.fmu", 2),
            "c-fmi3": c_vehicle_fmu(root / "their_car3.fmu", 3),
            "pythonfmu": pythonfmu_vehicle_fmu(root / "ForeignBicycle.fmu")}


@pytest.fixture(scope="module")
def golden() -> dict[str, np.ndarray]:
    with np.load(GOLDEN) as data:
        return {k: data[k] for k in data.files}


def map_options(mapping: dict[str, str]) -> list[str]:
    return [item for key, value in mapping.items() for item in ("--map", f"{key}={value}")]


def assert_built_in_trajectory(golden, controller: str, signal: str, values) -> None:
    expected = golden[f"overtake/{controller}/fmi2|signal/{signal}"]
    assert len(values) == len(expected) == 1201
    np.testing.assert_allclose(values, expected, rtol=0, atol=1e-6,
                               err_msg=f"{controller}: {signal}")


@pytest.fixture(scope="module")
def cli_runs(fmus, tmp_path_factory):
    """``testbench run FMU --ctrl C --map ...`` for the pairs of ``CLI_PAIRS``, as processes
    side by side: (exit code, stderr, recording, summary JSON) by (FMU, controller)."""
    out = tmp_path_factory.mktemp("runs")
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get(
        "PYTHONPATH", "")])}
    running = {}
    for kind, controller in CLI_PAIRS:
        rrd = out / f"{kind}-{controller}.rrd"
        command = [sys.executable, "-m", "testbench", "run", str(fmus[kind]), "--ctrl", controller,
                   *map_options(MAPS[kind]), "--out", str(rrd)]
        running[kind, controller] = (subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env), rrd)
    done = {}
    for key, (process, rrd) in running.items():
        stdout, stderr = process.communicate(timeout=300)
        summary = rrd.with_name(rrd.stem + ".summary.json")
        done[key] = (process.returncode, stderr, stdout, rrd,
                     json.loads(summary.read_text()) if summary.exists() else None)
    return done


@pytest.mark.parametrize("kind, controller", CLI_PAIRS)
def test_foreign_fmu_from_the_command_line(cli_runs, golden, kind, controller):
    code, stderr, stdout, rrd, summary = cli_runs[kind, controller]
    # 3: the PID breaks the overtake scenario's eq. (25c) steering-rate limit (README
    # "Requirements"), as the built-in PID on the built-in plant does
    assert code == (3 if controller == "pid" else 0), stderr
    recorded = read_recording(rrd)
    for signal in ("x", "y", "theta"):
        assert_built_in_trajectory(golden, controller, signal, recorded[f"signals/{signal}"][1])
    assert summary["completed"] and not summary["collision"]
    roles = summary["roles"]
    assert roles["v"]["plant"] == 30.0 and roles["v"]["plant_variable"] == "speed"
    assert roles["l"]["plant"] == 4.7 and roles["l"]["plant_variable"] == "wheelbase"
    y0 = "y_init" if kind == "pythonfmu" else "pos_y"
    assert (roles["y0"]["plant"], roles["y0"]["plant_variable"]) == (2.5, y0)
    if controller == "pid":
        assert roles["v"]["controller"] == 30.0 and roles["l"]["controller"] is None
    else:
        assert (roles["v"]["controller"], roles["v"]["controller_setting"]) == (30.0, "mpc.v")
        assert (roles["l"]["controller"], roles["l"]["controller_setting"]) == (4.7, "mpc.l")
    how = "parameter" if kind == "pythonfmu" else "start value"
    assert re.search(rf"^role y0 +plant 2\.5 \({y0}, {how}\)$", stdout, re.M), stdout


@pytest.mark.parametrize("controller", CONTROLLERS)
@pytest.mark.parametrize("kind", list(MAPS))
def test_foreign_fmu_through_the_api(fmus, golden, kind, controller):
    result = testbench.run(str(fmus[kind]), controller, "overtake", mapping=MAPS[kind],
                           record=False)
    assert result.ok, result.failure
    for signal in ("x", "y", "theta", "delta"):
        assert_built_in_trajectory(golden, controller, signal, result.signals[signal])


def test_initial_state_goes_to_the_start_value(fmus):
    """y0 reaches the C FMU as the start of pos_y (its own start is 0): change it and the car
    starts there; x0 too, and the lead car stays ``lead.gap`` ahead of it."""
    result = testbench.run(str(fmus["c-fmi2"]), "pid", "overtake", mapping=MAPS["c-fmi2"],
                           overrides=["plant.y0=3.0", "plant.x0=100.0"], duration=1.0,
                           record=False)
    assert result.signals["y"][0] == 3.0 and result.signals["x"][0] == 100.0
    assert result.signals["lead_x"][0] == 150.0
    assert result.summary.roles["x0"] == {"plant": 100.0, "plant_variable": "pos_x",
                                          "plant_how": "start value", "controller": None,
                                          "controller_setting": None}


def test_a_role_declared_not_applicable(fmus, capsys):
    """``--map l=none``: the FMU keeps its own wheelbase (2.5 m), the MPC's model keeps
    4.7 m, and the summary shows both: the plant turns faster than the controller thinks."""
    mapping = {**SIGNALS, "v": "speed", "l": "none"}
    result = testbench.run(str(fmus["c-fmi2"]), "mpc-sloped", "overtake", mapping=mapping,
                           record=False)
    assert result.ok
    assert result.summary.roles["l"]["plant_how"] == "not applicable"
    assert result.summary.roles["l"]["controller"] == 4.7
    code, out, err = cli(capsys, "run", str(fmus["c-fmi2"]), "--ctrl", "mpc-sloped",
                         "--no-record", "--duration", "1", *map_options(mapping))
    assert code == 0, err
    assert re.search(r"^role l +plant - \(not applicable\) \| controller 4\.7 \(mpc\.l\)$",
                     out, re.M), out


def test_a_mismatch_study_is_visible(capsys):
    code, out, err = cli(capsys, "run", "--ctrl", "mpc-sloped", "--no-record", "--duration",
                         "1", "--set", "plant.v=25", "--set", "mpc.v=30")
    assert code == 0, err
    assert re.search(r"^role v +plant 25 \(v, parameter\) \| controller 30 \(mpc\.v\)  MISMATCH$",
                     out, re.M), out


def cli(capsys, *args: str) -> tuple[int, str, str]:
    capsys.readouterr()
    try:
        code = main(list(args))
    except SystemExit as exit_:
        code = exit_.code
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys, *args: str) -> str:
    """The one stderr line of a run refused with exit code 2."""
    code, out, err = cli(capsys, "run", "--no-record", *args)
    assert code == 2, (out, err)
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    return err.strip()


def test_a_role_the_fmu_does_not_take_is_refused_with_the_map_to_write(fmus, capsys):
    """The issue's command: signals mapped, roles not."""
    path = fmus["c-fmi2"]
    line = refused(capsys, str(path), "--ctrl", "pid", *map_options(SIGNALS))
    assert line == (
        f"testbench: error: overtake: {path}: the scenario sets plant roles v (speed), l "
        f"(wheelbase), but the FMU has no parameter of that name; its parameters: speed, "
        f"wheelbase, integration_step; start values it lets be set: pos_x, pos_y, yaw; write "
        f"--map v=speed --map l=wheelbase ([plant.map] in a scenario), or --map ROLE=none "
        f"for a role the FMU does not have")
    # The initial state: pythonfmu's outputs cannot be set before initialization.
    line = refused(capsys, str(fmus["pythonfmu"]), *map_options({**SIGNALS, **ROLES}))
    assert ("plant role y0 (initial y), but the FMU has no parameter of that name (nor a start "
            "value of the variable of signal y that may be set)") in line
    assert "start values it lets be set: none; write --map y0=y_init" in line
    # The advice works.
    code, _, err = cli(capsys, "run", str(fmus["pythonfmu"]), "--no-record", "--duration", "1",
                       *map_options(MAPS["pythonfmu"]))
    assert code == 3 and err.strip() == "testbench: requirement violated: eq25c-steering-rate", err  # the PID: eq. (25c)


def test_a_role_mapped_to_a_wrong_variable_is_refused(fmus, capsys):
    path = fmus["c-fmi2"]
    line = refused(capsys, str(path), *map_options({**SIGNALS, **ROLES, "l": "wheelbse"}))
    assert (f"{path}: role 'l' (wheelbase) is mapped to FMU variable 'wheelbse', which does "
            f"not exist; its parameters: speed, wheelbase, integration_step") in line
    assert "write --map l=wheelbase or --map l=none if it does not apply" in line
    line = refused(capsys, str(path), *map_options({**SIGNALS, **ROLES, "v": "time"}))
    assert ("role 'v' (speed) is mapped to FMU variable 'time', which cannot be set before the "
            "run (causality 'independent'); its parameters: speed") in line
    assert "write --map v=speed" in line
    line = refused(capsys, "--map", "l=wheelbase")
    assert ("kinematic-bicycle: role 'l' (wheelbase) is mapped to 'wheelbase', which is not a "
            "parameter of the model; its parameters: v, l, x0") in line


@pytest.mark.parametrize(("maps", "words"), [
    (["x=a", "x=b"], "--map x=b: 'x' is already mapped (--map x=a); give each signal or role "
                     "once"),
    (["v=speed", "v=wheelbase"], "--map v=wheelbase: 'v' is already mapped (--map v=speed)"),
    (["x=pos", "y=pos"], "overtake: plant.map: signals 'x' and 'y' are both mapped to FMU "
                         "variable 'pos'; map each to a variable of its own"),
    (["v=speed", "l=speed"], "overtake: plant.map: roles 'v' and 'l' are both mapped to FMU "
                             "variable 'speed'"),
    (["y=pos_y", "x0=pos_y"], "role 'x0' (initial x) and signal 'y' are both mapped to FMU "
                              "variable 'pos_y'"),
    (["delta=none"], "plant.map.delta = \"none\": signal 'delta' is needed by the run"),
])
def test_repeated_or_conflicting_maps_are_refused(capsys, maps, words):
    line = refused(capsys, *[item for m in maps for item in ("--map", m)])
    assert words in line, line


def test_conflicts_are_refused_in_the_api_and_the_scenario_file(tmp_path):
    with pytest.raises(ScenarioError, match="signals 'x' and 'y' are both mapped to FMU "
                                            "variable 'pos'"):
        testbench.run(mapping={"x": "pos", "y": "pos"}, record=False)
    scenario = tmp_path / "mine.toml"
    text = (ROOT / "testbench" / "scenarios" / "overtake.toml").read_text()
    scenario.write_text(text.replace("[lead]", '[plant.map]\ntheta = "yaw"\ndelta = "yaw"\n\n'
                                                "[lead]"))
    with pytest.raises(ScenarioError, match=rf"{scenario}: plant.map: signals 'theta' and "
                                            "'delta' are both mapped to FMU variable 'yaw'"):
        testbench.run(scenario=scenario, record=False)
    scenario.write_text(text.replace("[lead]", '[plant.map]\nx = "a"\nx = "b"\n\n[lead]'))
    with pytest.raises(ScenarioError, match=rf"{scenario}: not valid TOML: Cannot overwrite"):
        testbench.run(scenario=scenario, record=False)


def test_the_built_in_plant_reports_its_roles():
    result = testbench.run("kinematic-bicycle", "mpc-sloped", "overtake", duration=0.5,
                           record=False)
    roles = result.summary.roles
    assert roles["v"] == {"plant": 30.0, "plant_variable": "v", "plant_how": "parameter",
                          "controller": 30.0, "controller_setting": "mpc.v"}
    assert roles["x0"]["plant_how"] == "parameter, default" and roles["x0"]["plant"] == 0.0
    result = testbench.run("dynamic-single-track", "pid", "overtake", duration=0.5,
                           record=False)
    assert result.summary.roles["l"]["plant_how"] == "not taken by dynamic-single-track"


def test_the_example_scenario_of_the_readme(fmus, golden, tmp_path, monkeypatch):
    """examples/their_car.toml, run where their_car.fmu is (as the README says)."""
    shutil.copyfile(fmus["c-fmi2"], tmp_path / "their_car.fmu")
    shutil.copyfile(ROOT / "examples" / "their_car.toml", tmp_path / "their_car.toml")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "testbench", "run", "--scenario",
                           "their_car.toml", "--ctrl", "mpc-elliptical", "--no-record"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert re.search(r"^role l +plant 4\.7 \(wheelbase, parameter\)", done.stdout, re.M)
    monkeypatch.chdir(tmp_path)
    result = testbench.run(scenario="their_car.toml", controller="pid", record=False)
    for signal in ("x", "y", "theta"):
        assert_built_in_trajectory(golden, "pid", signal, result.signals[signal])


def test_the_readme_shows_what_the_commands_print(fmus, tmp_path):
    """The commands and outputs of README "A vehicle FMU from another tool", run in the folder
    of their_car.fmu: the refusal line and the role rows, word for word."""
    readme = (ROOT / "README.md").read_text()
    section = readme.split("### A vehicle FMU from another tool")[1].split("\n## ")[0]
    shown = [line[4:] for line in section.splitlines() if line.startswith("    ")]
    command = next(line for line in shown if line.startswith("testbench run their_car.fmu"))
    refusal = next(line for line in shown if line.startswith("testbench: error:"))
    rows = [line for line in shown if line.startswith("role ")]
    shutil.copyfile(fmus["c-fmi2"], tmp_path / "their_car.fmu")
    env = {**os.environ, "PYTHONPATH": str(ROOT)}

    def run(args: list[str]) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", *args, "--no-record", "--duration", "1"],
                              cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)

    assert run(command.split()).returncode == 0
    cut = command.split(" --map v=speed")[0].split()
    done = run(cut)
    assert done.returncode == 2 and done.stderr.strip() == refusal
    done = run(["testbench", "run", "--ctrl", "mpc-sloped", "--set", "plant.v=25", "--set",
                "mpc.v=30"])
    assert done.returncode == 0 and rows and all(row in done.stdout.splitlines() for row in rows)


def test_a_variable_set_twice_is_refused(fmus, capsys):
    """plant.v goes to speed, and plant.speed would too: one of them must go."""
    path = fmus["c-fmi2"]
    line = refused(capsys, str(path), *map_options({**SIGNALS, **ROLES}), "--set",
                   "plant.speed=25")
    assert line == (f"testbench: error: overtake: {path}: plant.v and plant.speed both set FMU "
                    f"variable 'speed'; set it once")


def test_a_built_in_parameter_set_twice_is_refused(capsys):
    line = refused(capsys, "--map", "v=l")
    assert line.endswith("overtake: kinematic-bicycle: plant.v and plant.l both set parameter "
                         "'l'; set it once")
