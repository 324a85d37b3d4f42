"""Integer-tick time: the run's clock never accumulates float steps.

Time is a tick count k of the base step, itself an integer number of nanoseconds; the time
in seconds of tick k is ``k * base_ns / 1e9``, computed afresh for every tick.
"""

from __future__ import annotations

from dataclasses import dataclass

from testbench.core.errors import ScenarioError

NS_PER_S = 1_000_000_000


def seconds_to_ns(seconds: float, what: str) -> int:
    """Round a duration to whole nanoseconds; refuse values that are not positive."""
    if not seconds > 0:
        raise ScenarioError(f"{what} = {seconds!r}: must be a positive number of seconds")
    return round(seconds * NS_PER_S)


@dataclass(frozen=True)
class TimeBase:
    """The base step of a run, in integer nanoseconds."""

    base_ns: int

    @classmethod
    def from_seconds(cls, base_step: float) -> TimeBase:
        return cls(seconds_to_ns(base_step, "base_step"))

    @property
    def base_step(self) -> float:
        return self.base_ns / NS_PER_S

    def time(self, tick: int) -> float:
        """Seconds at ``tick``."""
        return tick * self.base_ns / NS_PER_S

    def ticks(self, seconds: float, what: str) -> int:
        """Whole base steps in ``seconds``; a value that is not a multiple is an error."""
        ns = seconds_to_ns(seconds, what)
        ticks, rest = divmod(ns, self.base_ns)
        if rest != 0 or ticks == 0:
            raise ScenarioError(
                f"{what} = {seconds!r} s is not a whole multiple of the base step "
                f"{self.base_step!r} s: use a multiple such as {max(ticks, 1) * self.base_step:g} s"
            )
        return ticks
