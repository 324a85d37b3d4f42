"""Property-based fuzzing of what a user types: scenario files, ``--set`` and ``--map``.

Whatever the input, ``testbench run`` ends with exit code 0, 1 or 2 and, when it fails,
one line on stderr -- never a traceback. The examples run in process through
``testbench.cli.main`` (what ``python -m testbench`` calls), with short runs, so a few
hundred of them take seconds. ``derandomize=True`` makes the examples the same on every
machine, so CI is deterministic; locally, ``FUZZ_EXAMPLES=3000 FUZZ_RANDOM=1`` searches
longer and afresh.

Values that would only make a valid run long (a huge duration, a tiny integration step)
come from short lists instead of the whole float range: the property is about bad input,
not about how long a legitimate 10^6 s run takes.
"""

from __future__ import annotations

import math
import os
import string
import warnings
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from testbench.cli import main
from testbench.config.scenario import SCENARIO_DIR

try:
    import controllers.mpc  # noqa: F401 - only whether the MPC family is there
    HAVE_MPC = True
except ImportError:  # the MPC controllers are optional while they are being written
    HAVE_MPC = False

EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "120"))
RANDOM = bool(os.environ.get("FUZZ_RANDOM"))  # set it to search new examples, not CI's
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize=not RANDOM, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])

CONTROLLERS = ["pid", "none", *(["mpc", "mpc-sloped"] if HAVE_MPC else [])]

# --- values ------------------------------------------------------------------------------------

NASTY = [0, -1, -0.5, 0.0, -0.0, math.nan, math.inf, -math.inf, 1e-300, "", "none", "abc",
         "1.5", True, False, [], [1, 2], ["a"], {"a": 1}, {}]
HUGE = [1e300, -1e300, 1e20, 2**63, -(2**63)]
short_text = st.text(alphabet=string.ascii_letters + string.digits + "-_. /", max_size=12)


class Values:
    """The value strategies, ``bounded`` or not.

    Unbounded, a number may be anything (1e300, 2**63, any float). Bounded, numbers stay
    within +-1000 apart from each field's own good values: for the runs that record, as the
    recording's memory grows with the size of the scene (and a 1e9 m gap takes GBs).
    """

    def __init__(self, bounded: bool) -> None:
        self.bounded = bounded
        if bounded:
            self.any_number = st.one_of(st.integers(-1000, 1000), st.floats(-1000, 1000),
                                        st.just(math.nan))
            self.nasty = st.sampled_from(NASTY)
        else:
            self.any_number = st.one_of(st.integers(-(10**20), 10**20),
                                        st.floats(allow_nan=True, allow_infinity=True))
            self.nasty = st.sampled_from(NASTY + HUGE)
        self.leaf = st.one_of(self.nasty, self.any_number, short_text, st.booleans())
        # Text, booleans, lists and tables (of anything): never a number, so never a long
        # valid run, whichever field they land in.
        containers = st.recursive(
            st.one_of(st.lists(self.leaf, max_size=3),
                      st.dictionaries(short_text, self.leaf, max_size=3)),
            lambda inner: st.one_of(st.lists(inner, max_size=3),
                                    st.dictionaries(short_text, inner, max_size=3)),
            max_leaves=5)
        self.shapes = st.one_of(short_text, st.booleans(), containers)
        self.anything = st.one_of(self.leaf, self.shapes)

    def values(self, *good: Any) -> st.SearchStrategy:
        """The field's own good values, a nasty one or a value of the wrong shape. Fields
        whose valid values set how long a run takes (or its cost) use only this."""
        return st.one_of(st.sampled_from(good), st.sampled_from(NASTY), self.shapes)

    def numbers(self, *good: float) -> st.SearchStrategy:
        """A numeric field that does not change how long a run takes: any number goes."""
        return st.one_of(self.values(*good), self.nasty, self.any_number)


def make_schema(v: Values) -> dict[str, dict[str, st.SearchStrategy]]:
    """Every scenario key the testbench knows (table "" is the top level), with values."""
    values, numbers = v.values, v.numbers
    return {
        "": {
            "name": values("fuzz", "lane-change"),
            "description": values("fuzzed"),
            "controller": values(*CONTROLLERS, "pidd", "mpc-elipitcal", "nobody"),
            "latency": values("zero", "measured", 0.0, 0.02, 0.1, "soon", -0.01, 5.0),
            "duration": values(0.1, 0.2, 0.3, 0.015, 1e-9, 1e12, 1e9, 1e300),
            "base_step": values(0.01, 0.02, 0.05, 0.1, 0.015, 1e-12, 1e-9, 1e300),
        },
        "road": {"lane_width": numbers(5.0, 3.5), "friction": numbers(0.8, 0.1),
                 "lanes": values(1, 2, 3, 0, -1, 101, 10**6)},
        "plant": {
            "model": values("kinematic-bicycle", "kinematic-bicycel", "lead-vehicle",
                            "nothere.fmu", "models", "", "/"),
            "implementation": values("fmu", "python", "fmuu", "c"),
            "fmi_version": values(2, 3, 1, 4, 2.0, "3"),
            "period": values(0.01, 0.02, 0.1, 0.015, 0.001),
            "map": values({}, {"delta": "delta"}, {"delta": "steer"}, {"y": "x"},
                          {"speed": "v"}, {"delta": 3}, {"": ""}),
            "v": numbers(30.0, 25.0, 1e308), "l": numbers(4.7, 1e-300), "x0": numbers(0.0),
            "y0": numbers(2.5, 7.5), "theta0": numbers(0.0, 0.1),
            "fail_at_time": numbers(-1.0, 0.1, 0.0, 0.05),
            "integration_step": values(0.001, 0.01, 0.005, 1e-12, 1e-300),
        },
        "lead": {"enabled": values(True, False), "gap": numbers(50.0, 0.0, 1.0),
                 "y": numbers(2.5), "v": numbers(20.0, 30.0)},
        "reference": {"y": numbers(2.5, 7.5), "passing_y": numbers(7.5, 2.5)},
        "pid": {"kc": numbers(0.13), "ki": numbers(0.001), "kd": numbers(0.035),
                "delta_max": numbers(0.39, 0.0, -0.1),
                "period": values(0.1, 0.05, 0.01, 0.3, 0.015)},
        "open_loop": {
            "times": values([0.0], [0.0, 0.1], [0.1, 0.0], [], [0.0, math.nan]),
            "values": values([0.0], [0.0, 0.1], [0.1], [math.inf, 0.0]),
            "amplitude": numbers(0.0, 0.1), "frequency": numbers(0.0, 1.0),
            "period": values(0.01, 0.1, 0.003),
        },
        "mpc": {
            "N": values(1, 2, 3, 5, 0, -1, 1.5, "10"),
            "T": values(0.1, 0.2, 0.3, 0.015, 1e300),
            "period": values(0.1, 0.2, "none", 0.015, 1e300),
            "qp_iter_limit": values(10, 100, 0, -1),
            "sqp_max_iter": values(1, 5, 0, -3),
            "q": numbers(1.0, 0.0), "v": numbers(30.0), "l": numbers(4.7),
            "y_ref": numbers(7.5), "delta_max": values(0.39, "none", 0.0, -1.0),
            "delta_rate_max": values(0.05, "none"), "y_min": values(1.5, 9.0, "none"),
            "y_max": values(8.5, 1.0, "none"), "theta_max": values(0.785, "none", 0.0),
            "x_s": values("none", 10.0, -1.0), "y_s": numbers(4.5),
            "slope_deg": numbers(22.5, 90.0, 91.0, 0.0), "friction": numbers(0.8),
            "big_m": numbers(1000.0), "gamma1": values("none", 1.5),
        },
    }


# Keys whose valid values set how long a run takes or what it costs (mpc.N: a dense QP of
# N^2; road.lanes: the recording draws every lane); their values come from short lists.
TIMED_KEYS = {"duration", "base_step", "plant.period", "pid.period", "open_loop.period",
              "plant.integration_step", "mpc.N", "mpc.T", "mpc.period", "mpc.qp_iter_limit",
              "mpc.sqp_max_iter", "road.lanes"}

UNBOUNDED, BOUNDED = Values(bounded=False), Values(bounded=True)
SCHEMAS = {False: make_schema(UNBOUNDED), True: make_schema(BOUNDED)}
KEYS = [(table, key) for table, fields in SCHEMAS[False].items() for key in fields]


@st.composite
def typo(draw: st.DrawFn, name: str) -> str:
    """``name`` with one slip of the keyboard: a letter dropped, doubled, swapped or changed."""
    if not name:
        return "x"
    i = draw(st.integers(0, len(name) - 1))
    kind = draw(st.sampled_from(["drop", "double", "swap", "change", "case"]))
    if kind == "drop":
        return name[:i] + name[i + 1:] or "x"
    if kind == "double":
        return name[:i] + name[i] + name[i:]
    if kind == "swap" and i + 1 < len(name):
        return name[:i] + name[i + 1] + name[i] + name[i + 2:]
    if kind == "case":
        return name.upper()
    return name[:i] + draw(st.sampled_from("aeioursz_")) + name[i + 1:]


# --- scenario files ----------------------------------------------------------------------------

def toml_value(value: Any) -> str:
    """A value as TOML text (tomllib only reads); tables inline, keys always quoted."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{toml_value(str(k))} = {toml_value(v)}"
                               for k, v in value.items()) + "}"
    raise TypeError(value)


def toml_document(data: dict[str, Any]) -> str:
    """Top-level keys first, then one [table] per dict (so nested tables stay nested)."""
    lines = [f"{toml_value(k)} = {toml_value(v)}" for k, v in data.items()
             if not isinstance(v, dict)]
    for name, table in data.items():
        if isinstance(table, dict):
            lines.append(f"[{toml_value(name)}]")
            lines += [f"{toml_value(k)} = {toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def base_tables(name: str) -> dict[str, Any]:
    import tomllib

    return tomllib.loads((SCENARIO_DIR / f"{name}.toml").read_text())


@st.composite
def edits(draw: st.DrawFn, bounded: bool) -> tuple[str, str, Any]:
    """One edit of a scenario: (table, key, value); value ``...`` deletes the key."""
    v, schema = (BOUNDED if bounded else UNBOUNDED), SCHEMAS[bounded]
    choice = draw(st.integers(0, 9))
    table, key = draw(st.sampled_from(KEYS))
    if choice <= 5:  # a real key, a value of its own kind or a nasty one
        return table, key, draw(schema[table][key])
    if choice == 6:  # a typo of a real key (which may hit another real key: bounded values)
        return table, draw(typo(key)), draw(v.values(0.2) if bounded else v.leaf)
    if choice == 7:  # a typo of a table's name, or a table replaced by a value
        if table and draw(st.booleans()):
            return "", table, draw(v.leaf)
        return draw(typo(table or "plant")), key, draw(v.leaf)
    if choice == 8:  # delete
        return table, key, ...
    return table, draw(short_text), draw(v.shapes)  # a key nobody knows (or a real one)


@st.composite
def scenario_files(draw: st.DrawFn, bounded: bool = False) -> str:
    """A built-in scenario with a few random edits, written as TOML (or raw garbage)."""
    if draw(st.integers(0, 19)) == 0:
        return draw(st.text(max_size=60))  # not TOML at all, or TOML of the wrong shape
    data = base_tables(draw(st.sampled_from(["lane-change", "overtake"])))
    data["duration"] = 0.2
    for table, key, value in draw(st.lists(edits(bounded), min_size=1, max_size=4)):
        target = data if not table else data.setdefault(table, {})
        if not isinstance(target, dict):
            continue
        if value is ...:
            target.pop(key, None)
        else:
            target[key] = value
    return toml_document(data)


# --- --set and --map ---------------------------------------------------------------------------

SET_TEXT = ["25", "0.3", "-1", "0", "nan", "inf", "-inf", "1e300", "1e-300", "true", "false",
            '"wet"', "[1, 2]", "[]", "{a = 1}", "none", "", " ", "=", "[", '"', "0.015", "2"]


GOOD_SETS = ["plant.v=25", "plant.y0=7.5", "plant.implementation=\"python\"",
             "plant.fmi_version=2", "pid.kc=0.2", "pid.period=0.05", "lead.gap=30",
             "reference.y=7.5", "road.friction=0.1", "mpc.N=3", "mpc.q=2",
             "plant.fail_at_time=0.1", "plant.v=1e308", "latency=0.02", "base_step=0.02"]


@st.composite
def set_options(draw: st.DrawFn) -> str:
    kind = draw(st.integers(0, 9))
    if kind >= 6:  # a valid override: the run goes ahead, with it
        return "--set=" + draw(st.sampled_from(GOOD_SETS))
    table, key = draw(st.sampled_from(KEYS))
    dotted = f"{table}.{key}" if table else key
    if kind == 4:
        dotted = draw(typo(dotted))
    elif kind == 5:
        dotted = draw(st.sampled_from(["", ".", "a..b", "plant.", ".v", "plant.map.delta.x",
                                       "plant.v.w", " duration ", "mpc.N.M"]))
    if dotted in TIMED_KEYS:  # their valid values set how long the run takes: a short list
        value = draw(st.sampled_from(SET_TEXT))
    else:
        value = draw(st.one_of(st.sampled_from(SET_TEXT), st.builds(str, UNBOUNDED.any_number),
                               short_text))
    sep = draw(st.sampled_from(["=", "=", "=", "", "=="]))
    return f"--set={dotted}{sep}{value}"


SIGNALS = ["delta", "x", "y", "theta", "y_ref", "lead_x", "speed", "", " "]
VARIABLES = ["delta", "x", "y", "theta", "v", "l", "time", "steer", "fail_at_time", "", " "]


@st.composite
def map_options(draw: st.DrawFn) -> str:
    if draw(st.integers(0, 2)) == 0:  # valid (identity) mappings
        return "--map=" + draw(st.sampled_from(["delta=delta", "y=y", "x=x", "theta=theta"]))
    signal = draw(st.one_of(st.sampled_from(SIGNALS), short_text))
    variable = draw(st.one_of(st.sampled_from(VARIABLES), short_text))
    sep = draw(st.sampled_from(["=", "=", ":", "", "=="]))
    return f"--map={signal}{sep}{variable}"


# --- the property ------------------------------------------------------------------------------

def run_cli(capsys: pytest.CaptureFixture, args: list[str]) -> None:
    """Run ``testbench ARGS``; the property: exit 0, 1, 2 or 3 (a requirement violated) and,
    when not 0, one clean line."""
    capsys.readouterr()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            code = main(args)
        except SystemExit as exit_:  # argparse: a malformed command line
            code = exit_.code
            assert code == 2, (args, code)
            event("exit code 2 (argparse)")
            return
    _, err = capsys.readouterr()
    # A warning would reach a user's terminal as more lines beside the one line, but absurd
    # yet accepted values cause some (plant.l = 1e-300 overflows numpy in the metrics and
    # the MPC): they are counted (pytest --hypothesis-show-statistics), not failures.
    for w in caught:
        event(f"warning from {Path(w.filename).name}: {w.message}")
    assert code in (0, 1, 2, 3), (args, code, err)  # 3: a requirement violated
    event(f"exit code {code}")
    assert "Traceback" not in err and "internal error" not in err, (args, err)
    lines = err.strip().splitlines()
    if code == 0:
        assert not [line for line in lines if "error" in line.lower()], (args, err)
        return
    assert len(lines) == 1, (args, err)
    prefix = {1: "testbench: run failed: ", 2: "testbench: error: ",
              3: "testbench: requirement violated: "}[code]
    assert lines[0].startswith(prefix), (args, err)


@pytest.fixture
def scenario_file(tmp_path: Path) -> Path:
    return tmp_path / "fuzz.toml"


@FUZZ
@given(text=scenario_files(), ctrl=st.sampled_from([None, *CONTROLLERS]))
def test_fuzzed_scenario_files_fail_well(capsys, scenario_file, text, ctrl):
    scenario_file.write_text(text, encoding="utf-8")
    args = ["run", "--scenario", str(scenario_file), "--no-record"]
    if ctrl is not None:
        args += ["--ctrl", ctrl]
    run_cli(capsys, args)


@settings(FUZZ, max_examples=max(EXAMPLES // 4, 10))
@given(text=scenario_files(bounded=True), ctrl=st.sampled_from([None, *CONTROLLERS]))
def test_fuzzed_scenario_files_fail_well_when_recorded(capsys, scenario_file, text, ctrl):
    """As above, recording, so a bad value meets the recorder too (bounded numbers)."""
    scenario_file.write_text(text, encoding="utf-8")
    args = ["run", "--scenario", str(scenario_file), "--out",
            str(scenario_file.with_suffix(".rrd"))]
    if ctrl is not None:
        args += ["--ctrl", ctrl]
    run_cli(capsys, args)


@FUZZ
@given(options=st.lists(st.one_of(set_options(), map_options()), min_size=1, max_size=4),
       scenario=st.sampled_from(["lane-change", "overtake"]),
       ctrl=st.sampled_from(CONTROLLERS),
       duration=st.one_of(st.just("0.2"), st.sampled_from(
           ["0.1", "0", "-1", "nan", "inf", "0.015", "1e300", "abc", "", "1e-9"])),
       latency=st.sampled_from([None, "zero", "measured", "0.02", "-1", "nan", "soon", ""]))
def test_fuzzed_set_and_map_values_fail_well(capsys, options, scenario, ctrl, duration,
                                             latency):
    args = ["run", "--scenario", scenario, "--ctrl", ctrl, "--no-record",
            f"--duration={duration}", *options]
    if latency is not None:
        args.append(f"--latency={latency}")
    run_cli(capsys, args)


def test_the_fuzzers_reach_a_real_run(capsys, scenario_file):
    """The strategies are not all rejects: the unedited base scenarios run (exit 0)."""
    for name in ("lane-change", "overtake"):
        data = base_tables(name)
        data["duration"] = 0.2
        scenario_file.write_text(toml_document(data))
        capsys.readouterr()
        assert main(["run", "--scenario", str(scenario_file), "--no-record"]) == 0


def _exit_code_and_stderr(capsys, args):
    capsys.readouterr()
    code = main(args)
    return code, capsys.readouterr().err


@pytest.mark.filterwarnings("error::RuntimeWarning")  # the map's float32 cast overflowed
def test_a_far_lead_car_is_recorded(capsys, tmp_path):
    """Found by fuzzing: lane dashes over 1e300 m raised ValueError (1e9 m took ~8 GB)."""
    out = tmp_path / "far.rrd"
    code, err = _exit_code_and_stderr(capsys, [
        "run", "--scenario", "overtake", "--duration", "0.2", "--set", "lead.gap=1e300",
        "--out", str(out)])
    assert code == 0, err
    assert out.stat().st_size < 2_000_000


def test_a_car_near_the_float_limit_is_summarized(capsys):
    """Found by fuzzing: the clearance pruning kept no candidate and min() raised."""
    code, err = _exit_code_and_stderr(capsys, [
        "run", "--scenario", "overtake", "--duration", "0.2", "--no-record",
        "--set", "plant.x0=4.49e307"])
    assert code in (0, 1, 3), err  # 3: the cars are at one place (their length lost to rounding)
    assert "internal error" not in err and len(err.strip().splitlines()) <= 1
