"""Where faults act in a tick: sensor faults on the copy of the bus the blocks read,
actuator faults on the copy the plants take their inputs from.

Each changed signal gets a trace column of its own (``<signal>.measured`` /
``<signal>.applied``). An actuator fault on a direct-feedthrough plant's output acts once
that output is read in the feedthrough pass, not before.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from testbench.core.blocks import Manipulator, Plant
from testbench.core.errors import ScenarioError

StagedFault = tuple[Manipulator, int, int]
"""A fault, the bus index of its signal and the trace column of the changed value."""


@dataclass
class FaultStages:
    """The run's faults sorted by the moment of the tick they act in."""

    sensors: list[StagedFault] = field(default_factory=list)
    actuators: list[StagedFault] = field(default_factory=list)
    """Every actuator fault (a copy of the bus for the plants is needed when there is one)."""
    actuators_now: list[StagedFault] = field(default_factory=list)
    """Actuator faults that act right after the blocks (not on a feedthrough output)."""
    after_plant: dict[int, list[StagedFault]] = field(default_factory=dict)
    """id(feedthrough plant) -> actuator faults on its outputs, acting once they are read."""
    columns: tuple[str, ...] = ()
    """The trace columns of the changed signals, after the bus's own."""


def stage_faults(manipulators: Sequence[Manipulator], names: Sequence[str],
                 index: Mapping[str, int], feed_plants: Sequence[Plant]) -> FaultStages:
    """Resolve each fault's signal and stage; errors name the fault."""
    stages = FaultStages()
    extra: list[str] = []
    for m in manipulators:
        if m.signal not in index:
            raise ScenarioError(
                f"fault '{m.name}' acts on signal '{m.signal}', which no block provides "
                f"(signals: {', '.join(names)})"
            )
        if m.stage not in ("measure", "actuate"):
            raise ScenarioError(f"fault '{m.name}': stage {m.stage!r} is not 'measure' or 'actuate'")
        column = f"{m.signal}.{'measured' if m.stage == 'measure' else 'applied'}"
        if column not in extra:
            extra.append(column)
        stage = stages.sensors if m.stage == "measure" else stages.actuators
        stage.append((m, index[m.signal], len(names) + extra.index(column)))
    feed_outputs = {n for p in feed_plants for n in p.outputs}
    stages.after_plant = {id(p): [a for a in stages.actuators if names[a[1]] in p.outputs]
                          for p in feed_plants}
    stages.actuators_now = [a for a in stages.actuators if names[a[1]] not in feed_outputs]
    stages.columns = tuple(extra)
    return stages


__all__ = ["FaultStages", "StagedFault", "stage_faults"]
