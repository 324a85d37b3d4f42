"""Your own plant class as PLANT (``file.py:Class``, ``module:Class``), beside built-in
names, .fmu and .ssp: run from the command line, checked against the exact circle and
against the built-in kinematic bicycle (the same equations, integrated by RK4)."""

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np

import testbench
from testbench.recording import read_recording

ROOT = Path(__file__).resolve().parent.parent
UNICYCLE = "examples/unicycle.py:Unicycle"


def run_cli(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "testbench", *args], capture_output=True,
                          text=True, cwd=ROOT, env=env, timeout=300)


def test_open_loop_drives_the_exact_circle(tmp_path):
    """Constant delta: a circle of radius l / tan(delta) from (0, y0), heading 0."""
    out = tmp_path / "circle.rrd"
    result = run_cli("run", UNICYCLE, "--ctrl", "none", "--scenario", "lane-change",
                     "--duration", "3", "--out", str(out), "--set", "open_loop.values=[0.05]",
                     "--set", "plant.v=20", "--set", "plant.l=3")
    assert result.returncode == 0, result.stderr
    assert "unicycle.py:Unicycle (Python class)" in result.stdout
    series = read_recording(out)
    t, x = series["signals/x"]
    y, theta = series["signals/y"][1], series["signals/theta"][1]
    radius, rate = 3 / math.tan(0.05), 20 * math.tan(0.05) / 3
    # The controller's output acts from tick 0 (latency zero): the arc starts at t = 0.
    assert np.allclose(theta, rate * t, atol=1e-9)
    assert np.allclose(x, radius * np.sin(rate * t), atol=1e-9)
    assert np.allclose(y, 2.5 + radius * (1 - np.cos(rate * t)), atol=1e-9)


def test_under_pid_it_follows_the_builtin_bicycle():
    """Same equations, exact arcs against RK4 with 1 ms substeps: within 1e-5 m over the
    overtake and back."""
    mine = testbench.run(UNICYCLE, "pid", "overtake", duration=15, record=False)
    builtin = testbench.run("kinematic-bicycle", "pid", "overtake", duration=15, record=False,
                            overrides=['plant.implementation="python"'])
    assert mine.ok and not mine.summary.collision
    for signal in ("x", "y", "theta"):
        assert np.max(np.abs(mine.signals[signal] - builtin.signals[signal])) < 1e-5
    assert abs(mine.signals["y"][-1] - 2.5) < 0.25  # passed and back


def test_plant_parameters_and_errors(tmp_path):
    line = run_cli("run", UNICYCLE, "--ctrl", "pid", "--no-record", "--set", "plant.vv=3")
    assert line.returncode == 2 and len(line.stderr.strip().splitlines()) == 1
    assert ("plant 'examples/unicycle.py:Unicycle': unknown parameter 'vv' (did you mean "
            "'v'?); known parameters: v, l, x0, y0, theta0") in line.stderr
    missing = run_cli("run", "examples/unicycel.py:Unicycle", "--no-record")
    assert missing.returncode == 2 and "'examples/unicycel.py': no such file" in missing.stderr
    mapped = run_cli("run", UNICYCLE, "--map", "delta=steer", "--no-record")
    assert mapped.returncode == 2 and "drop plant.map" in mapped.stderr


def test_a_plant_with_from_parameters_gets_the_plant_table(tmp_path):
    """The twins' constructor: ``from_parameters(parameters, period, name)``."""
    (tmp_path / "drift.py").write_text(textwrap.dedent("""\
        import numpy as np

        class Drift:
            '''Moves sideways at plant.rate m/s whatever delta is.'''
            inputs = ("delta",)
            outputs = ("x", "y", "theta")

            @classmethod
            def from_parameters(cls, parameters, period, name):
                plant = cls()
                plant.rate, plant.period, plant.name = parameters["rate"], period, name
                return plant

            def reset(self):
                self.y = 1.0

            def set_inputs(self, values):
                pass

            def do_step(self, t, dt):
                self.y += self.rate * dt

            def get_outputs(self):
                return np.array([0.0, self.y, 0.0])
        """))
    scenario = tmp_path / "drift.toml"
    scenario.write_text('duration = 1.0\ncontroller = "pid"\n[plant]\nrate = 2.0\nperiod = 0.02\n')
    out = tmp_path / "drift.rrd"
    result = run_cli("run", f"{tmp_path / 'drift.py'}:Drift", "--scenario", str(scenario),
                     "--out", str(out))
    assert result.returncode == 0, result.stderr
    t, y = read_recording(out)["signals/y"]
    assert np.allclose(y, 1.0 + 2.0 * np.floor(t / 0.02 + 1e-9) * 0.02)  # 0.02 s steps
    assert json.loads(out.with_name("drift.summary.json").read_text())["completed"]
