"""Your own controller: from a file, from a module, from an installed package's entry point.

Each is run from the command line as a user would, on the built-in overtake, and read back
from its .rrd (Rerun's own reader): trajectory, wall times, diagnostics, status.
"""

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import testbench
from testbench.recording import read_recording
from testbench.recording.reader import read_texts

ROOT = Path(__file__).resolve().parent.parent
STANLEY = "examples/stanley.py:Stanley"


def run_cli(*args, cwd=ROOT, pythonpath=()):
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), *map(str, pythonpath)])
    return subprocess.run([sys.executable, "-m", "testbench", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=300)


def one_line_error(result, *words):
    """Exit 2, one line on stderr naming ``words``, no traceback."""
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    for word in words:
        assert word in lines[0], lines[0]
    return lines[0]


def check_overtake(recording: Path, block: str, *, scalars=()):
    """No collision, past the lead car in the left lane, back in the right lane; the
    block's wall times and diagnostics are in the .rrd."""
    summary = json.loads(recording.with_name(recording.stem + ".summary.json").read_text())
    assert summary["collision"] is False and summary["completed"] is True
    series = read_recording(recording)
    t, x = series["signals/x"]
    y, lead_x = series["signals/y"][1], series["signals/lead_x"][1]
    alongside = np.argmin(np.abs(x - lead_x))  # the moment the ego car passes the lead car
    assert x[-1] - lead_x[-1] > 50.0  # well past it
    assert abs(y[alongside] - 7.5) < 0.3  # in the left lane while passing
    assert abs(y[-1] - 2.5) < 0.25 and y.max() < 8.0  # back in the right lane, on the road
    times, walls = series[f"controllers/{block}/wall_time"]
    assert len(walls) == summary["controller_timing"]["calls"] and np.all(walls > 0)
    for name in scalars:
        assert len(series[f"controllers/{block}/{name}"][1]) == len(walls)
    return series, summary


def test_stanley_from_a_file_overtakes_and_is_recorded(tmp_path):
    out = tmp_path / "stanley.rrd"
    result = run_cli("run", "--ctrl", STANLEY, "--duration", "15", "--out", str(out))
    # 3: Stanley has no limit on its steering rate: eq. (25c) of the overtake scenario
    assert result.returncode == 3 and result.stderr == "testbench: requirement violated: eq25c-steering-rate\n", result.stderr
    assert "controller            examples/stanley.py:Stanley" in result.stdout
    series, summary = check_overtake(out, "stanley", scalars=("cross_track", "heading"))
    assert summary["controller_timing"]["calls"] == 300  # 15 s at its 0.05 s period
    # The cross-track error it reports is y - y_ref at its calls (the overtake reference).
    t_call, error = series["controllers/stanley/cross_track"]
    t, y = series["signals/y"]
    y_ref = series["signals/y_ref"][1]
    rows = np.searchsorted(t, t_call)
    assert np.allclose(error, y[rows] - y_ref[rows], atol=1e-9)
    statuses = read_texts(out)["controllers/stanley/status"]
    assert len(statuses) == 300 and {text for _, text in statuses} == {"ok"}


def test_stanley_from_a_module_runs_the_same():
    by_file = testbench.run(None, STANLEY, "overtake", duration=3, record=False)
    by_module = testbench.run(None, "examples.stanley:Stanley", "overtake", duration=3,
                              record=False)
    assert np.array_equal(by_file.signals["y"], by_module.signals["y"])
    assert by_file.ok and by_file.signals["y"][-1] > 7.0


def test_set_reaches_the_settings_table_and_defaults_without_it(tmp_path):
    soft = testbench.run(None, STANLEY, "overtake", duration=4, record=False,
                         overrides=["stanley.k=0.5", "stanley.period=0.1"])
    default = testbench.run(None, STANLEY, "overtake", duration=4, record=False)
    assert len(soft.blocks["stanley"].wall_times) == 40  # period 0.1 s
    assert len(default.blocks["stanley"].wall_times) == 80  # the default 0.05 s
    # A smaller gain turns in later: y after 1 s is lower.
    row = 100
    assert soft.signals["y"][row] < default.signals["y"][row] - 0.3
    # The same settings from a [stanley] table of a scenario file.
    scenario = tmp_path / "mine.toml"
    base = (ROOT / "testbench" / "scenarios" / "overtake.toml").read_text()
    scenario.write_text(base + "\n[stanley]\nk = 0.5\nperiod = 0.1\n")
    from_file = testbench.run(None, STANLEY, scenario, duration=4, record=False)
    assert np.array_equal(from_file.signals["y"], soft.signals["y"])
    # ... and with the controller named by the scenario's own controller key.
    scenario.write_text(base.replace('controller = "pid"', f'controller = "{STANLEY}"')
                        + "\n[stanley]\nk = 0.5\nperiod = 0.1\n")
    by_key = testbench.run(None, None, scenario, duration=4, record=False)
    assert by_key.controller == STANLEY
    assert np.array_equal(by_key.signals["y"], soft.signals["y"])
    scenario.write_text(base + "\n[stanley]\nk = 0.5\nperiod = 0.1\n")
    # The table is only accepted when that controller runs.
    line = one_line_error(run_cli("run", "--ctrl", "pid", "--scenario", str(scenario),
                                  "--no-record"), "unknown key 'stanley'")
    assert str(scenario) in line


@pytest.mark.parametrize("args, words", [
    (["--set", "stanley.kk=1"], ["unknown key 'stanley.kk'", "did you mean 'stanley.k'?"]),
    (["--set", "stanly.k=1"], ["unknown key 'stanly'", "did you mean 'stanley'?"]),
    (["--set", "pidd.kc=1"], ["unknown key 'pidd'"]),
    (["--set", "stanley.k=true"], ["stanley.k = True", "expected a number"]),
    (["--set", "stanley.period=0.015"], ["stanley.period", "multiple of the base step"]),
])
def test_bad_settings_are_one_line(args, words):
    one_line_error(run_cli("run", "--ctrl", STANLEY, "--no-record", *args), *words)


@pytest.mark.parametrize("ctrl, words", [
    ("examples/stanly.py:Stanley", ["'examples/stanly.py': no such file",
                                    "file.py:ClassName"]),
    ("examples/stanley.py:Stanly", ["examples/stanley.py has no class 'Stanly'",
                                    "did you mean 'Stanley'?", "classes in it: Stanley"]),
    ("no_such_package.mod:Thing", ["no module 'no_such_package'", "PYTHONPATH"]),
    ("pdi", ["unknown controller 'pdi'", "did you mean 'pid'?", "file.py:ClassName"]),
    ("examples/stanley.py", ["name the class in it too", "examples/stanley.py:ClassName"]),
])
def test_names_that_load_nothing_are_one_line(ctrl, words):
    one_line_error(run_cli("run", "--ctrl", ctrl, "--no-record"), *words)


def write(tmp_path, text, name="mine.py"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def test_a_file_that_fails_to_import_names_the_file_and_line(tmp_path):
    path = write(tmp_path, """\
        import numpy as np

        class Broken:
            inputs = ("y",)
        oops = undefined_name
        """)
    line = one_line_error(run_cli("run", "--ctrl", f"{path}:Broken", "--no-record"),
                          str(path), "import failed", "NameError", "undefined_name",
                          "(line 5)", "fix the file")
    assert line.startswith("testbench: error: controller")


def test_a_class_that_breaks_the_protocol_is_refused_before_the_run(tmp_path):
    path = write(tmp_path, """\
        class NoStep:
            inputs = ("y",)
            outputs = ("delta",)
            period = 0.1
            def reset(self):
                pass
        """)
    one_line_error(run_cli("run", "--ctrl", f"{path}:NoStep", "--no-record"),
                   "NoStep has no step", "testbench.core.blocks.DiscreteBlock")
    path = write(tmp_path, """\
        class ReadsNothingKnown:
            inputs = ("speed",)
            outputs = ("delta",)
            period = 0.1
            def reset(self):
                pass
            def step(self, t, inputs):
                return [0.0]
        """, "unknown_signal.py")
    one_line_error(run_cli("run", "--ctrl", f"{path}:ReadsNothingKnown", "--no-record"),
                   "reads signal 'speed' but no block provides it")


def test_a_controller_that_raises_is_counted_held_and_recorded(tmp_path):
    path = write(tmp_path, """\
        import numpy as np

        class Flaky:
            '''Steers 0.01 rad, raises from t = 1 s on.'''
            inputs = ("y",)
            outputs = ("delta",)
            period = 0.1
            def __init__(self):
                self.name = "flaky"
            def reset(self):
                pass
            def step(self, t, inputs):
                if t >= 1.0 - 1e-9:
                    raise RuntimeError("lost the lane")
                return np.array([0.01 * (1 + t)])
        """)
    out = tmp_path / "flaky.rrd"
    result = run_cli("run", "--ctrl", f"{path}:Flaky", "--duration", "2", "--out", str(out),
                     "--scenario", "lane-change")
    assert result.returncode == 0, result.stderr
    summary = json.loads(out.with_name("flaky.summary.json").read_text())
    assert summary["controller_errors"] == 10
    assert "RuntimeError: lost the lane" in summary["last_controller_error"]
    t, delta = read_recording(out)["signals/delta"]
    assert np.allclose(delta[t > 0.95], 0.01 * 1.9)  # the output of t = 0.9 s, held
    # It reports no diagnostics of its own: the failed calls are the status rows, t >= 1 s.
    statuses = read_texts(out)["controllers/flaky/status"]
    assert [text for _, text in statuses] == ["error"] * 10
    assert statuses[0][0] == pytest.approx(1.0)


MY_CONTROLLERS = ROOT / "examples" / "my_controllers"


def installed_without_pip(tmp_path: Path) -> Path:
    """The example package made discoverable as pip would: a .dist-info with its entry
    points, read from examples/my_controllers/pyproject.toml, beside the package."""
    import tomllib

    project = tomllib.loads((MY_CONTROLLERS / "pyproject.toml").read_text())["project"]
    info = tmp_path / "site" / "my_controllers-0.1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\n"
                                   f"Version: {project['version']}\n")
    group = project["entry-points"]["testbench.controllers"]
    (info / "entry_points.txt").write_text(
        "[testbench.controllers]\n" + "".join(f"{k} = {v}\n" for k, v in group.items()))
    return info.parent


def test_an_installed_entry_point_is_listed_and_runs(tmp_path):
    site = installed_without_pip(tmp_path)
    path = (site, MY_CONTROLLERS)
    listing = run_cli("list", pythonpath=path)
    assert listing.returncode == 0, listing.stderr
    line = next(l for l in listing.stdout.splitlines() if l.strip().startswith("pure-pursuit"))
    assert "Pure pursuit lateral control" in line and "package my-controllers" in line
    assert "pure-pursuit" not in run_cli("list").stdout  # not installed: not listed
    out = tmp_path / "pp.rrd"
    result = run_cli("run", "--ctrl", "pure-pursuit", "--duration", "15", "--out", str(out),
                     "--set", "pure_pursuit.lookahead=25", pythonpath=path)
    assert result.returncode == 3 and result.stderr == "testbench: requirement violated: eq25c-steering-rate\n", result.stderr  # eq. (25c)
    check_overtake(out, "pure-pursuit")  # it declares no diagnostics: none recorded
    assert "pure-pursuit" in read_texts(out)["run/status"][0][1]
    one_line_error(run_cli("run", "--ctrl", "pure-pursuit", "--no-record", "--set",
                           "pure_pursuit.lookahed=3", pythonpath=path),
                   "did you mean 'pure_pursuit.lookahead'?")
    one_line_error(run_cli("run", "--ctrl", "pure-pursit", "--no-record", pythonpath=path),
                   "did you mean 'pure-pursuit'?")


def readme_section() -> str:
    text = (ROOT / "README.md").read_text()
    start = text.index("### A controller or a plant in Python")
    return text[start:text.index("\n#", start + 1)]


def test_every_command_of_the_readme_section_works(tmp_path):
    """The section's commands, as shown (the package made discoverable as pip would)."""
    section = readme_section()
    commands = [line.strip().split()[1:] for line in section.splitlines()
                if line.startswith("    testbench ")]
    assert len(commands) == 5
    path = (installed_without_pip(tmp_path), MY_CONTROLLERS)
    for args in commands:
        extra = ["--no-record"] if args[0] == "run" else []
        result = run_cli(*args, *extra, pythonpath=path)
        # a run exits 3: none of these controllers limits its steering rate, eq. (25c)
        assert result.returncode == (3 if args[0] == "run" else 0), (args, result.stderr)
        if args[0] == "run":
            assert "collision             no" in result.stdout, args
            final_y = re.search(r"final y +([-\d.]+) m", result.stdout)
            assert abs(float(final_y[1]) - 2.5) < 0.25, (args, result.stdout)  # back right
        else:
            assert "pure-pursuit" in result.stdout
    # The [stanley] table it shows is accepted under Stanley, refused under the PID.
    toml = section.split("```toml\n")[1].split("```")[0]
    scenario = tmp_path / "with_table.toml"
    scenario.write_text((ROOT / "testbench/scenarios/overtake.toml").read_text() + "\n" + toml)
    assert run_cli("run", "--ctrl", STANLEY, "--scenario", str(scenario), "--duration", "1",
                   "--no-record").returncode == 3  # accepted; Stanley breaks eq. (25c)
    one_line_error(run_cli("run", "--scenario", str(scenario), "--no-record"),
                   "unknown key 'stanley'")
    # The error messages it quotes are the ones a user gets.
    for quoted, args in [
        ("unknown key 'stanley.kk': did you mean 'stanley.k'?", ["--set", "stanley.kk=1"]),
        ("controller 'examples/stanley.py:Stanly': examples/stanley.py has no class 'Stanly' "
         "(did you mean 'Stanley'?)", ["--ctrl", "examples/stanley.py:Stanly"]),
    ]:
        assert quoted in " ".join(section.split())
        ctrl = [] if "--ctrl" in args else ["--ctrl", STANLEY]
        assert quoted in run_cli("run", *ctrl, *args, "--no-record").stderr


def test_a_broken_entry_point_is_listed_as_such_and_refused_in_one_line(tmp_path):
    info = tmp_path / "site" / "broken_pkg-1.0.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-pkg\nVersion: 1.0\n")
    (info / "entry_points.txt").write_text(
        "[testbench.controllers]\nbroken = no_such_module_here:Thing\n")
    listing = run_cli("list", pythonpath=[info.parent])
    assert listing.returncode == 0, listing.stderr
    line = next(l for l in listing.stdout.splitlines() if l.strip().startswith("broken"))
    assert "package broken-pkg: cannot be loaded" in line and "no_such_module_here" in line
    one_line_error(run_cli("run", "--ctrl", "broken", "--no-record", pythonpath=[info.parent]),
                   "no module 'no_such_module_here'", "entry point 'broken'",
                   "package broken-pkg")
