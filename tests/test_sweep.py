"""Sweeps: study files, both executors row for row, resume, failed rows, report, CLI.

One local pool and one Dask LocalCluster (two workers each) serve the whole module: each
takes a few seconds to start.
"""

import math
import os
import textwrap

import numpy as np
import pytest

from testbench.core.errors import ScenarioError
from testbench.assembly.metrics import lateral_acceleration, time_beyond
from testbench.core.tables import parse_value
from testbench.studies.sweep import SweepSettings, load_study, read_table, report, run_point, run_study
from testbench.studies.sweep.executors import DaskExecutor, InlineExecutor, LocalExecutor, WorkerDied
from testbench.studies.sweep.columns import TIMING_COLUMNS, toml_value
from testbench.studies.sweep.study import Point, check_points
from testbench.studies.sweep.table import ResultTable

SMALL = """\
scenario = "overtake"
duration = 4.0
controllers = ["pid", "mpc-sloped"]
[grid]
"lead.v" = [15.0, 20.0]
"""


def write_study(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


@pytest.fixture(scope="module")
def local_pool():
    executor = LocalExecutor(2)
    executor.start()
    yield executor
    executor.close()


@pytest.fixture(scope="module")
def dask_cluster():
    executor = DaskExecutor("local", 2)
    executor.start()
    yield executor
    executor.close()


def comparable(path):
    """The table's rows without the columns that depend on wall time or the worker."""
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS}
            for row in read_table(path).to_pylist()]


# -- study files ---------------------------------------------------------------------------

def test_points_grid_times_random_with_stable_ids(tmp_path):
    text = SMALL + '[random]\nn = 3\nseed = 7\n"lead.gap" = {min = 30.0, max = 70.0}\n'
    study = load_study(write_study(tmp_path, text))
    points = study.points()
    assert len(points) == 2 * 2 * 3
    assert [p.controller for p in points[:4]] == ["pid", "mpc-sloped"] * 2  # fastest
    assert len({p.point_id for p in points}) == len(points)
    assert [p.point_id for p in load_study(study.source).points()] == [p.point_id for p in points]
    gaps = sorted({p.params["lead.gap"] for p in points})
    assert len(gaps) == 3 and all(30.0 <= g < 70.0 for g in gaps)
    # more samples keep the first ones (and their rows); the key order does not matter
    more = load_study(write_study(tmp_path, text.replace("\nn = 3\n", "\nn = 5\n"), "more.toml"))
    assert {p.point_id for p in points} < {p.point_id for p in more.points()}
    reordered = ('scenario = "overtake"\nduration = 4.0\n[grid]\n"lead.v" = [15.0, 20.0]\n'
                 '"controller" = ["pid", "mpc-sloped"]\n'
                 '[random]\nseed = 7\n"lead.gap" = {min = 30.0, max = 70.0}\nn = 3\n')
    same = load_study(write_study(tmp_path, reordered, "reordered.toml"))
    assert {p.point_id for p in same.points()} == {p.point_id for p in points}
    # the study's file name is not part of a point's identity; a fixed override is
    other = load_study(write_study(tmp_path, text, "renamed.toml"))
    assert {p.point_id for p in other.points()} == {p.point_id for p in points}
    fixed = load_study(write_study(tmp_path, 'set = ["mpc.N=10"]\n' + text, "fixed.toml"))
    assert not {p.point_id for p in fixed.points()} & {p.point_id for p in points}


@pytest.mark.parametrize("value", [0, -3, 2.5, 1e-05, 1e16, 0.1 + 0.2, True, "zero",
                                   'a "quoted" \\ text', [1, 2.5], {"kind": "noise", "std": 0.1}])
def test_values_reach_the_scenario_as_written(value):
    assert parse_value(toml_value(value)) == value


@pytest.mark.parametrize("text, words", [
    ('scenario = "overtake"\ngird = {}\n', "unknown key 'gird': did you mean 'grid'?"),
    ('scenario = "overtak"\n', "scenario = 'overtak'"),
    ('[grid]\n"lead.gapp" = [30.0]\n', "did you mean 'lead.gap'?"),
    ('[grid]\n"lead.v" = 20.0\n', "expected a non-empty list"),
    ('[grid]\n"lead.v" = ["fast"]\n', "lead.v = 'fast': expected a number"),
    ('[grid]\n"lead.v" = [15.0, 15.0]\n', "lists 15.0 twice"),
    ('controllers = ["pid", "mpc-slopd"]\n', "did you mean 'mpc-sloped'?"),
    ('[random]\nn = 4\n"lead.gap" = {mn = 1.0, max = 2.0}\n', "(did you mean 'min'?)"),
    ('[random]\nn = 4\n"lead.gap" = {min = 2.0, max = 1.0}\n', "need min < max"),
    ('[random]\n"lead.gap" = {min = 1.0, max = 2.0}\n', "n = None"),
    ('set = ["lead.v=15"]\n[grid]\n"lead.v" = [20.0]\n', "both fixed (set or duration) and swept"),
    ('set = ["lead.v"]\n', "set[0]"),
    ('[grid]\n"collision" = [true]\n', "names a result column"),
    ('[grid]\n"pid.period" = [0.1, 0.015]\n', "pid.period = 0.015 s"),
])
def test_study_errors_are_one_line_naming_file_and_key(tmp_path, text, words):
    path = write_study(tmp_path, text)
    with pytest.raises(ScenarioError) as caught:
        load_study(path)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(str(path)) and words in message, message


def test_point_errors_surface_before_the_sweep_starts(tmp_path):
    path = write_study(tmp_path, SMALL + '"plant.mu" = [0.3]\n')
    study = load_study(path)
    with pytest.raises(ScenarioError, match=r"point controller=pid .*unknown parameter 'mu'"):
        check_points(study, study.points())
    table = tmp_path / "study.parquet"
    with pytest.raises(ScenarioError):
        run_study(path, SweepSettings(workers=0, progress=False))
    assert not table.exists()  # nothing ran, nothing written


def test_a_refused_combination_is_a_failed_row_and_the_rest_runs(tmp_path, local_pool):
    # each value is fine on its own; only the pair (latency 1 s, duration 0.5 s) is not
    path = write_study(tmp_path, 'scenario = "lane-change"\ncontrollers = ["pid"]\n'
                                 '[grid]\n"latency" = [0.01, 1.0]\n"duration" = [1.5, 0.5]\n')
    result = run_study(path, SweepSettings(progress=False), executor=local_pool)
    table = read_table(tmp_path / "study.parquet").to_pylist()
    rows = {(r["latency"], r["duration"]): r for r in table}
    assert len(rows) == 4 and result.not_run == [rows[1.0, 0.5]["point_id"]]
    assert rows[1.0, 0.5]["failure_kind"] == "setup"
    assert "longer than the run" in rows[1.0, 0.5]["failure"]
    assert all(rows[k]["completed"] for k in [(0.01, 1.5), (0.01, 0.5), (1.0, 1.5)])


# -- executors, table, resume --------------------------------------------------------------

def test_local_pool_and_dask_give_the_same_rows(tmp_path, local_pool, dask_cluster):
    path = write_study(tmp_path, SMALL)
    local = run_study(path, SweepSettings(table=tmp_path / "local.parquet", progress=False),
                      executor=local_pool)
    dask = run_study(path, SweepSettings(table=tmp_path / "dask.parquet", progress=False),
                     executor=dask_cluster)
    assert len(local.ran) == len(dask.ran) == 4 and not local.failed and not dask.failed
    rows = comparable(tmp_path / "local.parquet")
    assert rows == comparable(tmp_path / "dask.parquet")  # row for row, in study order
    assert [r["point_id"] for r in rows] == [p.point_id for p in load_study(path).points()]
    workers = {r["worker"] for r in read_table(tmp_path / "dask.parquet").to_pylist()}
    assert all(w.rsplit(":", 1)[1] != str(os.getpid()) for w in workers)
    pid, mpc = rows[0], rows[1]
    assert pid["controller"] == "pid" and mpc["controller"] == "mpc-sloped"
    assert pid["completed"] and pid["simulated_time"] == 4.0 and not pid["collision"]
    assert pid["max_slack"] is None and mpc["max_slack"] is not None
    assert mpc["time_in_left_lane"] > 0 and mpc["lane_change_time"] is not None
    assert mpc["controller_calls"] == 14
    # a column per requirement of the scenario: the PID breaks eq. (25c), the MPC none
    assert pid["requirements_violated"] == 1 and pid["robustness.eq25c-steering-rate"] < 0
    assert mpc["requirements_violated"] == 0 and mpc["robustness.eq25c-steering-rate"] > -1e-9
    assert pid["robustness.no-collision"] == pytest.approx(pid["min_clearance"])
    assert read_table(tmp_path / "local.parquet").to_pylist()[1]["controller_max_ms"] > 0
    # max lateral acceleration from the trace is v^2/l tan(delta) for this plant
    kinematic = 30.0**2 / 4.7 * math.tan(pid["max_abs_delta"])
    assert math.isclose(pid["max_lateral_acceleration"], kinematic, rel_tol=1e-3)


def test_an_interrupted_sweep_resumes_without_redoing_points(tmp_path, local_pool):
    path = write_study(tmp_path, SMALL + '"lead.gap" = [40.0, 60.0]\n')
    all_ids = [p.point_id for p in load_study(path).points()]
    table = tmp_path / "study.parquet"
    first = run_study(path, SweepSettings(limit=3, progress=False), executor=local_pool)
    assert len(first.ran) == 3 and first.remaining == 5 and len(read_table(table)) == 3
    before = {r["point_id"]: r for r in read_table(table).to_pylist()}

    seen = []

    def stop_after_two(row):  # Ctrl-C in the middle of the sweep
        seen.append(row["point_id"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_study(path, SweepSettings(progress=False), executor=local_pool, on_row=stop_after_two)
    kept = {r["point_id"] for r in read_table(table).to_pylist()}
    assert kept == set(before) | set(seen)  # the rows up to the interrupt are on disk

    last = run_study(path, SweepSettings(progress=False), executor=local_pool)
    assert sorted(last.ran) == sorted(set(all_ids) - kept) and last.skipped == len(kept)
    rows = read_table(table).to_pylist()
    assert [r["point_id"] for r in rows] == all_ids
    for r in rows:  # finished points were not run again
        if r["point_id"] in before:
            assert r["finished_at"] == before[r["point_id"]]["finished_at"]
    assert run_study(path, SweepSettings(progress=False), executor=local_pool).ran == []


def test_failed_runs_are_rows_not_crashes(tmp_path, local_pool):
    path = write_study(tmp_path, """\
        scenario = "overtake"
        duration = 4.0
        controllers = ["pid"]
        [grid]
        "plant.fail_at_time" = [2.0, -1.0]
        "plant.l" = [4.7, -1.0]
        """)
    result = run_study(path, SweepSettings(progress=False), executor=local_pool)
    rows = {(r["plant.fail_at_time"], r["plant.l"]): r
            for r in read_table(tmp_path / "study.parquet").to_pylist()}
    assert len(result.ran) == 4 and len(result.failed) == 3 and len(result.not_run) == 2
    good, midway, bad = rows[(-1.0, 4.7)], rows[(2.0, 4.7)], rows[(-1.0, -1.0)]
    assert good["completed"] and good["failure"] is None
    assert not midway["completed"] and midway["failure_kind"] == "run"
    assert "injected failure" in midway["failure"] and midway["simulated_time"] == 2.0
    assert not bad["completed"] and bad["failure_kind"] == "setup"
    assert "l must be a finite length" in bad["failure"] and bad["min_clearance"] is None
    # --retry-failed runs exactly the failed points again
    again = run_study(path, SweepSettings(retry_failed=True, progress=False), executor=local_pool)
    assert sorted(again.ran) == sorted(result.failed)


def test_an_exception_in_the_worker_is_a_failed_row():
    point = Point("0" * 16, 0, "no-such-scenario", "pid", (), {"controller": "pid"}, "x")
    row = run_point(point)
    assert row["completed"] is False and row["failure_kind"] == "setup"
    assert "no such built-in scenario" in row["failure"]
    crash = run_point(Point("1" * 16, 0, "overtake", "pid", (None,), {}, "x"))  # not a str
    assert crash["completed"] is False and crash["failure_kind"] == "crash"


def _die_on_three(n):
    if n == 3:
        os._exit(1)  # a crash in C code: the process is gone
    return n * 10


def test_a_dying_worker_fails_only_its_point():
    executor = LocalExecutor(2)
    try:
        results = dict(executor.map_unordered(_die_on_three, list(range(8))))
    finally:
        executor.close()
    assert isinstance(results.pop(3), WorkerDied)
    assert results == {n: n * 10 for n in range(8) if n != 3}


def _die_on_twenty(n):
    if n == 20:
        os._exit(1)
    return n * 10


def test_dask_runs_short_items_several_to_a_task_and_isolates_a_death():
    import dask

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        executor = DaskExecutor("local", 2)
        try:
            results = dict(executor.map_unordered(_die_on_twenty, list(range(60))))
        finally:
            executor.close()
    assert type(results.pop(20)).__name__ == "KilledWorker"
    assert results == {n: n * 10 for n in range(60) if n != 20}


def test_keep_rrd_keeps_each_recording(tmp_path):
    path = write_study(tmp_path, 'scenario = "lane-change"\nduration = 0.5\n'
                                 'controllers = ["pid"]\n[grid]\n"plant.v" = [25.0]\n')
    run_study(path, SweepSettings(keep_rrd=True, progress=False), executor=InlineExecutor())
    row, = read_table(tmp_path / "study.parquet").to_pylist()
    assert row["recording"].endswith(f"study-runs/{row['point_id']}.rrd")
    assert os.path.getsize(row["recording"]) > 1000


def test_one_table_one_sweep(tmp_path):
    with ResultTable(tmp_path / "t.parquet", {}), \
            pytest.raises(ScenarioError, match="another sweep is writing"):
        ResultTable(tmp_path / "t.parquet", {}).open()
    with ResultTable(tmp_path / "t.parquet", {}):  # released
        pass


# -- report and command line ---------------------------------------------------------------

def test_report_draws_pngs_and_markdown(tmp_path):
    path = write_study(tmp_path, SMALL + '"lead.gap" = [40.0, 60.0]\n')
    run_study(path, SweepSettings(progress=False), executor=InlineExecutor())
    result = report(tmp_path / "study.parquet", tmp_path / "rep")
    names = sorted(f.name for f in result.figures)
    assert names == ["heat_lead_v__lead_gap.png", "vs_lead_gap.png", "vs_lead_v.png"]
    for figure in result.figures:
        assert figure.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = result.markdown.read_text()
    assert "| pid | 4 | 0 |" in text and "| mpc-sloped | 4 | 0 |" in text
    assert "collision rate" in text and "(vs_lead_v.png)" in text


def _main(argv):
    from testbench.cli import main

    return main(argv)


def test_cli_sweep_resume_report_and_errors(tmp_path, capsys):
    path = write_study(tmp_path, SMALL)
    table = str(tmp_path / "out.parquet")
    assert _main(["sweep", str(path), "--workers", "0", "--table", table]) == 0
    assert "sweep: 4 points: 4 ran" in capsys.readouterr().out
    assert _main(["sweep", str(path), "--workers", "0", "--table", table, "--dry-run"]) == 0
    assert "0 of 4 points to run" in capsys.readouterr().out
    refusing = write_study(tmp_path, SMALL.replace("duration = 4.0\n", "") +
                           '"latency" = [0.01, 5.0]\n"duration" = [12.0, 4.0]\n', "refusing.toml")
    assert _main(["sweep", str(refusing), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.count("[refused: ") == 4 and "16 of 16 points to run, 4 refused" in out
    assert _main(["sweep", str(path), "--workers", "0", "--table", table]) == 0
    assert "4 already in the table" in capsys.readouterr().out
    assert _main(["report", table, "--out", str(tmp_path / "r")]) == 0
    assert (tmp_path / "r" / "report.md").exists() and (tmp_path / "r" / "vs_lead_v.png").exists()
    capsys.readouterr()
    for argv in (["sweep", str(tmp_path / "nowhere.toml")],
                 ["sweep", str(path), "--dask", "local", "--workers", "0"],
                 ["sweep", str(path), "--dask", "nonsense"],
                 ["report", str(tmp_path / "nothing.parquet")],
                 ["report", table, "--metrics", "colision"]):
        assert _main(argv) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("testbench: error: "), err


# -- the new per-run metrics ---------------------------------------------------------------

def test_lateral_acceleration_of_a_circle_and_time_in_left_lane():
    t = np.arange(0.0, 2.0, 0.01)
    v, r = 20.0, 50.0
    w = v / r
    a = lateral_acceleration(t, r * np.sin(w * t), r * (1 - np.cos(w * t)), w * t)
    assert np.allclose(a, v**2 / r, rtol=1e-4)
    y = np.where(t >= 0.5, 7.5, 2.5)
    assert math.isclose(time_beyond(t, y, 5.0), t[-1] - 0.5, abs_tol=1e-9)
