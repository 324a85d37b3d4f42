"""The compiled tick loop (``testbench.master.fast_loop``) runs exactly as the Python path.

Every case runs twice, through the compiled loop (the default) and the Python path
(``TESTBENCH_PYTHON_LOOP=1``), and every signal, every block's call log and diagnostics, the
observers' calls, the failure and the end must be equal, bit for bit (``np.array_equal``).
An observer with ``steps_complete`` shows that the compiled loop really ran (the Python
path never calls it). The FMUs are real, compiled from our C sources; the broken ones are
the corpus of ``tests/fmu_corpus.py`` (a doStep error, a discard, a NaN output).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fmu_corpus as corpus
import testbench
from models.lead_vehicle import LeadVehicle
from reference_fmus import build as build_reference
from testbench.config.scenario import load_scenario
from testbench.core.errors import ModelError
from testbench.core.native import cached_library
from testbench.fmi.build import build_fmu, find_c_compiler
from testbench.fmi.cs_plant import FmuPlant
from testbench.master import fast_loop
from testbench.master.algorithm import FixedStepAlgorithm

pytestmark = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")


class Events:
    """An observer that writes down every call, in order; it takes rows in stretches from
    the compiled loop (``steps_complete``, written down as its rows and as a stretch)."""

    def __init__(self) -> None:
        self.calls: list[tuple] = []
        self.batches: list[tuple[int, int]] = []

    def steps_complete(self, first: int, last: int) -> None:
        self.batches.append((first, last))
        self.calls.extend(("row", tick) for tick in range(first, last + 1))

    def start(self, info) -> None:
        self.calls.append(("start", info.n_ticks))

    def step_complete(self, tick: int) -> None:
        self.calls.append(("row", tick))

    def block_stepped(self, tick: int, block, wall_time: float) -> None:
        self.calls.append(("block", tick, block.name))

    def finish(self, last_tick: int, failure: str | None) -> None:
        self.calls.append(("finish", last_tick, failure))


def run_both(monkeypatch: pytest.MonkeyPatch, *args, **kwargs) -> tuple[dict, dict]:
    """The same run through the compiled loop and the Python path."""
    out = {}
    for path in ("compiled", "python"):
        if path == "python":
            monkeypatch.setenv(fast_loop.OFF_VARIABLE, "1")
        else:
            monkeypatch.delenv(fast_loop.OFF_VARIABLE, raising=False)
        events = Events()
        result = testbench.run(*args, observers=[events], **kwargs)
        out[path] = {"result": result, "events": events.calls, "batches": events.batches}
    monkeypatch.delenv(fast_loop.OFF_VARIABLE, raising=False)
    return out["compiled"], out["python"]


def assert_same_run(compiled: dict, python: dict) -> None:
    a, b = compiled["result"], python["result"]
    assert sorted(a.signals) == sorted(b.signals)
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name], equal_nan=True), name
    assert sorted(a.blocks) == sorted(b.blocks)
    for name, record in a.blocks.items():
        other = b.blocks[name]
        assert np.array_equal(record.times, other.times), name
        assert list(record.statuses) == list(other.statuses), name
        assert sorted(record.scalars) == sorted(other.scalars), name
        for key, values in record.scalars.items():
            if "time" not in key:  # wall-clock figures are not behaviour
                assert np.array_equal(values, other.scalars[key], equal_nan=True), (name, key)
    assert a.failure == b.failure
    assert str(a.error) == str(b.error) and type(a.error) is type(b.error)
    assert (a.summary.ended_by, a.summary.ended_at) == (b.summary.ended_by, b.summary.ended_at)
    # an observer hears of the same blocks and rows in the same order, and the same finish
    assert compiled["events"] == python["events"]
    assert python["batches"] == []


def assert_compiled_ran(compiled: dict) -> None:
    batches = compiled["batches"]
    assert batches, "the compiled loop did not run"
    last = compiled["events"][-1][1]
    covered = [t for first, end in batches for t in range(first, end + 1)]
    assert len(covered) == len(set(covered)) and set(covered) <= set(range(last + 1))


CASES = {
    "overtake/pid/fmi3": ("kinematic-bicycle", "pid", "overtake", ["plant.fmi_version=3"]),
    "overtake/pid/fmi2": ("kinematic-bicycle", "pid", "overtake", ["plant.fmi_version=2"]),
    "overtake/pid/latency": ("kinematic-bicycle", "pid", "overtake", ["latency=0.05"]),
    "overtake/mpc-sloped/fmi3": ("kinematic-bicycle", "mpc-sloped", "overtake", []),
    "lane-change/pid/no-lead": ("kinematic-bicycle", "pid", "lane-change", []),
    "overtake/pid/dynamic": ("dynamic-single-track", "pid", "overtake", []),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_compiled_loop_gives_the_python_paths_trace(monkeypatch, case):
    plant, controller, scenario, sets = CASES[case]
    compiled, python = run_both(monkeypatch, plant, controller, scenario, overrides=sets,
                                record=False)
    assert compiled["result"].ok
    assert_same_run(compiled, python)
    assert_compiled_ran(compiled)


def test_between_two_controller_calls_the_ticks_are_one_stretch_in_c(monkeypatch):
    compiled, _ = run_both(monkeypatch, None, "pid", "overtake", record=False)
    # 0.1 s controller on a 0.01 s clock: C completes ticks k .. k + 9 after each call
    assert compiled["batches"] == [(k, k + 9) for k in range(0, 1200, 10)]


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("broken, words", [
    ("copy", "doStep from t = 0.5 s (step 0.01 s) failed with status error"),
    ("discard", "doStep from t = 0.5 s (step 0.01 s) failed with status discard"),
    ("nan", "output y of 'plant' is not finite"),
])
def test_a_failing_fmu_ends_the_run_as_on_the_python_path(monkeypatch, tmp_path, version,
                                                          broken, words):
    good = build_fmu("kinematic-bicycle", version, tmp_path)
    fmu = {"copy": corpus.copy, "discard": corpus.discard_build,
           "nan": corpus.nan_build}[broken](good, tmp_path / f"{broken}.fmu")
    compiled, python = run_both(monkeypatch, str(fmu), "pid", "overtake",
                                overrides=["plant.fail_at_time=0.5"], record=False)
    assert not compiled["result"].ok and words in compiled["result"].failure
    assert_same_run(compiled, python)
    assert_compiled_ran(compiled)


def test_a_failure_keeps_the_same_summary(monkeypatch):
    compiled, python = run_both(monkeypatch, None, "pid", "overtake",
                                overrides=["plant.fail_at_time=2.0"], record=False)
    assert_compiled_ran(compiled)
    summaries = []
    for run in (compiled, python):
        summary = run["result"].summary.to_dict()
        summary.pop("controller_timing")  # wall-clock figures
        summaries.append(summary)
    assert summaries[0] == summaries[1]
    assert summaries[0]["simulated_time"] == 2.0 and "t = 2 s" in summaries[0]["failure"]
    assert compiled["events"][-1] == ("finish", 200, summaries[0]["failure"])


@pytest.fixture(scope="module")
def stair(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    out = tmp_path_factory.mktemp("stair")
    return {v: build_reference("stair", v, out) for v in (2, 3)}


@pytest.mark.parametrize("version", (2, 3))
@pytest.mark.parametrize("sets", [[], ["plant.interval=0.955"]])
def test_an_fmu_that_ends_the_run_ends_it_at_the_same_tick(monkeypatch, stair, version, sets):
    compiled, python = run_both(monkeypatch, str(stair[version]), "none", "overtake",
                                overrides=sets, record=False)
    result = compiled["result"]
    assert result.ok and result.summary.ended_at is not None
    assert_same_run(compiled, python)
    assert_compiled_ran(compiled)


def test_a_slower_fmu_that_ends_the_run_ends_it_at_the_end_of_its_step(monkeypatch, stair):
    # period 0.1 s on a 0.01 s clock, a block every 0.5 s: C steps the FMU every 10th tick
    traces = {}
    for path in ("compiled", "python"):
        monkeypatch.setenv(fast_loop.OFF_VARIABLE, "1" if path == "python" else "")
        with FmuPlant(stair[3], inputs=(), outputs=("counter",), period=0.1) as plant:
            algorithm = FixedStepAlgorithm([plant], [Hold(0.5)], 0.01)
            algorithm.setup(12.0)
            algorithm.initialize()
            assert (algorithm.compiled is not None) == (path == "compiled")
            traces[path] = algorithm.run()
    a, b = traces["compiled"], traces["python"]
    assert a.last_tick == b.last_tick == 900 and a.ended.time == pytest.approx(9.0)
    assert np.array_equal(a.values[:901], b.values[:901])
    assert a.calls["hold"].ticks == b.calls["hold"].ticks == list(range(0, 900, 50))


class Hold:
    """A block with no inputs that writes a constant."""

    inputs, outputs, diagnostics = (), ("u",), None

    def __init__(self, period: float) -> None:
        self.name, self.period = "hold", period

    def reset(self) -> None:
        pass

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        return np.array([1.0])


@pytest.mark.parametrize("sets", [
    ["plant.actuator.tau=0.1"],  # a Python wrapper around the FMU
    ["plant.interface=\"me\"", "plant.solver=\"rk4\""],  # integrated by the master
    ["plant.implementation=\"python\""],  # the twin
])
def test_runs_the_loop_cannot_take_go_the_python_path(monkeypatch, sets):
    compiled, python = run_both(monkeypatch, None, "pid", "lane-change", overrides=sets,
                                record=False)
    assert compiled["batches"] == []
    assert_same_run(compiled, python)


def test_faults_go_the_python_path(monkeypatch):
    monkeypatch.delenv(fast_loop.OFF_VARIABLE, raising=False)
    spec = load_scenario("lane-change", values={
        "faults": [{"kind": "noise", "signal": "y", "std": 0.2, "seed": 7}]})
    events = Events()
    assert testbench.run(scenario=spec, record=False, observers=[events]).ok
    assert events.batches == []


class RowByRow:
    """An observer that needs each row as it comes (no ``steps_complete``)."""

    def __init__(self) -> None:
        self.rows: list[int] = []

    def start(self, info) -> None:
        pass

    def step_complete(self, tick: int) -> None:
        self.rows.append(tick)

    def block_stepped(self, tick, block, wall_time) -> None:
        pass

    def finish(self, last_tick, failure) -> None:
        pass


def test_an_observer_that_needs_each_row_keeps_the_python_path(monkeypatch):
    monkeypatch.delenv(fast_loop.OFF_VARIABLE, raising=False)
    events, rows = Events(), RowByRow()
    assert testbench.run(None, "pid", "lane-change", record=False,
                         observers=[events, rows]).ok
    assert events.batches == [] and rows.rows == list(range(151))


def test_without_a_compiler_the_python_path_runs(monkeypatch, tmp_path):
    monkeypatch.setenv("TESTBENCH_CACHE_DIR", str(tmp_path / "empty-cache"))
    empty = tmp_path / "empty-bin"
    empty.mkdir()
    fast_loop._library_function.cache_clear()
    try:
        fmu = build_fmu("kinematic-bicycle", 3, tmp_path)  # before the compiler goes
        monkeypatch.setenv("PATH", str(empty))
        monkeypatch.delenv("CC", raising=False)
        compiled, python = run_both(monkeypatch, str(fmu), "pid", "lane-change", record=False)
    finally:
        fast_loop._library_function.cache_clear()
    assert compiled["result"].ok and compiled["batches"] == []
    assert_same_run(compiled, python)


@pytest.mark.parametrize("parameters", [
    {},
    {"brake_at": 1.0, "decel": 3.0, "min_speed": 12.0},
    {"lane_change_at": 0.5, "lane_change_y": 7.5, "lane_change_duration": 0.73},
    {"brake_at": 0.3, "decel": 4.0, "lane_change_at": 0.5, "lane_change_y": 5.0,
     "lane_change_duration": 1.0},
])
def test_the_lead_cars_outputs_in_advance_are_those_of_its_steps(parameters):
    lead = LeadVehicle(v=23.7, **parameters)
    starts = np.arange(600) * 10_000_000 / 1e9  # the master's times (TimeBase of 0.01 s)
    ahead = lead.outputs_after_steps(starts, 0.01)
    stepped = []
    for t in starts:
        lead.do_step(t, 0.01)
        stepped.append(lead.get_outputs())
    assert np.array_equal(ahead, np.array(stepped))
    assert len(np.unique(ahead[:, 1])) > 1 or "lane_change_at" not in parameters


def test_the_lead_car_cannot_say_in_advance_what_would_raise():
    assert LeadVehicle(brake_at=0.1, decel=0.0).outputs_after_steps(np.arange(50) * 0.01,
                                                                    0.01) is None


def test_the_library_is_built_once_and_then_needs_no_compiler(monkeypatch, tmp_path):
    monkeypatch.setenv("TESTBENCH_CACHE_DIR", str(tmp_path))
    first = cached_library(fast_loop.SOURCE, fast_loop.FLAGS)
    built = first.stat().st_mtime_ns
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    monkeypatch.delenv("CC", raising=False)
    again = cached_library(fast_loop.SOURCE, fast_loop.FLAGS)
    assert again == first and again.stat().st_mtime_ns == built
    edited = tmp_path / "fast_loop.c"
    edited.write_text(fast_loop.SOURCE.read_text() + "\n/* an edit */\n")
    with pytest.raises(ModelError, match="no C compiler") as info:
        cached_library(edited, fast_loop.FLAGS)  # another hash: a build, and no compiler
    assert "\n" not in str(info.value)


def test_two_processes_build_the_library_at_once(tmp_path):
    code = ("from testbench.core.native import cached_library\n"
            "from testbench.master import fast_loop\n"
            "import ctypes\n"
            "path = cached_library(fast_loop.SOURCE, fast_loop.FLAGS)\n"
            "ctypes.CDLL(str(path)).tb_run\n"
            "print(path)\n")
    env = {**os.environ, "TESTBENCH_CACHE_DIR": str(tmp_path)}
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, env=env) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [err for _, err in outs]
    assert outs[0][0] == outs[1][0]
    assert sorted(p.name for p in (tmp_path / "lib").iterdir()) == \
        sorted([Path(outs[0][0].strip()).name, "fast_loop.stamps"])


def test_a_stamped_source_is_not_hashed_again_and_an_edit_in_place_rebuilds(monkeypatch,
                                                                            tmp_path):
    """The library's hash is remembered by the source's stat (a run's start reads no source)
    in this process and in the next; an edit of the same file (a new stat) hashes again."""
    from testbench.core import native

    monkeypatch.setenv("TESTBENCH_CACHE_DIR", str(tmp_path))
    source = tmp_path / "loop.c"
    source.write_text(fast_loop.SOURCE.read_text())
    first = cached_library(source, fast_loop.FLAGS)
    code = ("from pathlib import Path\n"
            "from testbench.core import native\n"
            "from testbench.master import fast_loop\n"
            "def refused(*args):\n"
            "    raise AssertionError('hashed again')\n"
            "native.source_digest = refused\n"
            f"print(native.cached_library(Path({str(source)!r}), fast_loop.FLAGS))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "TESTBENCH_CACHE_DIR": str(tmp_path)})
    assert out.returncode == 0, out.stderr
    assert Path(out.stdout.strip()) == first
    source.write_text(fast_loop.SOURCE.read_text() + "\n/* an edit */\n")
    os.utime(source, ns=(source.stat().st_atime_ns, source.stat().st_mtime_ns + 10**9))
    edited = cached_library(source, fast_loop.FLAGS)
    assert edited != first and edited.is_file()
    assert native.source_digest(source, fast_loop.FLAGS) in edited.name


def test_a_build_error_is_one_line(monkeypatch, tmp_path):
    monkeypatch.setenv("TESTBENCH_CACHE_DIR", str(tmp_path))
    broken = tmp_path / "broken.c"
    broken.write_text("int f(void) { return }\n")
    with pytest.raises(ModelError) as info:
        cached_library(broken, fast_loop.FLAGS)
    message = str(info.value)
    assert "\n" not in message and "broken.c" in message and "error" in message
    assert not any(p.name.endswith(".tmp") for p in (tmp_path / "lib").iterdir())


def test_the_python_loop_variable(monkeypatch):
    for value, off in (("1", True), ("yes", True), ("0", False), ("", False)):
        monkeypatch.setenv(fast_loop.OFF_VARIABLE, value)
        assert fast_loop.python_loop_requested() is off


class Clock:
    """A prescribed plant of your own: output ``clock`` = the end time of its last step."""

    inputs, outputs, name = (), ("clock",), "clock"

    def __init__(self, period: float, rows_short_by: int = 0) -> None:
        self.period, self.short = period, rows_short_by

    def reset(self) -> None:
        self.value = 0.0

    def set_inputs(self, values: np.ndarray) -> None:
        pass

    def do_step(self, t: float, dt: float) -> None:
        self.value = t + dt

    def get_outputs(self) -> np.ndarray:
        return np.array([self.value])

    def outputs_after_steps(self, starts: np.ndarray, dt: float) -> np.ndarray:
        return (starts + dt)[self.short:, None]

    def close(self) -> None:
        pass


class Steer:
    """delta = 0.01 sin(t), every 0.1 s."""

    name, inputs, outputs, period, diagnostics = "steer", (), ("delta",), 0.1, None

    def reset(self) -> None:
        pass

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        return np.array([0.01 * math.sin(t)])


@pytest.mark.parametrize("short, compiled", [(0, True), (1, False)])
def test_a_prescribed_plant_of_your_own(monkeypatch, tmp_path, short, compiled):
    """Its rows stand in for its steps in C; rows of the wrong shape keep the Python path
    (C would read past them)."""
    fmu = build_fmu("kinematic-bicycle", 3, tmp_path)
    values = {}
    for path in ("compiled", "python"):
        monkeypatch.setenv(fast_loop.OFF_VARIABLE, "1" if path == "python" else "")
        with FmuPlant(fmu) as plant:
            algorithm = FixedStepAlgorithm([Clock(0.02, short), plant], [Steer()], 0.01)
            algorithm.setup(3.0)
            algorithm.initialize()
            used = algorithm.compiled is not None
            trace = algorithm.run()
        assert trace.failure is None and trace.last_tick == 300
        assert used == (compiled and path == "compiled")
        values[path] = trace.values
        clock = trace.signal("clock")
    assert np.array_equal(values["compiled"], values["python"])
    # stepped every 0.02 s, held in between, read at the end of each step
    assert clock[0] == clock[1] == 0.0 and clock[2] == clock[3] == 0.02
    assert clock[-1] == pytest.approx(3.0)
