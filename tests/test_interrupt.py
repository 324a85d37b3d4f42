"""Ctrl-C keeps everything recorded so far: exit code 130, one line, a readable .rrd and a
summary marked not completed, "interrupted".

One test sends a real SIGINT to a real ``python -m testbench run``; one interrupts
in process at a known tick, so it can check the recording row by row.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import testbench
from testbench.recording import read_recording, read_texts
from testbench.assembly.runner import summary_path_for

# 6000 s at 0.01 s is 600 000 ticks, about 10 s of wall time here: far more than the ~1 s
# the test waits before Ctrl-C, so the run is surely still going when the signal comes.
LONG_RUN_S = "6000"


@pytest.fixture(autouse=True)
def default_sigint():
    """Ctrl-C as a terminal delivers it, whatever pytest started with: under ``nohup``, in a
    background job or on some CI runners SIGINT is ignored (then Python installs no
    KeyboardInterrupt handler, and a child inherits the ignoring) or blocked. A child started
    meanwhile gets SIGINT at its default: exec resets a caught signal (never an ignored one)
    and the mask is inherited unblocked, so its Python installs the handler too (no
    ``preexec_fn``, which is unsafe with threads)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    yield
    signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    signal.signal(signal.SIGINT, previous)


def _contiguous_ticks(times: np.ndarray, step: float = 0.01) -> int:
    """The number of ticks 0, step, 2 step, ... that ``times`` holds, all present."""
    ticks = np.unique(np.round(times / step).astype(np.int64))
    assert ticks[0] == 0 and np.array_equal(ticks, np.arange(len(ticks))), "a row is missing"
    return len(ticks)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child is POSIX")
def test_ctrl_c_keeps_the_recording_and_summary(tmp_path: Path) -> None:
    out = tmp_path / "long.rrd"
    process = subprocess.Popen(
        [sys.executable, "-m", "testbench", "run", "--scenario", "overtake", "--ctrl", "pid",
         "--duration", LONG_RUN_S, "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        # The recording file appears when the run starts and grows as it goes: wait until it
        # has grown twice, so the signal surely lands in the loop and not in the imports.
        deadline = time.monotonic() + 60
        sizes = set()
        while len({s for s in sizes if s > 0}) < 3:
            assert process.poll() is None, process.communicate()
            assert time.monotonic() < deadline, "the run did not start recording within 60 s"
            if out.exists():
                sizes.add(out.stat().st_size)
            time.sleep(0.02)
        time.sleep(0.3)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()

    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr
    lines = stderr.strip().splitlines()
    assert lines == ["testbench: interrupted; the recording and summary so far are kept"], stderr

    summary = json.loads(summary_path_for(out).read_text())
    assert summary["completed"] is False
    assert "interrupted" in summary["failure"]
    stopped = summary["simulated_time"]
    assert 0 < stopped < float(LONG_RUN_S)
    assert f"t = {stopped:.6g} s" in summary["failure"]

    series = read_recording(out)
    for signal_name in ("x", "y", "theta", "delta", "lead_x"):
        times, values = series[f"signals/{signal_name}"]
        n = _contiguous_ticks(times)
        assert (n - 1) * 0.01 == pytest.approx(stopped), signal_name
        assert np.all(np.isfinite(values))
    assert "interrupted" in read_texts(out)["run/status"][-1][1]


class _CtrlCAt:
    """An observer that presses Ctrl-C when tick ``at`` is complete."""

    def __init__(self, at: int) -> None:
        self.at = at

    def start(self, info) -> None:
        pass

    def block_stepped(self, tick, block, wall_time) -> None:
        pass

    def step_complete(self, tick: int) -> None:
        if tick == self.at:
            signal.raise_signal(signal.SIGINT)  # Python's handler: KeyboardInterrupt here

    def finish(self, last_tick, failure) -> None:
        pass


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_interrupt_at_a_known_tick_keeps_every_row_up_to_it(tmp_path, fmi_version):
    out = tmp_path / "cut.rrd"
    with pytest.raises(KeyboardInterrupt):
        testbench.run(None, "pid", "overtake", out=out, observers=[_CtrlCAt(537)],
                      overrides=[f"plant.fmi_version={fmi_version}"])
    summary = json.loads(summary_path_for(out).read_text())
    assert summary["completed"] is False and "interrupted" in summary["failure"]
    assert summary["simulated_time"] == pytest.approx(5.37)

    # The recording holds exactly the rows 0..537 of an uninterrupted run.
    full = testbench.run(None, "pid", "overtake", record=False, duration=5.37,
                         overrides=[f"plant.fmi_version={fmi_version}"])
    series = read_recording(out)
    for name in ("x", "y", "theta", "delta", "y_ref", "lead_x"):
        times, values = series[f"signals/{name}"]
        assert len(times) == 538
        np.testing.assert_array_equal(times, full.times)
        np.testing.assert_array_equal(values, full.signals[name])
