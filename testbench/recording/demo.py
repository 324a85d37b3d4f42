"""A synthetic overtaking run, for the recording tests, its benchmark and a look at the layout.

No FMU and no solver: the ego car drives at 30 m/s, moves to the left lane along a smooth
(raised-cosine) path, passes a lead car doing 25 m/s in the right lane and moves back; a
fake controller called every 0.1 s reports diagnostics like an MPC would. The driver below
calls the observers in the scheduler's order. ``python -m testbench.recording.demo out.rrd``
writes such a recording to look at with ``rerun out.rrd``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from testbench.core.blocks import Diagnostics
from testbench.core.observers import Geometry, Observer, RunInfo

SIGNALS = ("x", "y", "theta", "delta", "y_ref", "lead_x", "lead_y", "lead_v", "v", "yaw_rate")
EGO_SPEED = 30.0
LEAD_SPEED = 25.0
LEAD_START = 50.0
WHEELBASE = 2.7
RIGHT, LEFT = 2.5, 7.5


def _lane_change(t: np.ndarray, t0: float, duration: float, y0: float, y1: float) -> np.ndarray:
    s = np.clip((t - t0) / duration, 0.0, 1.0)
    return y0 + (y1 - y0) * 0.5 * (1.0 - np.cos(np.pi * s))


def overtaking_trace(times: np.ndarray) -> np.ndarray:
    """Rows of SIGNALS for each time: a plausible double lane change past the lead car."""
    x = EGO_SPEED * times
    y = _lane_change(times, 1.0, 2.0, RIGHT, LEFT) + _lane_change(times, 7.0, 2.0, 0.0, RIGHT - LEFT)
    dt = times[1] - times[0] if len(times) > 1 else 0.01
    theta = np.arctan2(np.gradient(y, dt), EGO_SPEED)
    yaw_rate = np.gradient(theta, dt)
    delta = np.arctan(WHEELBASE * yaw_rate / EGO_SPEED)
    y_ref = np.where((times >= 0.8) & (times < 6.8), LEFT, RIGHT)
    lead_x = LEAD_START + LEAD_SPEED * times
    return np.column_stack(
        [x, y, theta, delta, y_ref, lead_x, np.full_like(times, RIGHT), np.full_like(times, LEAD_SPEED),
         np.full_like(times, EGO_SPEED), yaw_rate]
    )


class FakeMpc:
    """A DiscreteBlock that reports MPC-like diagnostics (prediction, keep-out, solve time)."""

    inputs = ("x", "y", "theta", "lead_x", "lead_y")
    outputs = ("delta",)

    def __init__(self, name: str = "mpc", period: float = 0.1, horizon: int = 20) -> None:
        self.name = name
        self.period = period
        self.horizon = horizon
        self.diagnostics: Diagnostics | None = None
        self.calls = 0

    def reset(self) -> None:
        self.diagnostics = None
        self.calls = 0

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        x, y, theta, lead_x, lead_y = inputs
        tk = t + self.period * np.arange(self.horizon)
        px = x + EGO_SPEED * (tk - t)
        py = y + np.sin(theta) * EGO_SPEED * (tk - t)
        prediction = np.column_stack([tk, px, py, np.full(self.horizon, theta)])
        hl, hw = 10.0, 2.5
        keep_out = np.array([[lead_x - hl, lead_y - hw], [lead_x + hl, lead_y - hw],
                             [lead_x + hl, lead_y + hw], [lead_x - hl, lead_y + hw]])
        self.calls += 1
        status = "ok" if self.calls % 40 else "fallback"
        self.diagnostics = Diagnostics(
            status=status,
            scalars={"solve_time": 1e-3 + 1e-4 * (self.calls % 7), "iterations": float(5 + self.calls % 4),
                     "cost": float(abs(y - RIGHT) * 10.0)},
            arrays={"prediction": prediction, "keep_out": keep_out},
        )
        return np.array([0.0])


class QuietBlock:
    """A DiscreteBlock without diagnostics (a reference generator)."""

    inputs: tuple[str, ...] = ()
    outputs = ("y_ref",)

    def __init__(self, name: str = "reference", period: float = 0.5) -> None:
        self.name = name
        self.period = period
        self.diagnostics: Diagnostics | None = None

    def reset(self) -> None:
        pass

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        return np.array([RIGHT])


def make_run(duration: float = 12.0, base_step: float = 0.01, blocks: Sequence | None = None) -> RunInfo:
    """A RunInfo with times filled and the trace still NaN, as the scheduler starts one:
    ``n_ticks`` steps, so ``n_ticks + 1`` rows (t = 0 ... duration)."""
    n_ticks = int(round(duration / base_step))
    times = np.arange(n_ticks + 1) * round(base_step * 1e9) / 1e9  # as the scheduler: exact ns
    return RunInfo(
        scenario="synthetic_overtake",
        controller="fake_mpc",
        base_step=base_step,
        n_ticks=n_ticks,
        signal_names=SIGNALS,
        times=times,
        trace=np.full((n_ticks + 1, len(SIGNALS)), np.nan),
        blocks=list(blocks) if blocks is not None else [FakeMpc(), QuietBlock()],
        geometry=Geometry(),
    )


def drive(info: RunInfo, observers: Sequence[Observer], fail_at: int | None = None) -> int:
    """Fill the trace tick by tick, calling blocks and observers as the scheduler does
    (blocks due at a tick first, then ``step_complete``; no block call at the last tick).

    Returns the last valid tick. With ``fail_at`` the run stops after that tick with a failure.
    """
    rows = overtaking_trace(info.times)
    index = {n: i for i, n in enumerate(info.signal_names)}
    ins = {b.name: [index[s] for s in b.inputs] for b in info.blocks}
    every = {b.name: max(1, round(b.period / info.base_step)) for b in info.blocks}
    for obs in observers:
        obs.start(info)
    last = info.n_ticks if fail_at is None else fail_at
    for k in range(last + 1):
        info.trace[k] = rows[k]
        for b in info.blocks:
            if k % every[b.name] == 0 and k < info.n_ticks:
                t0 = time.perf_counter()
                b.step(float(info.times[k]), info.trace[k, ins[b.name]])
                wall = time.perf_counter() - t0
                for obs in observers:
                    obs.block_stepped(k, b, wall)
        for obs in observers:
            obs.step_complete(k)
    failure = None if fail_at is None else f"signal y became NaN at t = {info.times[last]:.2f} s"
    for obs in observers:
        obs.finish(last, failure)
    return last


def main(argv: list[str] | None = None) -> None:
    """Write a synthetic recording to the path given (default: synthetic.rrd)."""
    from testbench.recording.recorder import RerunRecorder

    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0] if args else "synthetic.rrd")
    drive(make_run(), [RerunRecorder(path)])
    print(path)


if __name__ == "__main__":
    main()
