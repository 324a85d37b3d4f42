"""The command line as a user meets it: exit codes, one-line errors, files it writes."""

import json
import subprocess
import sys

import pytest


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "testbench", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=300)


def test_run_writes_recording_and_summary(tmp_path):
    out = tmp_path / "lc.rrd"
    done = run_cli("run", "--scenario", "lane-change", "--ctrl", "pid", "--out", str(out),
                     "--set", "plant.v=28")
    assert done.returncode == 0, done.stderr
    assert "lane-change time" in done.stdout and "collision" in done.stdout
    assert out.exists() and out.stat().st_size > 10_000
    summary = json.loads((tmp_path / "lc.summary.json").read_text())
    assert summary["scenario"] == "lane-change" and summary["controller"] == "pid"


def test_default_output_goes_under_runs(tmp_path):
    done = run_cli("run", "--scenario", "lane-change", "--duration", "0.5", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    files = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert len(files) == 2 and files[0].startswith("lane-change-pid-") and files[0].endswith(".rrd")


@pytest.mark.parametrize(
    "args, words",
    [
        (["run", "--ctrl", "mpc-elipitcal"], "did you mean 'mpc-elliptical'?"),
        (["run", "--scenario", "nowhere"], "no such built-in scenario or file"),
        (["run", "--set", "plant.vv=3", "--no-record"], "did you mean 'v'"),
        (["run", "--set", "pid.period=0.015", "--no-record"], "pid.period = 0.015 s"),
        (["run", "--set", "duration", "--no-record"], "write it as key=value"),
        (["run", "--map", "delta", "--no-record"], "write it as signal=variable"),
        (["run", "--map", "delta=steer", "--no-record"], "steer"),
        (["run", "--latency", "soon", "--no-record"], "'zero', 'measured' or a delay"),
        (["run", "nothere.fmu", "--no-record"], "nothere.fmu"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(args, words):
    done = run_cli(*args)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("testbench: error: "), done.stderr
    assert words in lines[0]
    assert "Traceback" not in done.stderr


def test_debug_shows_the_traceback():
    done = run_cli("--debug", "run", "--scenario", "nowhere")
    assert done.returncode != 0 and "Traceback" in done.stderr


def test_failure_during_the_run_is_exit_code_1(tmp_path):
    done = run_cli("run", "--set", "plant.fail_at_time=2.0", "--out", str(tmp_path / "f.rrd"))
    assert done.returncode == 1
    assert "run failed" in done.stderr and "t = 2" in done.stderr
    assert "Traceback" not in done.stderr
    assert json.loads((tmp_path / "f.summary.json").read_text())["completed"] is False


def test_list_names_models_controllers_and_scenarios():
    done = run_cli("list")
    assert done.returncode == 0
    for word in ("kinematic-bicycle", "pid", "mpc-sloped", "none", "overtake", "lane-change"):
        assert word in done.stdout


def test_fmu_build_and_inspect(tmp_path):
    done = run_cli("fmu", "build", "--fmi", "2", "--fmi", "3", "--out", str(tmp_path))
    assert done.returncode == 0, done.stderr
    fmus = sorted(tmp_path.glob("*.fmu"))
    assert len(fmus) == 2
    for fmu in fmus:
        shown = run_cli("inspect", str(fmu))
        assert shown.returncode == 0, shown.stderr
        for word in ("delta", "input", "theta", "output", "Co-Simulation", "linux"):
            assert word.lower() in shown.stdout.lower(), word
    again = run_cli("run", str(fmus[0]), "--scenario", "lane-change", "--no-record")
    assert again.returncode == 0, again.stderr
