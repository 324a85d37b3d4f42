"""The open-loop "controller": applies a given input signal, for testing plants.

delta(t) = piecewise-linear table (held constant outside it) + amplitude * sin(2 pi f t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from testbench.core.blocks import Diagnostics
from testbench.core.errors import ScenarioError
from testbench.core.settings import PeriodicSettings


@dataclass
class OpenLoopSettings(PeriodicSettings):
    """The input signal to apply."""

    times: list[float] = field(default_factory=lambda: [0.0])
    """Break points of the table (s), increasing."""
    values: list[float] = field(default_factory=lambda: [0.0])
    """delta at each break point (rad), linear in between."""
    amplitude: float = 0.0
    """Amplitude of an added sine (rad)."""
    frequency: float = 0.0
    """Frequency of the added sine (Hz)."""
    period: float = 0.01
    """How often the input is updated (s)."""

    def check(self) -> None:
        if len(self.times) != len(self.values) or not self.times:
            raise ScenarioError(
                f"open_loop.times has {len(self.times)} entries and open_loop.values "
                f"{len(self.values)}: give one value per time (at least one)"
            )
        if any(b <= a for a, b in zip(self.times, self.times[1:])):
            raise ScenarioError("open_loop.times: must be strictly increasing")


class OpenLoop:
    """Plays back the configured signal as ``delta``."""

    inputs: tuple[str, ...] = ()
    outputs = ("delta",)

    def __init__(self, settings: OpenLoopSettings, name: str = "open-loop") -> None:
        settings.check()
        self.settings = settings
        self.name = name
        self.period = settings.call_period
        self.diagnostics: Diagnostics | None = None

    def reset(self) -> None:
        pass

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        s = self.settings
        value = float(np.interp(t, s.times, s.values))
        if s.amplitude:
            value += s.amplitude * math.sin(2 * math.pi * s.frequency * t)
        return np.array([value])
