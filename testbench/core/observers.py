"""Observers: parts that only read a run (recording, live view, progress).

The scheduler fills one row of ``RunInfo.trace`` per tick and tells each observer; an
observer never writes to the trace or to a block. Recording to Rerun is one such observer.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from testbench.core.blocks import DiscreteBlock
from testbench.core.vehicle import STUDY_VEHICLE


@dataclass(frozen=True)
class Geometry:
    """What a picture of the run needs: the road and the size of the cars (m)."""

    lane_width: float = 5.0
    n_lanes: int = 2
    car_length: float = STUDY_VEHICLE.length
    car_width: float = STUDY_VEHICLE.width


@dataclass
class RunInfo:
    """Everything an observer may read about a run; filled in by the scheduler.

    ``trace[k]`` holds the bus at tick k (time ``times[k]``): the plant outputs at that time
    and the inputs held over the following step. Rows after the current tick are not yet valid.
    """

    scenario: str
    controller: str
    base_step: float
    n_ticks: int
    signal_names: tuple[str, ...]
    times: np.ndarray
    trace: np.ndarray
    blocks: list[DiscreteBlock]
    geometry: Geometry = field(default_factory=Geometry)

    def column(self, name: str) -> np.ndarray:
        """The whole column of one signal (only rows up to the current tick are valid)."""
        return self.trace[:, self.signal_names.index(name)]


class Observer(Protocol):
    """Reads a run as it goes. All methods are called by the scheduler, in this order.

    An observer that has ``steps_complete(first, last)`` takes rows in stretches: the
    master's compiled loop (``testbench.master.fast_loop``) tells it of rows first..last at
    once instead of calling ``step_complete`` for each. One without it keeps a run on the
    Python path, where ``step_complete`` comes as each row is done.
    """

    def start(self, info: RunInfo) -> None:
        """The run begins; ``info`` stays valid (and is filled further) until ``finish``."""

    def step_complete(self, tick: int) -> None:
        """Row ``tick`` of the trace is final."""

    def block_stepped(self, tick: int, block: DiscreteBlock, wall_time: float) -> None:
        """``block`` was called at ``tick``; its ``diagnostics`` describe that call."""

    def finish(self, last_tick: int, failure: str | None) -> None:
        """The run ended after ``last_tick`` (its last valid row); ``failure`` says why it
        stopped early, or is ``None``. Flush everything here: this is also called on errors
        and on Ctrl-C."""
