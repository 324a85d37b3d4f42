"""How plants meet the bus: the connection list and the bus layout.

Every signal is on one bus with one writer: plant outputs, then block outputs, by name.
A plant input reads the bus signal of its own name unless a ``PlantConnection`` says
which signal feeds it; plants are never rewired by changing their attributes. Blocks read
bus signals by name.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

from testbench.core.blocks import DiscreteBlock, Plant
from testbench.core.errors import ScenarioError


@dataclass(frozen=True)
class PlantConnection:
    """Bus signal ``signal`` feeds the input ``input`` of the plant named ``plant``."""

    signal: str
    plant: str
    input: str

    def __str__(self) -> str:
        return f"{self.signal} -> {self.plant}.{self.input}"


@dataclass(frozen=True)
class Wiring:
    """What the master needs beyond the plants and blocks themselves."""

    connections: Sequence[PlantConnection] = ()
    feedthrough: Mapping[str, Mapping[str, tuple[str, ...]]] = field(default_factory=dict)
    """Plant name -> output -> the plant's own inputs it depends on at the same instant,
    for plants whose ``feedthrough`` attribute does not say (an FMU's ModelStructure)."""


NO_WIRING = Wiring()


def input_signals(plants: Sequence[Plant], connections: Sequence[PlantConnection] = ()
                  ) -> list[tuple[str, ...]]:
    """The bus signal each plant input reads, per plant in order.

    Raises ScenarioError for a connection into no plant's input or a second one into the
    same input.
    """
    fed: dict[tuple[str, str], str] = {}
    for conn in connections:
        key = (conn.plant, conn.input)
        if key in fed:
            raise ScenarioError(f"connection {conn}: {conn.plant}.{conn.input} is already fed "
                                f"by another connection; an input takes one connection")
        fed[key] = conn.signal
    inputs = {(p.name, i) for p in plants for i in p.inputs}
    for conn in connections:
        if (conn.plant, conn.input) not in inputs:
            raise ScenarioError(f"connection {conn}: no plant {conn.plant!r} with input "
                                f"{conn.input!r}")
    return [tuple(fed.get((p.name, i), i) for i in p.inputs) for p in plants]


def bus_layout(plants: Sequence[Plant], blocks: Sequence[DiscreteBlock],
               plant_inputs: Sequence[tuple[str, ...]]) -> tuple[str, ...]:
    """Every signal once: plant outputs, then block outputs; one writer per signal, and a
    writer for every signal a plant (``plant_inputs``, see ``input_signals``) or block reads."""
    names: list[str] = []
    writer: dict[str, str] = {}
    for part in [*plants, *blocks]:
        for name in part.outputs:
            if name in writer:
                raise ScenarioError(
                    f"signal '{name}' is written by both '{writer[name]}' and '{part.name}': "
                    "map one of them to another name"
                )
            writer[name] = part.name
            names.append(name)
    readers = [*zip(plants, plant_inputs), *((b, b.inputs) for b in blocks)]
    for part, reads in readers:
        for name in reads:
            if name not in writer:
                raise ScenarioError(
                    f"'{part.name}' reads signal '{name}' but no block provides it "
                    f"(signals: {', '.join(names)})"
                )
    return tuple(names)


__all__ = ["NO_WIRING", "PlantConnection", "Wiring", "bus_layout", "input_signals"]
