"""RerunRecorder: real .rrd files written in tmp_path and read back with Rerun's own reader.

The run is synthetic (testbench.recording.demo): a car at 30 m/s changing lane past a lead
car, a fake MPC every 0.1 s with prediction and keep-out, a block without diagnostics every
0.5 s, driven in the scheduler's call order.
"""

from __future__ import annotations

import os
import signal
import socket
import stat
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from testbench.core.blocks import Diagnostics
from testbench.core.errors import ScenarioError
from testbench.core.observers import Geometry, Observer
from testbench.recording import APP_ID, RerunRecorder, open_viewer, read_recording, read_texts
from testbench.recording import reader as reader_module
from testbench.recording.reader import rerun_binary
from testbench.recording.demo import SIGNALS, FakeMpc, QuietBlock, drive, make_run


class Spy:
    """An observer that keeps what each block reported, to compare with the recording."""

    def __init__(self) -> None:
        self.calls: dict[str, list[tuple[int, Diagnostics | None]]] = {}
        self.walls: dict[str, list[float]] = {}

    def start(self, info):
        self.info = info

    def step_complete(self, tick):
        pass

    def block_stepped(self, tick, block, wall_time):
        self.walls.setdefault(block.name, []).append(wall_time)
        d = block.diagnostics
        copy = None
        if d is not None:
            copy = Diagnostics(d.status, dict(d.scalars), {k: np.array(v) for k, v in d.arrays.items()})
        self.calls.setdefault(block.name, []).append((tick, copy))

    def finish(self, last_tick, failure):
        pass


def record(path: Path, fail_at: int | None = None, **kwargs):
    info = make_run()
    spy = Spy()
    last = drive(info, [spy, RerunRecorder(path, **kwargs)], fail_at=fail_at)
    return info, spy, last


def rows(path: Path, entity: str, component: str) -> tuple[list[float | None], list]:
    """(times in s or None for static, Python values per row) of one component of one entity."""
    times: list[float | None] = []
    values: list = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path != "/" + entity:
            continue
        batch = chunk.to_record_batch()
        names = {(f.metadata or {}).get(b"rerun:component", b"").decode(): i for i, f in enumerate(batch.schema)}
        if component not in names:
            continue
        col = batch.column(names[component]).to_pylist()
        if "sim_time" in batch.schema.names:
            times += (batch.column("sim_time").cast(pa.int64()).to_numpy() / 1e9).tolist()
        else:
            times += [None] * len(col)
        values += col
    return times, values


@pytest.fixture
def full_run(tmp_path):
    """A synthetic 12 s run recorded at a chunk per simulated second. Made for each test
    (~0.2 s): what the recorder did then belongs to the test that checks it, so mutation
    testing runs that test for the recorder's mutants."""
    path = tmp_path / "run.rrd"
    info, spy, last = record(path, min_flush_wall=0.0)
    return path, info, spy, last


def test_every_signal_has_one_row_per_tick_and_round_trips(full_run):
    path, info, _, last = full_run
    data = read_recording(path)
    assert last == info.n_ticks == 1200
    for j, name in enumerate(SIGNALS):
        times, values = data[f"signals/{name}"]
        assert len(times) == info.n_ticks + 1
        # Time-exact on the ns grid: rounded, not truncated (0.07 s is 70_000_000 ns).
        np.testing.assert_array_equal(np.rint(times * 1e9), np.arange(info.n_ticks + 1) * 10_000_000)
        np.testing.assert_array_equal(times, info.times)
        np.testing.assert_array_equal(values, info.trace[:, j])


def assert_one_chunk_per_window(path: Path, entity: str, n_rows: int, window: int) -> None:
    """What ``flush_interval`` promises, in ticks of the 0.01 s grid: the rows of each
    window of ``window`` ticks on the grid go out together, in one chunk of their own (a
    crash loses at most one window; no window is split in several sends), every row of the
    run once, in order. Said of the windows, whatever number of chunks that makes."""
    spans = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == entity:
            ns = chunk.to_record_batch().column("sim_time").cast(pa.int64()).to_numpy()
            spans.append(np.rint(ns / 10_000_000).astype(int))
    ticks = np.concatenate(spans)
    np.testing.assert_array_equal(ticks, np.arange(n_rows))
    windows = [set((span // window).tolist()) for span in spans]
    assert all(len(w) == 1 for w in windows), "a chunk spans two windows"
    assert [w.pop() for w in windows] == list(range(len(spans))), "a window sent in pieces"


def contents(path: Path) -> dict[tuple[str, str], list[tuple[float | None, object]]]:
    """Every (entity, component) of the file's recording store: its rows (time in s, value)
    in time order, however they were split into chunks; a static one's value (time None)."""
    found: dict[tuple[str, str], list] = {}
    for chunk in RrdReader(path).stream():
        batch = chunk.to_record_batch()
        times = ((batch.column("sim_time").cast(pa.int64()).to_numpy() / 1e9).tolist()
                 if "sim_time" in batch.schema.names else [None] * batch.num_rows)
        for i, f in enumerate(batch.schema):
            component = (f.metadata or {}).get(b"rerun:component", b"").decode()
            if component:
                found.setdefault((chunk.entity_path, component), []).extend(
                    zip(times, batch.column(i).to_pylist()))
    # a static component holds its last value (the road grows with the run: logged again)
    return {key: [rows[-1]] if rows[0][0] is None else sorted(rows, key=lambda r: r[0])
            for key, rows in found.items()}


def test_the_flush_policy_does_not_change_what_the_recording_holds(full_run, tmp_path):
    """Rows go out about every simulated second (``full_run``) or, for a run faster than
    the flush interval, all at the end: the file reads back the same either way."""
    path, info, *_ = full_run
    once = tmp_path / "once.rrd"
    record(once, min_flush_wall=60.0)
    flushed, at_end = contents(path), contents(once)
    assert flushed.keys() == at_end.keys()
    for key in flushed:
        if key[0].endswith("/wall_time") or key[1].endswith(":start_time"):  # the clock
            assert [t for t, _ in flushed[key]] == [t for t, _ in at_end[key]], key
        else:
            assert flushed[key] == at_end[key], key
    def times(entity: str) -> list[float]:
        return [t for t, _ in next(rows for (e, _), rows in flushed.items() if e == entity)]

    np.testing.assert_allclose(times("/map/ego"), info.times[::5], atol=1e-9)  # every 0.05 s
    # the MPC's calls every 0.1 s, none at the last tick
    np.testing.assert_allclose(times("/controllers/mpc/wall_time"), info.times[:-1:10], atol=1e-9)


def test_controller_diagnostics_are_at_the_call_times(full_run):
    path, info, spy, _ = full_run
    data = read_recording(path)
    calls = spy.calls["mpc"]
    call_times = info.times[[tick for tick, _ in calls]]
    assert len(calls) == 120  # every 0.1 s, t = 0 ... 11.9
    times, wall = data["controllers/mpc/wall_time"]
    np.testing.assert_array_equal(times, call_times)
    np.testing.assert_array_equal(wall, spy.walls["mpc"])  # as the scheduler measured them
    assert np.all(wall > 0)
    for key in ("solve_time", "iterations", "cost"):
        times, values = data[f"controllers/mpc/{key}"]
        np.testing.assert_array_equal(times, call_times)
        np.testing.assert_array_equal(values, [d.scalars[key] for _, d in calls])
    # A block without diagnostics still gets its timing, and nothing else.
    quiet = [k for k in data if k.startswith("controllers/reference/")]
    assert quiet == ["controllers/reference/wall_time"]
    np.testing.assert_array_equal(data["controllers/reference/wall_time"][0], np.arange(24) * 0.5)


def test_controller_status_is_logged_per_call_with_a_warning_level_unless_ok(full_run):
    path, info, spy, _ = full_run
    calls = spy.calls["mpc"]
    times, texts = rows(path, "controllers/mpc/status", "TextLog:text")
    _, levels = rows(path, "controllers/mpc/status", "TextLog:level")
    assert times == info.times[[t for t, _ in calls]].tolist()
    assert [t[0] for t in texts] == [d.status for _, d in calls]
    assert "fallback" in [t[0] for t in texts]
    assert {(t[0], lv[0]) for t, lv in zip(texts, levels)} == {("ok", "INFO"), ("fallback", "WARN")}


def test_prediction_and_keep_out_are_drawn_at_each_call(full_run):
    path, info, spy, _ = full_run
    calls = spy.calls["mpc"]
    times, strips = rows(path, "map/mpc/prediction", "LineStrips2D:strips")
    assert times == info.times[[t for t, _ in calls]].tolist()
    for (_, d), row in zip(calls, strips):
        (strip,) = row
        np.testing.assert_allclose(strip, d.arrays["prediction"][:, 1:3], rtol=1e-6, atol=1e-4)
    _, polygons = rows(path, "map/mpc/keep_out", "LineStrips2D:strips")
    first = np.array(polygons[0][0])
    assert len(first) == 5 and np.array_equal(first[0], first[-1])  # closed
    np.testing.assert_allclose(first[:4], calls[0][1].arrays["keep_out"], atol=1e-4)


def test_cars_are_rotated_rectangles_every_map_step(full_run):
    path, info, _, _ = full_run
    g = Geometry()
    times, outlines = rows(path, "map/ego", "LineStrips2D:strips")
    ticks = np.arange(0, info.n_ticks + 1, 5)  # every 0.05 s, the last row included
    assert times == info.times[ticks].tolist()
    x, y, theta = (info.trace[ticks, SIGNALS.index(n)] for n in ("x", "y", "theta"))
    k = int(np.argmax(np.abs(theta)))  # mid lane change: visibly rotated
    assert abs(theta[k]) > 0.05
    corners = np.array(outlines[k][0])
    assert corners.shape == (5, 2) and np.array_equal(corners[0], corners[-1])
    np.testing.assert_allclose(corners[:4].mean(axis=0), [x[k], y[k]], atol=1e-3)
    front = corners[0] - corners[1]  # front-left minus rear-left: the car's length axis
    np.testing.assert_allclose(np.hypot(*front), g.car_length, rtol=1e-5)
    np.testing.assert_allclose(np.arctan2(front[1], front[0]), theta[k], atol=1e-5)
    side = corners[1] - corners[2]
    np.testing.assert_allclose(np.hypot(*side), g.car_width, rtol=1e-5)
    lead_times, lead = rows(path, "map/lead", "LineStrips2D:strips")
    assert lead_times == times
    lead0 = np.array(lead[0][0])
    np.testing.assert_allclose(lead0[:4].mean(axis=0), [50.0, 2.5], atol=1e-4)
    np.testing.assert_allclose(np.ptp(lead0[:, 0]), g.car_length, rtol=1e-6)


def test_map_step_zero_draws_every_tick(tmp_path):
    path = tmp_path / "dense.rrd"
    info, _, _ = record(path, map_step=0.0)
    times, _ = rows(path, "map/ego", "LineStrips2D:strips")
    assert times == info.times.tolist()


def test_map_relative_follows_the_ego_car(full_run):
    path, info, _, _ = full_run
    times, translations = rows(path, "map_relative", "Transform3D:translation")
    assert times == info.times[::5].tolist()
    np.testing.assert_allclose([t[0][0] for t in translations], info.trace[::5, 0], rtol=1e-6)


def test_road_covers_the_run_and_is_static(full_run):
    path, info, _, _ = full_run
    times, strips = rows(path, "map/road", "LineStrips2D:strips")
    assert set(times) == {None}
    points = np.concatenate([np.array(s) for s in strips[-1]])
    xs = info.trace[:, [SIGNALS.index("x"), SIGNALS.index("lead_x")]]
    assert points[:, 0].min() <= xs.min() and points[:, 0].max() >= xs.max()
    assert set(np.unique(points[:, 1])) == {0.0, 5.0, 10.0}  # edges and the dashed divider


def test_failed_run_has_exactly_k_plus_one_rows_and_the_failure_text(tmp_path):
    path = tmp_path / "failed.rrd"
    k = 347  # not on the map's 0.05 s grid: the map still ends at the failure
    info, _, last = record(path, fail_at=k)
    assert last == k
    data = read_recording(path)
    for name in SIGNALS:
        times, values = data[f"signals/{name}"]
        assert len(times) == k + 1
        assert times[-1] == pytest.approx(info.times[k])
    texts = read_texts(path)
    (t_log, log_text), = texts["run/log"]
    assert t_log == pytest.approx(info.times[k])
    assert "became NaN" in log_text and "failed" in log_text
    (t_status, status), = texts["run/status"]
    assert t_status is None and "became NaN" in status
    _, levels = rows(path, "run/log", "TextLog:level")
    assert levels == [["ERROR"]]
    map_times, _ = rows(path, "map/ego", "LineStrips2D:strips")
    assert map_times[-2:] == [info.times[345], info.times[347]]


def test_failure_before_the_first_row_still_writes_a_readable_file(tmp_path):
    path = tmp_path / "early.rrd"
    recorder = RerunRecorder(path)
    recorder.start(make_run())
    recorder.finish(-1, "model failed to initialise")
    assert "initialise" in read_texts(path)["run/status"][0][1]
    assert not any(k.startswith("signals/") for k in read_recording(path))


def test_completed_run_says_so(full_run):
    path, *_ = full_run
    (_, status), = read_texts(path)["run/status"]
    assert "completed" in status and "1201 ticks" in status


def test_recording_and_blueprint_stores_are_in_the_file(full_run):
    path, *_ = full_run
    reader = RrdReader(path)
    (recording,) = reader.recordings()
    (blueprint,) = reader.blueprints()
    assert recording.application_id == APP_ID and blueprint.application_id == APP_ID
    entities = {c.entity_path for c in reader.stream(store=blueprint)}
    assert any(e.startswith("/view/") for e in entities)
    assert any(e.startswith("/container/") for e in entities)
    _, names = rows(path, "__properties", "RecordingInfo:name")
    assert names == [["synthetic_overtake / fake_mpc"]]


def test_diagnostics_arrays_are_copied_at_the_call(tmp_path):
    """A controller that reuses its arrays must not rewrite what was recorded."""

    class Reusing(FakeMpc):
        def step(self, t, inputs):
            out = super().step(t, inputs)
            if self.calls > 1:
                self.buffer[:] = self.diagnostics.arrays["prediction"]
                self.diagnostics.arrays["prediction"] = self.buffer
            else:
                self.buffer = self.diagnostics.arrays["prediction"].copy()
                self.diagnostics.arrays["prediction"] = self.buffer
            return out

    path = tmp_path / "reuse.rrd"
    info = make_run(duration=1.0, blocks=[Reusing()])
    drive(info, [RerunRecorder(path)])
    _, strips = rows(path, "map/mpc/prediction", "LineStrips2D:strips")
    starts = [row[0][0][0] for row in strips]
    assert len(set(starts)) == len(starts) == 10  # each call's own prediction


def test_a_call_without_a_shape_clears_the_previous_one(tmp_path):
    class Sometimes(FakeMpc):
        def step(self, t, inputs):
            out = super().step(t, inputs)
            if self.calls % 2 == 0:
                del self.diagnostics.arrays["keep_out"]
            return out

    path = tmp_path / "clear.rrd"
    drive(make_run(duration=1.0, blocks=[Sometimes()]), [RerunRecorder(path)])
    _, polygons = rows(path, "map/mpc/keep_out", "LineStrips2D:strips")
    assert [len(p[0]) for p in polygons] == [5, 0] * 5


def test_block_names_and_odd_signal_names_are_escaped(tmp_path):
    path = tmp_path / "odd.rrd"
    info = make_run(duration=0.5, blocks=[QuietBlock(name="ref gen")])
    info.signal_names = SIGNALS[:-1] + ("yaw rate",)
    drive(info, [RerunRecorder(path)])
    data = read_recording(path)
    # Keys are Rerun's entity paths, so odd characters stay escaped.
    assert len(data["signals/yaw\\ rate"][0]) == 51
    assert len(data["controllers/ref\\ gen/wall_time"][0]) == 1


def test_recorder_needs_somewhere_to_write():
    with pytest.raises(ValueError, match="path"):
        RerunRecorder(None)


def test_finish_without_start_and_twice_is_harmless(tmp_path):
    RerunRecorder(tmp_path / "never.rrd").finish(-1, None)
    path = tmp_path / "twice.rrd"
    recorder = RerunRecorder(path)
    drive(make_run(duration=0.2), [recorder])
    recorder.finish(20, "again")
    assert "failed" not in read_texts(path)["run/status"][0][1]


def test_one_recorder_records_runs_one_after_the_other(tmp_path):
    recorder = RerunRecorder(tmp_path / "a.rrd")
    drive(make_run(duration=0.5), [recorder])
    recorder.path = tmp_path / "b.rrd"
    drive(make_run(duration=1.0), [recorder])
    assert len(read_recording(tmp_path / "a.rrd")["signals/x"][0]) == 51
    assert len(read_recording(tmp_path / "b.rrd")["signals/x"][0]) == 101


def test_read_recording_names_a_missing_file(tmp_path):
    with pytest.raises(ScenarioError, match="missing.rrd"):
        read_recording(tmp_path / "missing.rrd")


def test_open_viewer_starts_the_bundled_viewer_on_the_file(tmp_path, monkeypatch):
    path = tmp_path / "v.rrd"
    drive(make_run(duration=0.2), [RerunRecorder(path)])
    seen = {}

    class FakePopen:
        def __init__(self, args):
            seen["args"] = args

        def wait(self):
            seen["waited"] = True

    monkeypatch.setattr(reader_module.subprocess, "Popen", FakePopen)
    open_viewer(path)
    # the viewer binary itself: its python launcher exits 0 whatever the viewer does, and a
    # launcher stopped leaves the viewer running
    binary = Path(seen["args"][0])
    assert binary.name in ("rerun", "rerun.exe", "Rerun") and binary.is_file()
    assert seen["args"][1:] == [str(path)] and seen["waited"]
    with pytest.raises(ScenarioError, match="nope.rrd"):
        open_viewer(tmp_path / "nope.rrd")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_grpc_server(received: Path, deadline: float, fixed: int | None = None
                       ) -> tuple[subprocess.Popen, int]:
    """A headless Rerun gRPC server saving to ``received``, on a port free when asked for.
    Another process may take that port before the server binds it: the server then exits,
    and it is started again on a new port (no fixed port, no race). With ``fixed``, on that
    port, or the test is skipped if another process holds it."""
    while True:
        port = _free_port() if fixed is None else fixed
        server = subprocess.Popen(
            [sys.executable, "-m", "rerun_cli", "--serve-grpc", "--bind", "127.0.0.1",
             "--port", str(port), "--save", str(received)],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        while server.poll() is None:
            with socket.socket() as s:
                listening = s.connect_ex(("127.0.0.1", port)) == 0
            if listening:  # ours if it is still alive: a taken port makes it exit at once
                time.sleep(0.3)
                if server.poll() is None:
                    return server, port
        if fixed is not None:
            pytest.skip(f"port {fixed} is taken by another process")
            if time.monotonic() > deadline:
                os.killpg(server.pid, signal.SIGTERM)
                server.wait(timeout=10)
                raise AssertionError("rerun gRPC server did not start")
            time.sleep(0.1)
        assert time.monotonic() < deadline, "rerun gRPC server did not start"


def test_live_mode_streams_to_a_viewer_and_still_writes_the_file(tmp_path):
    """A headless Rerun gRPC server on localhost stands in for the viewer and saves what it
    receives; both it and the file must hold the whole run."""
    received = tmp_path / "received.rrd"
    deadline = time.monotonic() + 20
    server, port = _start_grpc_server(received, deadline)
    try:
        path = tmp_path / "live.rrd"
        info, _, _ = record(path, live=True, viewer_url=f"rerun+http://127.0.0.1:{port}/proxy")
        assert len(read_recording(path)["signals/y"][0]) == info.n_ticks + 1
        _wait_for_rows(received, info.n_ticks + 1, deadline + 20, "live server")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            assert [b.application_id for b in RrdReader(received).blueprints()] == [APP_ID]
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=10)


def _wait_for_rows(received: Path, rows: int, deadline: float, who: str) -> None:
    """Until the server's file holds ``rows`` rows of ``signals/y`` (it writes as it gets)."""
    while True:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # no footer yet: the server is still writing
                got = read_recording(received).get("signals/y", ((),))[0]
        except (OSError, ValueError, RuntimeError):  # mid-write; retry until the deadline
            got = ()
        if len(got) == rows:
            return
        assert time.monotonic() < deadline, f"{who} got {len(got)} rows"
        time.sleep(0.2)


def test_live_mode_without_a_url_streams_to_the_viewer_on_rerun_s_port(tmp_path):
    """``live`` alone spawns a viewer on port 9876 unless one listens there already: a
    headless server on that port stands in for it (nothing is spawned) and gets the run."""
    from testbench.recording.recorder import VIEWER_PORT

    with socket.socket() as s:
        if s.connect_ex(("127.0.0.1", VIEWER_PORT)) == 0:
            pytest.skip(f"port {VIEWER_PORT} is taken by another process")
    received = tmp_path / "received.rrd"
    deadline = time.monotonic() + 20
    server, _ = _start_grpc_server(received, deadline, fixed=VIEWER_PORT)
    try:
        info, _, _ = record(None, live=True)
        _wait_for_rows(received, info.n_ticks + 1, deadline + 20, "the viewer's port")
    finally:
        os.killpg(server.pid, signal.SIGTERM)
        server.wait(timeout=10)


def properties(path: Path) -> dict[str, list]:
    """The recording's properties (``/__properties``): {component: values}."""
    found: dict[str, list] = {}
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == "/__properties":
            batch = chunk.to_record_batch()
            for i, f in enumerate(batch.schema):
                component = (f.metadata or {}).get(b"rerun:component", b"").decode()
                if component:
                    found.setdefault(component, []).extend(
                        v for row in batch.column(i).to_pylist() for v in row or [])
    return found


def test_live_alone_spawns_a_viewer_on_rerun_s_port_and_streams_the_run_to_it(tmp_path, monkeypatch):
    """Nothing listens on port 9876: ``live`` starts the viewer there. The viewer found on
    PATH is a stand-in that serves headless (this machine has no display) with rerun's own
    binary and saves what it gets: it must be started, on that port, and get every row. The
    file written alongside holds the same recording properties (name, start time)."""
    from testbench.recording.recorder import VIEWER_PORT as port
    with socket.socket() as s:
        if s.connect_ex(("127.0.0.1", port)) == 0:
            pytest.skip(f"port {port} is taken by another process")
    received, pid_file = tmp_path / "received.rrd", tmp_path / "viewer.pid"
    viewer = tmp_path / "bin" / "rerun"
    viewer.parent.mkdir()
    real = rerun_binary()
    viewer.write_text(f'#!/bin/sh\nif [ "$1" = "--version" ]; then exec "{real}" --version; fi\n'
                      f'echo $$ > "{pid_file}"\n'
                      f'exec "{real}" --serve-grpc --bind 127.0.0.1 --port {port} --save "{received}"\n')
    viewer.chmod(viewer.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setenv("PATH", f"{viewer.parent}{os.pathsep}{os.environ['PATH']}")
    try:
        info = make_run(duration=0.5)
        path = tmp_path / "live.rrd"
        started = time.time_ns()
        drive(info, [RerunRecorder(path, live=True)])
        assert pid_file.is_file(), "no viewer was started"
        _wait_for_rows(received, info.n_ticks + 1, time.monotonic() + 20, "the spawned viewer")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            in_viewer = properties(received)
        assert properties(path) == in_viewer
        assert in_viewer["RecordingInfo:name"] == ["synthetic_overtake / fake_mpc"]
        (start,) = in_viewer["RecordingInfo:start_time"]
        assert started - 10**9 <= start <= time.time_ns()  # taken by rerun as the stream opened
    finally:
        if pid_file.is_file():
            pid = int(pid_file.read_text())
            os.kill(pid, signal.SIGTERM)
            try:
                os.waitpid(pid, 0)
            except ChildProcessError:  # not our child: wait until it is gone
                while Path(f"/proc/{pid}").exists():
                    time.sleep(0.05)


def view_names(path: Path) -> list[str]:
    """The display names of the views and containers in the file's blueprint store."""
    reader = RrdReader(path)
    (blueprint,) = reader.blueprints()
    names = []
    for chunk in reader.stream(store=blueprint):
        batch = chunk.to_record_batch()
        for i, f in enumerate(batch.schema):
            if (f.metadata or {}).get(b"rerun:component", b"").endswith(b":display_name"):
                names += [n for row in batch.column(i).to_pylist() for n in row or []]
    return sorted(names)


def test_the_layout_is_in_every_file_also_when_reused(tmp_path):
    """The first run of a configuration sends the blueprint the public way, later ones reuse
    its chunks: every file must hold the same complete layout."""
    names = []
    for i in range(3):
        path = tmp_path / f"r{i}.rrd"
        drive(make_run(duration=0.3, blocks=[FakeMpc(name="layout_probe")]), [RerunRecorder(path)])
        names.append(view_names(path))
    assert names[0] == names[1] == names[2]
    stores = set()
    for i in range(3):  # each file announces its own blueprint store (a footer-less scan finds it)
        out = subprocess.run([sys.executable, "-m", "rerun_cli", "rrd", "print", str(tmp_path / f"r{i}.rrd")],
                             capture_output=True, text=True, check=True).stdout
        assert "StoreInfo" in out and "Blueprint," in out
        stores.add(RrdReader(tmp_path / f"r{i}.rrd").blueprints()[0].recording_id)
    assert len(stores) == 3
    for view in ("Road (whole run)", "Road around ego (x relative to ego)", "Lateral position y (m)",
                 "Steering angle delta (rad)", "Heading theta (rad)", "Controller time (s)",
                 "Cost", "Max slack (m)", "Other signals", "Controller status, run log"):
        assert view in names[0]


def test_malformed_diagnostics_arrays_are_skipped_not_fatal(tmp_path, caplog):
    class Broken(FakeMpc):
        def step(self, t, inputs):
            out = super().step(t, inputs)
            self.diagnostics.arrays["prediction"] = np.zeros(7)  # not rows of t, x, y, theta
            return out

    path = tmp_path / "broken.rrd"
    drive(make_run(duration=0.3, blocks=[Broken()]), [RerunRecorder(path)])
    words = "prediction: ignoring array of shape (7,) (rows need >= 3 columns)"
    assert [r.getMessage() for r in caplog.records if "ignoring" in r.getMessage()] == [words] * 3
    assert len(read_recording(path)["controllers/mpc/cost"][0]) == 3


def test_driven_paths_are_static_and_end_at_the_last_row(tmp_path):
    path = tmp_path / "paths.rrd"
    info, _, _ = record(path, fail_at=347)
    times, strips = rows(path, "map/trajectory/ego", "LineStrips2D:strips")
    assert times == [None]
    (points,) = strips[0]
    ticks = list(range(0, 348, 5)) + [347]
    np.testing.assert_allclose(points, info.trace[ticks][:, [0, 1]], rtol=1e-6, atol=1e-4)


def test_a_run_kept_in_memory_writes_the_same_recording_as_one_streamed_to_the_file(tmp_path):
    """A fast run stays in memory and is written at finish (no file sink thread); a slow one
    switches to the file sink at its first chunk. Both files hold the same rows, texts,
    stores and blueprint (issue 15: the cheaper path must not lose or change anything)."""
    fast, slow = tmp_path / "fast.rrd", tmp_path / "slow.rrd"
    record(fast, min_flush_wall=60.0)
    record(slow, min_flush_wall=0.0)
    # The two paths were taken: the slow file holds y in many chunks (written as the run
    # went), the fast one in a single chunk (written at finish).
    chunks = {p: sum(1 for c in RrdReader(p).stream() if c.entity_path == "/signals/y")
              for p in (fast, slow)}
    assert chunks[fast] == 1 and chunks[slow] > 1
    a, b = read_recording(fast), read_recording(slow)
    assert a.keys() == b.keys() and len(a) > 10
    for entity in a:
        np.testing.assert_array_equal(a[entity][0], b[entity][0])
        if not entity.endswith("/wall_time"):  # measured, so different in each run
            np.testing.assert_array_equal(a[entity][1], b[entity][1])
    assert read_texts(fast) == read_texts(slow)
    for path in (fast, slow):
        reader = RrdReader(path)
        assert len(reader.recordings()) == 1 and len(reader.blueprints()) == 1
    for entity in ("map/ego", "map/mpc/keep_out", "map/trajectory/ego"):
        assert rows(fast, entity, "LineStrips2D:strips") == rows(slow, entity, "LineStrips2D:strips")
    # The static road is lengthened chunk by chunk: the last (the one shown) is the same.
    assert rows(fast, "map/road", "LineStrips2D:strips")[1][-1] == \
        rows(slow, "map/road", "LineStrips2D:strips")[1][-1]


class Stretches(Observer):
    """An observer that takes rows in stretches, as the compiled tick loop gives them (the
    protocol's other methods do nothing)."""

    def __init__(self) -> None:
        self.batches: list[tuple[int, int]] = []

    def steps_complete(self, first, last):
        self.batches.append((first, last))


def test_a_recorded_run_keeps_the_compiled_loop_and_every_row(tmp_path, monkeypatch):
    """Issue 15: a recorder without ``steps_complete`` sent a recorded run down the Python
    tick loop (three times the run's CPU). The real 12 s PID overtake, recorded at the
    default chunking and at a chunk per simulated second (sent at the ends of the C
    loop's stretches): the loop runs in stretches, and both files hold every row of the run."""
    import testbench
    from testbench.master import fast_loop

    monkeypatch.delenv(fast_loop.OFF_VARIABLE, raising=False)
    stretches = Stretches()
    streamed = tmp_path / "streamed.rrd"
    result = testbench.run(None, "pid", "overtake", out=tmp_path / "default.rrd",
                           observers=[stretches, RerunRecorder(streamed, min_flush_wall=0.0)])
    assert result.ok
    assert stretches.batches[:2] == [(0, 9), (10, 19)]
    # a window per simulated second, sent as it ends; the last row (t = 12 s) at finish
    assert_one_chunk_per_window(streamed, "/signals/y", 1201, 100)
    for path in (tmp_path / "default.rrd", streamed):
        data = read_recording(path)
        for name, values in result.signals.items():
            if name == "time":
                continue
            times, recorded = data[f"signals/{name}"]
            np.testing.assert_array_equal(times, result.signals["time"])
            np.testing.assert_array_equal(recorded, values)


class Shapes:
    """A block whose calls report given keep-out polygons (and, if given, predictions)."""

    inputs: tuple[str, ...] = ()
    outputs = ("delta",)

    def __init__(self, keep_outs, predictions=None) -> None:
        self.name, self.period = "shapes", 0.1
        self.keep_outs, self.predictions = keep_outs, predictions
        self.diagnostics: Diagnostics | None = None
        self.calls = 0

    def reset(self) -> None:
        pass

    def step(self, t, inputs):
        arrays = {"keep_out": np.array(self.keep_outs[self.calls], dtype=float)}
        if self.predictions is not None:
            arrays["prediction"] = np.array(self.predictions[self.calls], dtype=float)
        self.diagnostics = Diagnostics("ok", {}, arrays)
        self.calls += 1
        return np.array([0.0])


def test_keep_out_polygons_are_closed_and_predictions_left_open(tmp_path):
    """Each keep-out polygon is drawn closed (its first point repeated at the end unless it
    is there already; a segment becomes there and back), whatever the other calls of the
    same chunk give; a prediction is a path, drawn as given. A block with a keep-out and no
    prediction gets its keep-out drawn."""
    triangle = [[0, 0], [4, 0], [0, 3]]
    square = [[10, 10], [12, 10], [12, 12], [10, 12], [10, 10]]  # closed already
    segment = [[5, 5], [6, 7]]
    point = [[8, 9]]
    keep_outs = [triangle, square, segment, point, triangle]
    paths = [[[0.1 * k, 2.0 * k + j, k - j, 0.0] for j in range(3)] for k in range(5)]
    for predictions in (paths, None):
        path = tmp_path / f"shapes{predictions is None}.rrd"
        drive(make_run(duration=0.5, blocks=[Shapes(keep_outs, predictions)]), [RerunRecorder(path)])
        times, polygons = rows(path, "map/shapes/keep_out", "LineStrips2D:strips")
        assert times == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])
        assert [row[0] for row in polygons] == [
            triangle + [triangle[0]], square, segment + [segment[0]], point, triangle + [triangle[0]]]
        _, drawn = rows(path, "map/shapes/prediction", "LineStrips2D:strips")
        if predictions is None:
            assert drawn == []
        else:
            assert [row[0] for row in drawn] == [[p[1:3] for p in call] for call in paths]


def test_a_diagnostics_scalar_named_wall_time_is_shadowed_by_the_measured_one(tmp_path):
    """The recorder writes the scheduler's measured wall time of each call; a block that
    reports a scalar of that name does not add rows or replace it."""

    class Claims(FakeMpc):
        def step(self, t, inputs):
            out = super().step(t, inputs)
            self.diagnostics.scalars["wall_time"] = -1.0
            return out

    spy = Spy()
    path = tmp_path / "claims.rrd"
    drive(make_run(duration=0.5, blocks=[Claims()]), [spy, RerunRecorder(path)])
    times, walls = read_recording(path)["controllers/mpc/wall_time"]
    np.testing.assert_array_equal(times, [0.0, 0.1, 0.2, 0.3, 0.4])
    np.testing.assert_array_equal(walls, spy.walls["mpc"])


def test_settings_are_checked_and_the_wall_clock_gate_defaults_as_documented(tmp_path):
    with pytest.raises(ValueError, match=r"flush_interval must be > 0 s, got 0"):
        RerunRecorder(tmp_path / "r.rrd", flush_interval=0)
    with pytest.raises(ValueError, match="needs a file path, live=True, or both"):
        RerunRecorder(None, live=False)
    # a file alone: held in memory for a wall-clock second; live: a chunk every 0.1 s at most
    assert RerunRecorder(tmp_path / "r.rrd").min_flush_wall == 1.0
    assert RerunRecorder(None, live=True).min_flush_wall == 0.1
    assert RerunRecorder(tmp_path / "r.rrd", live=True, min_flush_wall=0.0).min_flush_wall == 0.0


def test_start_twice_without_finish_is_refused(tmp_path):
    recorder = RerunRecorder(tmp_path / "r.rrd")
    recorder.start(make_run(duration=0.2))
    with pytest.raises(RuntimeError, match="start called twice without finish"):
        recorder.start(make_run(duration=0.2))
    recorder.finish(-1, None)


def test_chunks_not_on_the_map_grid_keep_the_map_on_it(tmp_path):
    """Chunks of 33 rows (flush_interval 0.33 s) start between map steps: every chunk,
    the map rows stay at the multiples of 5 ticks and the run's last row, the signals
    whole; chunks of less than one tick are one row each."""
    path = tmp_path / "odd.rrd"
    info, _, _ = record(path, flush_interval=0.33, min_flush_wall=0.0)
    assert_one_chunk_per_window(path, "/signals/x", info.n_ticks + 1, 33)
    times, _ = rows(path, "map/ego", "LineStrips2D:strips")
    assert times == info.times[::5].tolist()
    np.testing.assert_array_equal(read_recording(path)["signals/x"][1], info.trace[:, 0])
    tiny = tmp_path / "tiny.rrd"
    info, _, _ = record(tiny, flush_interval=0.001, min_flush_wall=0.0, fail_at=7)
    assert_one_chunk_per_window(tiny, "/signals/x", 8, 1)  # up to the failure at tick 7


def test_a_lead_car_without_a_lateral_signal_drives_in_the_right_lane(tmp_path):
    """A plant without ``lead_y`` (a lead car that keeps its lane): drawn in the middle of
    the right lane; no driven path of it, which needs both coordinates."""
    from testbench.recording.demo import overtaking_trace

    keep = [i for i, n in enumerate(SIGNALS) if n != "lead_y"]
    info = make_run(duration=0.2)
    info.signal_names = tuple(SIGNALS[i] for i in keep)
    info.trace = overtaking_trace(info.times)[:, keep]
    path = tmp_path / "nolane.rrd"
    recorder = RerunRecorder(path)
    recorder.start(info)
    recorder.steps_complete(0, info.n_ticks)
    recorder.finish(info.n_ticks, None)
    _, lead = rows(path, "map/lead", "LineStrips2D:strips")
    first = np.array(lead[0][0])
    np.testing.assert_allclose(first[:4].mean(axis=0), [50.0, 0.5 * Geometry().lane_width], atol=1e-4)
    assert rows(path, "map/trajectory/lead", "LineStrips2D:strips") == ([], [])
    assert len(rows(path, "map/trajectory/ego", "LineStrips2D:strips")[1]) == 1


def test_recordings_go_into_new_folders_and_again_into_the_same(tmp_path):
    for name in ("a.rrd", "b.rrd"):
        path = tmp_path / "new" / "deeper" / name
        drive(make_run(duration=0.2), [RerunRecorder(path)])
        assert len(read_recording(path)["signals/x"][0]) == 21


def test_the_requirements_robustness_and_verdicts_are_logged_exactly(tmp_path):
    """Each verdict's robustness over time under ``requirements/<name>``; the log one row
    per requirement: INFO at t = 0 if it holds, ERROR at its time of violation if not."""
    from testbench.requirements.requirement import Verdict

    t = np.array([0.0, 0.1, 0.2])
    verdicts = [
        Verdict("keep lane", "always (y < 10)", 2.5, True, None, t, np.array([2.5, 3.0, 4.0])),
        Verdict("gap", "always (gap > 5)", -1.25, False, 0.1, t, np.array([1.0, -1.25, 0.5])),
        Verdict("empty", "always (v > 0)", 1.0, True, None, np.zeros(0), np.zeros(0)),
    ]
    path = tmp_path / "req.rrd"
    drive(make_run(duration=0.2), [RerunRecorder(path, verdicts=lambda: verdicts)])
    data = read_recording(path)
    np.testing.assert_array_equal(data["requirements/keep\\ lane"][0], t)
    np.testing.assert_array_equal(data["requirements/keep\\ lane"][1], [2.5, 3.0, 4.0])
    np.testing.assert_array_equal(data["requirements/gap"][1], [1.0, -1.25, 0.5])
    assert "requirements/empty" not in data
    times, texts = rows(path, "requirements/log", "TextLog:text")
    _, levels = rows(path, "requirements/log", "TextLog:level")
    assert sorted(zip(times, texts, levels)) == [
        (0.0, ["empty holds: always (v > 0) (robustness 1)"], ["INFO"]),
        (0.0, ["keep lane holds: always (y < 10) (robustness 2.5)"], ["INFO"]),
        (0.1, ["gap violated at t = 0.1 s: always (gap > 5) (robustness -1.25)"], ["ERROR"]),
    ]
    plain = tmp_path / "none.rrd"
    drive(make_run(duration=0.2), [RerunRecorder(plain)])
    assert "requirements/log" not in read_texts(plain)


def test_the_outcome_texts_word_for_word(tmp_path):
    done, failed = tmp_path / "done.rrd", tmp_path / "failed.rrd"
    record(done, min_flush_wall=0.0)
    record(failed, fail_at=347)
    summary = "completed: 1201 ticks, t = 0 .. 12.000 s"
    assert read_texts(done)["run/status"] == [(None, f"# synthetic_overtake / fake_mpc\n\n**{summary}**\n")]
    assert read_texts(done)["run/log"] == [(12.0, summary)]
    assert rows(done, "run/status", "TextDocument:media_type")[1] == [["text/markdown"]]
    assert rows(done, "run/log", "TextLog:level")[1] == [["INFO"]]
    (t, text), = read_texts(failed)["run/log"]
    assert t == pytest.approx(3.47)
    assert text == "failed at t = 3.470 s (tick 347): signal y became NaN at t = 3.47 s"


def test_the_map_is_flipped_and_each_shape_has_its_colour_and_width(full_run):
    """The 2-D view draws y downwards: the map's static scale (1, -1, 1) puts the left lane
    on top. Colours (0xRRGGBBAA) and half-widths (m) of every kind of line."""
    path, *_ = full_run
    assert rows(path, "map", "Transform3D:scale") == ([None], [[[1.0, -1.0, 1.0]]])
    expected = {
        "map/ego": ((60, 140, 255, 255), [0.08]), "map/lead": ((255, 90, 60, 255), [0.08]),
        "map/mpc/prediction": ((80, 220, 120, 255), [0.06]), "map/mpc/keep_out": ((255, 170, 0, 255), [0.06]),
        "map/trajectory/ego": ((60, 140, 255, 110), [0.04]), "map/trajectory/lead": ((255, 90, 60, 110), [0.04]),
    }
    for entity, (rgba, radius) in expected.items():
        _, colors = rows(path, entity, "LineStrips2D:colors")
        _, radii = rows(path, entity, "LineStrips2D:radii")
        packed = (rgba[0] << 24) | (rgba[1] << 16) | (rgba[2] << 8) | rgba[3]
        assert {tuple(c) for c in colors} == {(packed,)}, entity
        assert {tuple(np.float32(r)) for r in radii} == {tuple(np.float32(radius))}, entity
    _, strips = rows(path, "map/road", "LineStrips2D:strips")
    _, widths = rows(path, "map/road", "LineStrips2D:radii")
    _, colors = rows(path, "map/road", "LineStrips2D:colors")
    assert colors[-1] == [(200 << 24) | (200 << 16) | (200 << 8) | 255]
    # two edges, then the dashes: 0.08 m and 0.06 m
    np.testing.assert_array_equal(widths[-1], np.float32([0.08, 0.08] + [0.06] * (len(strips[-1]) - 2)))


@pytest.mark.parametrize("seconds", [1.0, 0.1])
def test_the_road_is_sent_again_only_when_the_cars_go_beyond_it(tmp_path, seconds):
    """Chunk by chunk (a chunk per ``seconds`` of simulated time) the static road grows to
    cover every car position seen so far (in whole 100 m blocks, 20 m behind and 60 m
    ahead), and is not sent again unchanged."""
    from testbench.recording import scene

    path = tmp_path / "road.rrd"
    info, _, _ = record(path, flush_interval=seconds, min_flush_wall=0.0)
    _, strips = rows(path, "map/road", "LineStrips2D:strips")
    spans = [(road[0][0][0], road[0][1][0]) for road in strips]  # the first edge: start, end
    assert len(spans) == len(set(spans)) > 1
    assert all(a[0] >= b[0] and a[1] <= b[1] for a, b in zip(spans, spans[1:]))
    xs = info.trace[:, [SIGNALS.index("x"), SIGNALS.index("lead_x")]]
    lo, hi = scene.road_span(float(xs.min()), float(xs.max()))
    assert spans[-1][0] == lo and spans[-1][1] == pytest.approx(hi)
    first = round(seconds / 0.01)
    assert spans[0] == scene.road_span(float(xs[:first].min()), float(xs[:first].max()))



class Varying:
    """A block whose calls report different things: scalars that come and go, calls
    without diagnostics, an integer count."""

    inputs: tuple[str, ...] = ()
    outputs = ("delta",)

    def __init__(self) -> None:
        self.name, self.period = "varying", 0.1
        self.diagnostics: Diagnostics | None = None
        self.calls = 0

    def reset(self) -> None:
        pass

    def step(self, t, inputs):
        k = self.calls
        self.calls += 1
        if k % 3 == 2:
            self.diagnostics = None
        else:
            scalars = {"always": 0.5 * k, "count": k}
            if k % 2 == 0:
                scalars["sometimes"] = -float(k)
            self.diagnostics = Diagnostics("ok" if k % 4 else "late", scalars, {})
        return np.array([0.0])


def test_scalars_that_come_and_go_are_at_the_calls_that_reported_them(tmp_path):
    path = tmp_path / "varying.rrd"
    spy = Spy()
    drive(make_run(duration=1.0, blocks=[Varying()]), [spy, RerunRecorder(path)])
    data = read_recording(path)
    calls = range(10)  # t = 0 .. 0.9
    reported = [k for k in calls if k % 3 != 2]
    np.testing.assert_array_equal(data["controllers/varying/wall_time"][0], [k / 10 for k in calls])
    np.testing.assert_array_equal(data["controllers/varying/wall_time"][1], spy.walls["varying"])
    np.testing.assert_allclose(data["controllers/varying/always"][0], [0.1 * k for k in reported])
    np.testing.assert_array_equal(data["controllers/varying/always"][1], [0.5 * k for k in reported])
    np.testing.assert_array_equal(data["controllers/varying/count"][1], reported)
    sometimes = [k for k in reported if k % 2 == 0]
    np.testing.assert_allclose(data["controllers/varying/sometimes"][0], [0.1 * k for k in sometimes])
    np.testing.assert_array_equal(data["controllers/varying/sometimes"][1], [-float(k) for k in sometimes])
    times, statuses = rows(path, "controllers/varying/status", "TextLog:text")
    _, levels = rows(path, "controllers/varying/status", "TextLog:level")
    assert times == pytest.approx([0.1 * k for k in reported])
    assert [s[0] for s in statuses] == ["ok" if k % 4 else "late" for k in reported]
    assert [lv[0] for lv in levels] == ["INFO" if k % 4 else "WARN" for k in reported]


class Slow:
    """An observer that takes ``delay`` seconds of wall-clock time per row."""

    def __init__(self, delay: float) -> None:
        self.delay = delay

    def start(self, info):
        pass

    def step_complete(self, tick):
        time.sleep(self.delay)

    def block_stepped(self, tick, block, wall_time):
        pass

    def finish(self, last_tick, failure):
        pass


def test_the_wall_clock_gate_keeps_chunks_on_the_flush_grid(tmp_path):
    """A run slower than real time: chunks of 10 rows are due every 0.1 s of simulated time
    but go out at most every 0.05 s of wall-clock time, so some are held and sent with the
    next: every chunk but the last holds a whole number of 10-row steps, and every row."""
    path = tmp_path / "gated.rrd"
    info = make_run(duration=2.0)
    drive(info, [Slow(0.0015), RerunRecorder(path, flush_interval=0.1, min_flush_wall=0.05)])
    sizes = [c.num_rows for c in RrdReader(path).stream() if c.entity_path == "/signals/x"]
    assert len(sizes) > 2 and sum(sizes) == info.n_ticks + 1
    assert all(size % 10 == 0 for size in sizes[:-1]) and any(size > 10 for size in sizes[:-1])
    np.testing.assert_array_equal(read_recording(path)["signals/x"][1], info.trace[:, 0])


def _record_rows(path: Path, names: tuple[str, ...], trace: np.ndarray, **kwargs) -> None:
    """Record a trace of these signals as the compiled loop would hand it over: in one stretch."""
    info = make_run(duration=(len(trace) - 1) * 0.01, blocks=[])
    info.signal_names, info.trace = names, trace
    recorder = RerunRecorder(path, **kwargs)
    recorder.start(info)
    recorder.steps_complete(0, info.n_ticks)
    recorder.finish(info.n_ticks, None)


def test_the_lead_car_is_drawn_where_its_signals_put_it_and_the_ego_car_needs_x_and_y(tmp_path):
    from testbench.recording.demo import overtaking_trace

    rows_ = overtaking_trace(np.arange(21) * 0.01)
    rows_[:, SIGNALS.index("lead_y")] = 7.5  # the left lane, not the default right one
    path = tmp_path / "left.rrd"
    _record_rows(path, SIGNALS, rows_)
    _, lead = rows(path, "map/lead", "LineStrips2D:strips")
    np.testing.assert_allclose(np.array(lead[0][0])[:4].mean(axis=0), [50.0, 7.5], atol=1e-4)
    no_y = tuple(n for n in SIGNALS if n != "y")
    path = tmp_path / "no_y.rrd"
    _record_rows(path, no_y, rows_[:, [SIGNALS.index(n) for n in no_y]])
    assert rows(path, "map/ego", "LineStrips2D:strips") == ([], [])
    assert rows(path, "map_relative", "Transform3D:translation") == ([], [])
    assert len(rows(path, "map/lead", "LineStrips2D:strips")[0]) == 5


def test_the_road_waits_for_a_finite_car_position(tmp_path):
    """Rows whose car positions are all NaN draw no road; the first finite ones do."""
    from testbench.recording import scene
    from testbench.recording.demo import overtaking_trace

    rows_ = overtaking_trace(np.arange(41) * 0.01)
    rows_[:20, [SIGNALS.index("x"), SIGNALS.index("lead_x")]] = np.nan
    path = tmp_path / "nan.rrd"
    info = make_run(duration=0.4, blocks=[])
    recorder = RerunRecorder(path, flush_interval=0.2, min_flush_wall=0.0)
    recorder.start(info)
    info.trace[:] = rows_
    recorder.steps_complete(0, 19)
    recorder.steps_complete(20, 40)
    recorder.finish(40, None)
    _, strips = rows(path, "map/road", "LineStrips2D:strips")
    xs = rows_[20:, [SIGNALS.index("x"), SIGNALS.index("lead_x")]]
    (road,) = strips
    assert (road[0][0][0], road[0][1][0]) == scene.road_span(float(xs.min()), float(xs.max()))
