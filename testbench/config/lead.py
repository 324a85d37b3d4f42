"""The lead car's manoeuvres: the ``[[faults]]`` kinds lead-brake and lead-lane-change, and
what the scenario's lead settings hold of them (``scenario.lead.manoeuvres``, read by the
lead car's model). Apart from the other fault kinds (``testbench.config.faults``), which a
scenario without faults does not load: these every scenario needs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass
class LeadBrakeFault:
    """The lead car brakes at ``at`` with ``decel`` (m/s^2) down to ``min_speed``."""

    at: float = 5.0
    decel: float = 4.0
    min_speed: float = 0.0


@dataclass
class LeadLaneChangeFault:
    """The lead car moves to lateral position ``y`` from ``at``, over ``duration`` s."""

    at: float = 5.0
    y: float = 7.5
    duration: float = 2.0


@dataclass
class LeadManoeuvres:
    """What the lead car does besides driving on: at most one braking, one lane change."""

    brake: LeadBrakeFault | None = None
    lane_change: LeadLaneChangeFault | None = None

    @property
    def any(self) -> bool:
        return self.brake is not None or self.lane_change is not None


def lead_manoeuvres(faults: list[Any]) -> LeadManoeuvres:
    """The lead-car entries of a parsed ``[[faults]]`` list (``parse_faults`` allows one each)."""
    return LeadManoeuvres(
        brake=next((f for f in faults if isinstance(f, LeadBrakeFault)), None),
        lane_change=next((f for f in faults if isinstance(f, LeadLaneChangeFault)), None))
