"""When a block's output reaches the plants: at once, after its measured call time, or
after a fixed delay, always in whole base steps."""

from __future__ import annotations

import math
from dataclasses import dataclass

from testbench.core.errors import ScenarioError


@dataclass(frozen=True)
class Latency:
    """When a controller's output reaches the plant.

    ``zero``: at once, in the tick it was computed (the paper's assumption). ``measured``:
    after the call's measured wall time, rounded up to whole base steps. ``fixed``: after
    ``seconds``, rounded up to whole base steps. Applies to blocks that drive a plant input.
    """

    mode: str = "zero"
    seconds: float = 0.0

    @classmethod
    def parse(cls, text: str | float) -> Latency:
        if isinstance(text, (int, float)) and not isinstance(text, bool):
            value = float(text)
        elif text in ("zero", "measured"):
            return cls(str(text))
        else:
            try:
                value = float(text)
            except (TypeError, ValueError):
                raise ScenarioError(
                    f"latency = {text!r}: use 'zero', 'measured' or a delay in seconds"
                ) from None
        if not (value >= 0 and math.isfinite(value)):
            raise ScenarioError(f"latency = {text!r}: a fixed delay must be >= 0 seconds")
        return cls("fixed", value)

    @property
    def measured(self) -> bool:
        """The delay is each call's own wall time."""
        return self.mode == "measured"

    def fixed_ticks(self, base_step: float) -> int:
        """A fixed delay in whole base steps, rounded up (0 for ``zero``)."""
        return math.ceil(round(self.seconds / base_step, 9))

    def measured_ticks(self, wall: float, base_step: float) -> int:
        """A call's wall time in whole base steps, rounded up."""
        return math.ceil(wall / base_step)
