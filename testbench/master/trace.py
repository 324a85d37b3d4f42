"""What a run leaves behind: the bus at every tick (the trace) and each block's call log."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from testbench.core.blocks import SimulationEnded


@dataclass
class BlockCalls:
    """The scheduler's own account of one block's calls."""

    ticks: list[int] = field(default_factory=list)
    wall_times: list[float] = field(default_factory=list)
    delay_ticks: list[int] = field(default_factory=list)
    overruns: int = 0
    errors: int = 0
    """Calls that raised; the block's outputs were held instead."""
    last_error: str | None = None


@dataclass
class Trace:
    """What a run produced: the bus at every tick and every block call."""

    times: np.ndarray
    signal_names: tuple[str, ...]
    values: np.ndarray
    calls: dict[str, BlockCalls]
    last_tick: int
    failure: str | None = None
    error: BaseException | None = None
    ended: SimulationEnded | None = None
    """The plant's request that ended the run before its duration (not a failure)."""

    def signal(self, name: str) -> np.ndarray:
        """One signal over the ticks that ran."""
        return self.values[: self.last_tick + 1, self.signal_names.index(name)]


__all__ = ["BlockCalls", "Trace"]
