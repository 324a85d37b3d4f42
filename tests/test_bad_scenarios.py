"""Bad scenario files and command-line values: one line naming the file and the field, with
what to do, exit code 2, before anything runs. One example of each rule; the fuzzer
(test_fuzz.py) checks that nothing else slips through as a traceback."""

from __future__ import annotations

import pytest

from testbench.cli import main
from testbench.config.scenario import SCENARIO_DIR


def _error_line(capsys, args: list[str]) -> str:
    capsys.readouterr()
    code = main(args)
    err = capsys.readouterr().err
    assert code == 2, err
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("testbench: error: "), err
    return lines[0]


@pytest.fixture
def scenario_file(tmp_path):
    """Write lane-change.toml with one line replaced or added; returns the path."""
    def write(old: str | None, new: str, table: str | None = None) -> str:
        text = (SCENARIO_DIR / "lane-change.toml").read_text()
        if old is not None:
            assert old in text, old
            text = text.replace(old, new, 1)
        elif table is not None:
            text = text.replace(f"[{table}]\n", f"[{table}]\n{new}\n", 1) \
                if f"[{table}]" in text else text + f"\n[{table}]\n{new}\n"
        else:
            text = new + "\n" + text
        path = tmp_path / "bad.toml"
        path.write_text(text)
        return str(path)
    return write


# (old line or None, new line, table to add it to, ctrl, words in the message)
FILE_CASES = {
    "unknown key": (None, "duraton = 2.0", None, "pid", ["unknown key 'duraton'",
                                                           "did you mean 'duration'?"]),
    "unknown table key": (None, "kcc = 0.1", "pid", "pid", ["unknown key 'pid.kcc'",
                                                             "did you mean 'pid.kc'?"]),
    "unknown table": (None, "v = 1", "plnt", "pid", ["unknown key 'plnt'"]),
    "wrong type": ("duration = 1.5", 'duration = "long"', None, "pid",
                   ["duration = 'long'", "expected a number"]),
    "nan": ("kc = 0.13", "kc = nan", None, "pid", ["pid.kc = nan", "expected a finite number"]),
    "inf": (None, "gap = inf", "lead", "pid", ["lead.gap = inf", "expected a finite number"]),
    "zero duration": ("duration = 1.5", "duration = 0", None, "pid",
                      ["duration = 0.0", "must be a positive number"]),
    "negative period": ("period = 0.1", "period = -0.1", None, "pid",
                        ["pid.period = -0.1", "must be a positive number"]),
    "not a multiple": ("period = 0.1", "period = 0.015", None, "pid",
                       ["pid.period = 0.015 s is not a whole multiple of the base step",
                        "use a multiple such as"]),
    "base step below 1 ns": ("base_step = 0.01", "base_step = 1e-12", None, "pid",
                             ["base_step = 1e-12 s", "between 1 ns"]),
    "too many ticks": ("duration = 1.5", "duration = 1e6", None, "pid",
                       ["duration = 1000000.0 s is 100000000 base steps",
                        "shorten the duration or raise base_step"]),
    "too long": ("duration = 1.5", "duration = 1e300", None, "pid",
                 ["duration = 1e+300 s", "too long"]),
    "latency longer than the run": (None, "latency = 5.0", None, "pid",
                                    ["latency = 5.0", "longer than the run"]),
    "too many lanes": (None, "lanes = 1000000", "road", "pid",
                       ["road.lanes = 1000000", "at most 100 lanes"]),
    "unknown controller": ('controller = "pid"', 'controller = "pdi"', None, None,
                           ["unknown controller 'pdi'", "did you mean 'pid'?"]),
    "unknown model": ('model = "kinematic-bicycle"', 'model = "kinematic-bicylce"', None, "pid",
                      ["unknown model 'kinematic-bicylce'", "did you mean 'kinematic-bicycle'"]),
    "unknown parameter": ("v = 30.0", "vv = 30.0", None, "pid",
                          ["unknown parameter 'vv'", "did you mean 'v'"]),
    "horizon below 1": ("N = 10", "N = 0", None, "mpc", ["N = 0", ">= 1"]),
    "lower limit above upper": ('y_min = "none"\ny_max = "none"', "y_min = 9.0\ny_max = 1.0",
                                None, "mpc", ["y_min = 9.0", "is above y_max = 1.0"]),
    "mpc period too long": ("T = 0.1", "T = 1e300", None, "mpc", ["mpc.T = 1e+300 s",
                                                                   "too long"]),
    "not TOML": ("[pid]", "[pid", None, "pid", ["not valid TOML"]),
}
# The MPC settings are checked by controllers/mpc, whose messages name the field but not
# the file (left to its owners).
NAMES_NO_FILE = {"horizon below 1", "lower limit above upper", "unknown controller"}


@pytest.mark.parametrize("case", list(FILE_CASES))
def test_a_bad_scenario_file_is_one_line(capsys, scenario_file, case):
    old, new, table, ctrl, words = FILE_CASES[case]
    path = scenario_file(old, new, table)
    args = ["run", "--scenario", path, "--no-record"] + (["--ctrl", ctrl] if ctrl else [])
    line = _error_line(capsys, args)
    if case not in NAMES_NO_FILE:
        assert path in line, line
    for word in words:
        assert word in line, line


@pytest.mark.parametrize(("args", "words"), [
    (["--set", "plant.v=nan"], ["v=nan", "parameter v must be finite"]),
    (["--set", "pid.kc=inf"], ["pid.kc = inf", "finite"]),
    (["--set", "duration=-1"], ["duration = -1", "positive"]),
    (["--set", "road.lanes=0"], ["road", "at least one lane"]),
    (["--set", "plant.period=0.015"], ["plant.period = 0.015 s is not a whole multiple"]),
    (["--duration", "inf"], ["duration = inf", "finite"]),
    (["--duration", "1e8"], ["duration", "base steps"]),
    (["--duration", "1e12"], ["duration", "too long"]),
    (["--latency", "1e300"], ["latency = '1e300'", "longer than the run"]),
    (["--latency", "-0.1"], ["latency", ">= 0"]),
    (["--set", "plant.map.delta=3"], ["plant.map.delta = 3", "expected a text"]),
    (["--map", "delta"], ["--map 'delta'", "write it as signal=variable"]),
    (["--map", "delta=nothere"], ["'nothere', which does not exist"]),
    (["--set", "lead=1"], ["'lead' must be a table"]),
    (["--set", "plant.v.w=1"], ["'plant.v' is a value, not a table"]),
    (["--set", "plant.w={a = 1}"], ["plant.w", "a model parameter must be a number"]),
    (["--ctrl", "mpc", "--set", "mpc.N=-3"], ["N = -3", ">= 1"]),
    # [mpc] is checked in a run without an MPC too (which does not load the MPC's settings)
    (["--ctrl", "pid", "--set", "mpc.Nx=3"], ["unknown key 'mpc.Nx'", "did you mean 'mpc.N'"]),
    (["--ctrl", "pid", "--set", 'mpc.N="ten"'], ["mpc.N = 'ten'", "expected a whole number"]),
    (["--ctrl", "pid", "--set", "mpc.delta_max=[1]"], ["mpc.delta_max = [1]", "expected a number"]),
    (["--ctrl", "pid", "--set", "mpc.T=1e300"], ["mpc.T = 1e+300 s", "too long"]),
])
def test_bad_set_and_map_values_are_one_line(capsys, args, words):
    line = _error_line(capsys, ["run", "--scenario", "lane-change", "--no-record", *args])
    for word in words:
        assert word in line, line
