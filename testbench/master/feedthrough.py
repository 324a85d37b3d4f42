"""Direct feedthrough between plants: which plants pass an input to an output within a
tick, in which order to evaluate them, and the algebraic loops that make it impossible.

A plant declares ``feedthrough: dict[output, tuple[input, ...]]`` in its own input names, or
the wiring declares it for the plant (FMUs: from their ModelStructure, see
``testbench.assembly.system.fmu_feedthrough``); a plant with neither has none. The
connections turn input names into the bus signals they read.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from testbench.core.blocks import Plant
from testbench.core.errors import ScenarioError
from testbench.master.connections import NO_WIRING, Wiring, input_signals


def feedthrough_of(plant: Plant, reads: Sequence[str],
                   declared: Mapping[str, Sequence[str]] | None = None
                   ) -> dict[str, tuple[str, ...]]:
    """Output signal -> the bus signals it depends on at the same instant (may be empty).

    ``reads`` are the bus signals of the plant's inputs (in their order); ``declared``
    (default: the plant's optional ``feedthrough`` attribute) names them by the plant's own
    inputs. A plant without either has none (its inputs act on its outputs only through a
    step), as the built-in vehicle models.
    """
    if declared is None:
        declared = getattr(plant, "feedthrough", None) or {}
    signal_of = dict(zip(plant.inputs, reads))
    found = {out: tuple(signal_of[i] for i in deps if i in signal_of)
             for out, deps in declared.items() if out in plant.outputs}
    return {out: deps for out, deps in found.items() if deps}


def feedthrough_order(plants: Sequence[Plant], wiring: Wiring = NO_WIRING) -> list[Plant]:
    """The direct-feedthrough plants, each after those whose feedthrough outputs it reads.

    Raises ScenarioError naming the loop when the feedthrough dependencies form a cycle.
    """
    reads = dict(zip(map(id, plants), input_signals(plants, wiring.connections)))
    deps = {id(p): feedthrough_of(p, reads[id(p)], wiring.feedthrough.get(p.name))
            for p in plants}
    direct = [p for p in plants if deps[id(p)]]
    writer = {out: p for p in direct for out in deps[id(p)]}
    after: dict[int, list[Plant]] = {id(p): [] for p in direct}
    for p in direct:
        needed = {writer[s] for s in reads[id(p)] if s in writer and writer[s] is not p}
        after[id(p)] = [q for q in direct if q in needed]
    order: list[Plant] = []
    state: dict[int, int] = {}  # 1 visiting, 2 done

    def visit(p: Plant) -> None:
        state[id(p)] = 1
        for q in after[id(p)]:
            if state.get(id(q)) == 1:
                raise ScenarioError(_loop_message(direct, deps))
            if state.get(id(q)) is None:
                visit(q)
        state[id(p)] = 2
        order.append(p)

    for p in direct:
        if id(p) not in state:
            visit(p)
    # A signal-level cycle within one plant (its output fed back to its own input).
    for p in direct:
        for out, ins in deps[id(p)].items():
            if out in ins:
                raise ScenarioError(_loop_message(direct, deps))
    return order


def _loop_message(direct: Sequence[Plant], deps: dict[int, dict[str, tuple[str, ...]]]) -> str:
    """'algebraic loop: a.y -> b.u -> ...': the first cycle among feedthrough signals."""
    edges: dict[str, list[str]] = {}
    owner: dict[str, str] = {}
    for p in direct:
        for out, ins in deps[id(p)].items():
            owner[out] = p.name
            for i in ins:
                edges.setdefault(i, []).append(out)
    path: list[str] = []
    on_path: set[str] = set()
    seen: set[str] = set()

    def walk(signal: str) -> list[str] | None:
        path.append(signal)
        on_path.add(signal)
        for nxt in edges.get(signal, ()):
            if nxt in on_path:
                return path[path.index(nxt):] + [nxt]
            if nxt not in seen:
                found = walk(nxt)
                if found:
                    return found
        on_path.discard(path.pop())
        seen.add(signal)
        return None

    cycle = None
    for start in list(edges):
        if start not in seen:
            cycle = walk(start)
            if cycle:
                break
    if cycle:
        text = cycle[0] + "".join(f" -> [{owner[s]}] -> {s}" for s in cycle[1:])
    else:  # plants need each other's outputs, but no signal depends on itself
        text = ("plants " + ", ".join(p.name for p in direct) + " each need another's "
                "feedthrough output first")
    return (f"algebraic loop: {text}; break it with a block with no direct feedthrough "
            f"(a delay or a lag, e.g. steering-actuator with tau > 0) or remove a connection")
