"""Every file the README shows ships in examples/ with the README's text, and runs as the
README says: the annotated scenario, the system and its SSP, the study, Stanley's table, the
Python API, and the Fig. 10 part of the pictures script."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

import testbench
from testbench.config.scenario import load_scenario
from testbench.recording import read_recording

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
README = (ROOT / "README.md").read_text(encoding="utf-8")
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}

# README blocks that are not a whole file of examples/, and where they are checked instead.
FRAGMENTS = {
    '[project.entry-points."testbench.controllers"]': "examples/my_controllers/pyproject.toml",
    # tests/test_user_controller.py adds this table to the built-in overtake
    "[stanley]                # examples/stanley.py's StanleySettings": "examples/stanley.toml",
    # the README's requirements, added to an overtake of 15 s
    "[[requirements]]": "examples/requirements.toml",
}
RUN_ELSEWHERE = {
    'controller = "their_pid.fmu"': "tests/test_controller_fmu.py runs this block from the README",
}


def readme_blocks() -> list[str]:
    return re.findall(r"^```(?:toml|python)\n(.*?)^```$", README, re.S | re.M)


def example_files() -> dict[Path, str]:
    files = [p for ext in ("*.toml", "*.py") for p in EXAMPLES.rglob(ext)]
    return {p: p.read_text(encoding="utf-8") for p in files}


def run_cli(*args: str, cwd: Path = ROOT, code: int = 0) -> subprocess.CompletedProcess:
    done = subprocess.run([sys.executable, "-m", "testbench.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=ENV, timeout=600)
    assert done.returncode == code, done.stderr
    return done


def test_every_readme_file_block_is_a_file_in_examples():
    files = example_files()
    blocks = readme_blocks()
    assert len(blocks) >= 8
    for block in blocks:
        whole = [p for p, text in files.items() if text == block]
        first = block.splitlines()[0]
        if first in FRAGMENTS:
            assert block in (ROOT / FRAGMENTS[first]).read_text(encoding="utf-8")
        elif first in RUN_ELSEWHERE:
            assert first in (ROOT / "tests/test_controller_fmu.py").read_text(encoding="utf-8")
        else:
            assert whole, f"the README's block starting {first!r} is no file of examples/"


def test_the_annotated_scenario_is_the_built_in_overtake_plus_a_noise_fault():
    example = load_scenario(EXAMPLES / "scenario.toml")
    builtin = load_scenario("overtake")
    assert [(type(f).__name__, f.signal) for f in example.faults] == [("NoiseFault", "y")]
    assert not builtin.faults
    judged = [(r.name, r.formula) for r in example.requirements]
    assert judged == [(r.name, r.formula) for r in builtin.requirements] and len(judged) == 5
    same = dataclasses.replace(example, faults=builtin.faults, description=builtin.description,
                               source=builtin.source, requirements=builtin.requirements)
    assert same == builtin
    # The scenario's PID breaks eq. (25c), the steering-rate limit (exit 3).
    done = run_cli("run", "--scenario", "examples/scenario.toml", "--no-record", code=3)
    assert re.search(r"^completed\s+yes$", done.stdout, re.M)
    assert "requirement violated: eq25c-steering-rate" in done.stderr


@pytest.fixture(scope="module")
def multi(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("multi")
    toml_rrd = tmp / "toml.rrd"
    done = run_cli("run", "--scenario", "examples/multi.toml", "--out", str(toml_rrd))
    return tmp, toml_rrd, done.stdout


def test_the_system_example_runs_its_lead_car_fmu_and_actuator(multi):
    _, rrd, stdout = multi
    data = read_recording(rrd)
    t, lead_x = data["signals/lead_x"]
    np.testing.assert_allclose(lead_x, 50.0 + 20.0 * t, rtol=0, atol=1e-9)  # x0 = 50, v = 20
    # the plant gets the actuator's output, not the controller's: a lag and a rate limit
    _, delta = data["signals/delta"]
    _, applied = data["signals/actuator.y"]
    assert np.max(np.abs(np.diff(applied))) <= 0.5 * 0.01 + 1e-12   # rate_max 0.5 rad/s, 0.01 s
    assert np.max(np.abs(applied - delta)) > 0.1
    assert re.search(r"^left the road\s+yes, at t = ", stdout, re.M)  # as the README says


def test_the_ssp_of_the_system_example_runs_identically(multi):
    tmp, toml_rrd, _ = multi
    ssp = tmp / "multi.ssp"
    done = subprocess.run([sys.executable, "examples/write_ssp.py", str(ssp)], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert ssp.is_file()
    ssp_rrd = tmp / "ssp.rrd"
    run_cli("run", str(ssp), "--scenario", "examples/multi.toml", "--out", str(ssp_rrd))
    a, b = read_recording(toml_rrd), read_recording(ssp_rrd)
    signals = [k for k in a if k.startswith("signals/")]
    assert signals == [k for k in b if k.startswith("signals/")]
    for name in signals:
        np.testing.assert_array_equal(a[name][1], b[name][1], err_msg=name)


def test_the_study_example_lists_its_points_and_runs_them(tmp_path):
    study = tomllib.loads((EXAMPLES / "study.toml").read_text())
    points = len(study["controllers"]) * math.prod(len(v) for v in study["grid"].values()) \
        * study["random"]["n"]
    table = tmp_path / "study.parquet"
    done = run_cli("sweep", "examples/study.toml", "--dry-run", "--table", str(table))
    assert f"{points} of {points} points to run" in done.stdout
    assert not table.exists()
    run_cli("sweep", "examples/study.toml", "--limit", "1", "--workers", "0", "--quiet",
                  "--table", str(table))
    rows = pq.read_table(table).to_pylist()
    assert len(rows) == 1


def test_the_stanley_example_overtakes_and_returns_to_its_lane(monkeypatch):
    monkeypatch.chdir(ROOT)  # its controller path is examples/stanley.py, from where you run
    result = testbench.run(scenario=EXAMPLES / "stanley.toml", record=False)
    assert result.ok and result.summary.collision is False
    y = result.signals["y"]
    assert y.max() > 7.0 and abs(y[-1] - 2.5) < 0.25


def test_the_python_api_example_runs():
    done = subprocess.run([sys.executable, "examples/python_api.py"], cwd=ROOT, env=ENV,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert re.search(r"^controller\s+mpc-sloped$", done.stdout, re.M)


def test_the_pictures_script_draws_fig10_from_real_runs(tmp_path):
    done = subprocess.run([sys.executable, "examples/pictures/make_pictures.py", "--only", "fig10",
                           "--out", str(tmp_path)], cwd=ROOT, env=ENV, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    import matplotlib.image

    image = matplotlib.image.imread(tmp_path / "fig10-overtake.png")
    assert image.shape[0] > 500 and image.shape[1] > 800
    # not blank: the curves of five controllers in colour
    assert len(np.unique(image.reshape(-1, image.shape[2])[:, :3], axis=0)) > 100


def test_the_pictures_script_screenshots_the_web_viewer(tmp_path):
    pytest.importorskip("playwright", reason="the `pictures` extra is not installed")
    if not Path("/usr/bin/chromium").exists():
        pytest.skip("Chromium is not installed (apt-get install -y chromium)")
    done = subprocess.run([sys.executable, "examples/pictures/make_pictures.py", "--only", "viewer",
                           "--out", str(tmp_path)], cwd=ROOT, env=ENV, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    import matplotlib.image

    image = matplotlib.image.imread(tmp_path / "rerun-viewer.png")
    assert image.shape[:2] == (1000, 1600)


def test_the_requirements_example_is_judged_as_computed_by_hand():
    """examples/requirements.toml: no collision's robustness is the least clearance of the
    run (the summary's, computed from the rectangles), and back-in-lane's is the best start
    t in [0, 12] s of the worst |y - 2.5| over [t, t + 1] s, both ends included."""
    result = testbench.run(scenario=EXAMPLES / "requirements.toml", record=False)
    verdicts = {v.name: v for v in result.verdicts}
    assert set(verdicts) == {"no-collision", "back-in-lane"}
    assert verdicts["no-collision"].robustness == pytest.approx(result.summary.min_clearance,
                                                                abs=1e-9)
    t, y = result.times, result.signals["y"]
    steps_per_second = round(1 / (t[1] - t[0]))
    margin = 0.5 - np.abs(y - 2.5)
    best = max(margin[k:k + steps_per_second + 1].min()
               for k in range(len(t)) if t[k] <= 12 + 1e-9)
    assert verdicts["back-in-lane"].robustness == pytest.approx(best, abs=1e-12)
    assert all(v.holds for v in verdicts.values())


def test_the_falsify_example_finds_the_delayed_pids_collision(tmp_path):
    """examples/falsify-pid-delay.toml, as the README shows it, on a smaller budget: a
    violation (exit 3), the worst point written and replayed to the same robustness, and
    its summary a collision by the rectangles."""
    done = run_cli("falsify", "examples/falsify-pid-delay.toml", "--workers", "0",
                   "--budget", "20", "--out", str(tmp_path), code=3)
    assert re.search(r"^replay: robustness -\S+ \(the same\)$", done.stdout, re.M)
    summary = json.loads((tmp_path / "worst.summary.json").read_text())
    assert summary["collision"] is True
