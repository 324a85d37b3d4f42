"""The base every discrete block's settings share: how often the block runs.

A block's period has one name, ``period``, in every settings table (``pid.period``,
``open_loop.period``, ``mpc.period``); ``call_period`` is the resolved value in s, for
settings whose ``period`` may be left out (the MPC's: None = its model's sample time T).
The base declares no dataclass field, so each table keeps its own default and key order.
"""

from __future__ import annotations


class PeriodicSettings:
    """Settings of a discrete block; subclasses are dataclasses with a ``period`` field."""

    period: float | None
    """How often the block runs (s), a whole multiple of the base step."""

    @property
    def call_period(self) -> float:
        """The block's period in s."""
        if self.period is None:
            raise TypeError(f"{type(self).__name__}.period: no default for None")
        return float(self.period)
