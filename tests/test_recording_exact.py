"""RerunRecorder's exact behaviour where the mutation run (issue 13) found it unpinned.

Error texts word for word; a run's last controller calls after an idle block; the driven
paths and the outcome of runs of 1, 2, 3 and 11 rows and of one that fails before its
first row; a slow run on disk as it goes; a verdict that cannot be written; a viewer that
is gone (the warning, with its timeout and rerun's reason). Spawning a viewer is in
test_recording.py, beside the other test of rerun's port (one xdist worker for both). Real
.rrd files, read back with testbench.recording.reader and Rerun's own reader; nothing
depends on how the rows were cut into chunks.
"""

from __future__ import annotations

import re
import socket
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from testbench.core.observers import Observer
from testbench.recording import RerunRecorder, read_recording, read_texts
from testbench.recording import recorder as recorder_module
from testbench.recording.demo import SIGNALS, FakeMpc, QuietBlock, drive, make_run
from testbench.requirements.requirement import Verdict


def strips(path: Path, entity: str) -> list[tuple[float | None, list]]:
    """(time in s, or None if static; the row's strips) of each row of a LineStrips2D entity."""
    found = []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path != "/" + entity:
            continue
        batch = chunk.to_record_batch()
        times = ((batch.column("sim_time").cast("int64").to_numpy() / 1e9).tolist()
                 if "sim_time" in batch.schema.names else [None] * batch.num_rows)
        (column,) = [i for i, f in enumerate(batch.schema)
                     if (f.metadata or {}).get(b"rerun:component") == b"LineStrips2D:strips"]
        found += zip(times, batch.column(column).to_pylist())
    return found


def test_the_error_texts_word_for_word(tmp_path):
    with pytest.raises(ValueError) as error:
        RerunRecorder(None)
    assert str(error.value) == "RerunRecorder needs a file path, live=True, or both"
    recorder = RerunRecorder(tmp_path / "r.rrd")
    recorder.start(make_run(duration=0.1))
    with pytest.raises(RuntimeError) as error:
        recorder.start(make_run(duration=0.1))
    assert str(error.value) == "RerunRecorder.start called twice without finish"
    recorder.finish(-1, None)


def test_two_recordings_have_their_own_recording_ids(tmp_path):
    """A viewer that opens two files of one process shows two recordings, not one merged."""
    recorder = RerunRecorder(tmp_path / "a.rrd")
    drive(make_run(duration=0.1), [recorder])
    recorder.path = tmp_path / "b.rrd"
    drive(make_run(duration=0.1), [recorder])
    ids = [RrdReader(tmp_path / name).recordings()[0].recording_id for name in ("a.rrd", "b.rrd")]
    assert ids[0] != ids[1]


def test_the_last_calls_are_recorded_also_when_an_earlier_block_was_idle(tmp_path):
    """The reference (every 0.5 s) is met first, then the MPC (every 0.1 s). Chunks of
    0.3 s: the last one, t = 0.6 .. 0.8, has MPC calls (0.6, 0.7) and none of the
    reference's. Every call of both is in the file, with its values."""
    spy_calls: list[tuple[int, dict]] = []

    class Spied(FakeMpc):
        def step(self, t, inputs):
            out = super().step(t, inputs)
            spy_calls.append((round(t * 100), dict(self.diagnostics.scalars)))
            return out

    path = tmp_path / "idle.rrd"
    info = make_run(duration=0.8, blocks=[QuietBlock(period=0.5), Spied()])
    drive(info, [RerunRecorder(path, flush_interval=0.3, min_flush_wall=0.0)])
    data = read_recording(path)
    np.testing.assert_array_equal(data["controllers/reference/wall_time"][0], [0.0, 0.5])
    calls = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7]
    np.testing.assert_allclose(data["controllers/mpc/wall_time"][0], calls, atol=1e-12)
    np.testing.assert_array_equal(data["controllers/mpc/cost"][1], [s["cost"] for _, s in spy_calls])
    assert [t for t, _ in read_texts(path)["controllers/mpc/status"]] == pytest.approx(calls)
    assert [t for t, _ in strips(path, "map/mpc/prediction")] == pytest.approx(calls)


def test_a_run_slower_than_the_wall_clock_gate_is_on_disk_as_it_goes(tmp_path):
    """A chunk per simulated second, the gate open (min_flush_wall=0): halfway through the
    run, before anything is closed, the file on disk already holds the rows of the first
    six seconds, so a run killed there loses little."""
    path = tmp_path / "slow.rrd"
    seen: list[int] = []

    class Halfway(Observer):  # the protocol's other methods do nothing
        def step_complete(self, tick):
            if tick != 600:
                return
            deadline = time.monotonic() + 10  # the file sink writes on its own thread
            while True:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # no footer yet: still being written
                    try:
                        rows = len(read_recording(path).get("signals/y", ((),))[0])
                    except (OSError, ValueError, RuntimeError):
                        rows = 0
                if rows >= 600 or time.monotonic() > deadline:
                    seen.append(rows)
                    return
                time.sleep(0.05)

    drive(make_run(), [RerunRecorder(path, min_flush_wall=0.0), Halfway()])
    assert seen == [600]  # t = 0 .. 5.99 s: every row of the chunks sent so far


@pytest.mark.parametrize(("fail_at", "duration", "path_ticks"), [
    (0, 12.0, None),  # one row: a point, no path
    (1, 12.0, [0, 1]),  # two rows: both
    (2, 12.0, [0, 2]),  # three: the first and the last (map step 0.05 s = 5 rows)
    (None, 0.1, [0, 5, 10]),  # eleven, completed: the last row is on the map grid, once
])
def test_the_driven_path_holds_every_map_step_and_the_last_row_once(tmp_path, fail_at, duration, path_ticks):
    path = tmp_path / "path.rrd"
    info = make_run(duration=duration)
    drive(info, [RerunRecorder(path)], fail_at=fail_at)
    drawn = strips(path, "map/trajectory/ego")
    if path_ticks is None:
        assert drawn == []
        return
    ((t, (points,)),) = drawn
    assert t is None  # static: the whole path at any time
    x, y = SIGNALS.index("x"), SIGNALS.index("y")
    np.testing.assert_allclose(points, info.trace[path_ticks][:, [x, y]], rtol=1e-6, atol=1e-4)


@pytest.mark.parametrize(("last_tick", "failure", "t_log", "summary"), [
    (-1, "model failed to initialise", 0.0, "failed at t = 0.000 s (tick -1): model failed to initialise"),
    (0, "signal y became NaN", 0.0, "failed at t = 0.000 s (tick 0): signal y became NaN"),
    (1, "signal y became NaN", 0.01, "failed at t = 0.010 s (tick 1): signal y became NaN"),
])
def test_a_run_that_fails_at_once_ends_at_its_last_valid_time(tmp_path, last_tick, failure, t_log, summary):
    """The outcome's log line is at the last valid row's time; before the first row
    (the model did not initialise) at t = 0, not at the end of the planned run."""
    path = tmp_path / "early.rrd"
    info = make_run(duration=12.0)
    recorder = RerunRecorder(path)
    recorder.start(info)
    if last_tick >= 0:
        info.trace[: last_tick + 1] = 0.0
        recorder.steps_complete(0, last_tick)
    recorder.finish(last_tick, failure)
    texts = read_texts(path)
    assert texts["run/log"] == [(t_log, summary)]
    assert texts["run/status"] == [(None, f"# synthetic_overtake / fake_mpc\n\n**{summary}**\n")]


def test_a_verdict_that_cannot_be_written_is_an_error_and_the_file_still_holds_the_run(tmp_path):
    """A requirement whose robustness has fewer values than times: refused with rerun's
    reason, not left out of the recording with a warning; the file is closed all the same."""
    t = np.array([0.0, 0.1, 0.2])
    bad = Verdict("gap", "always (gap > 5)", 1.0, True, None, t, np.array([1.0, 2.0]))
    path = tmp_path / "bad.rrd"
    info = make_run(duration=0.2)
    with pytest.raises(ValueError) as error:
        drive(info, [RerunRecorder(path, verdicts=lambda: [bad])])
    assert str(error.value) == ("All columns must have the same length. "
                                "Expected 3 but component 'Scalars:scalars' has 2.")
    data = read_recording(path)
    np.testing.assert_array_equal(data["signals/y"][1], info.trace[:, SIGNALS.index("y")])
    assert read_texts(path)["run/log"] == [(0.2, "completed: 21 ticks, t = 0 .. 0.200 s")]


def test_a_viewer_that_is_gone_costs_a_warning_with_the_timeout_and_the_reason(tmp_path, caplog, monkeypatch):
    """Live to a port where no viewer listens (bound by the test, never listening: nothing
    else can take it): the file gets the whole run, and one warning says how long the
    recorder waited and why rerun gave up."""
    monkeypatch.setattr(recorder_module, "LIVE_FLUSH_TIMEOUT", 1.0)
    with socket.socket() as closed:
        closed.bind(("127.0.0.1", 0))
        url = f"rerun+http://127.0.0.1:{closed.getsockname()[1]}/proxy"
        path = tmp_path / "gone.rrd"
        info = make_run(duration=0.2)
        drive(info, [RerunRecorder(path, live=True, viewer_url=url)])
    (record,) = [r for r in caplog.records if r.name == recorder_module.__name__]
    assert record.levelname == "WARNING"
    message = record.getMessage()
    head = "live viewer did not take all data within 1 s: "
    assert message.startswith(head), message
    # rerun's reason: its flush timed out, or it could not connect (which comes first varies)
    reasons = rf"Flush timed out - not all log messages were sent|gRPC has been unable to connect for \d+s, uri: {re.escape(url)}"
    assert re.fullmatch(reasons, message[len(head):]), message
    np.testing.assert_array_equal(read_recording(path)["signals/y"][1], info.trace[:, SIGNALS.index("y")])
    assert read_texts(path)["run/log"] == [(0.2, "completed: 21 ticks, t = 0 .. 0.200 s")]
