"""The optimisers a falsification can name: nevergrad's registry, and one of our own.

``RandomCobyla`` (the default) samples the box at random for its first runs and then
starts Cobyla, a local method, from the least robust of them. A falsification problem is
often flat far from a violation (the requirement holds by a margin that barely moves) and
sloped near one; the random runs find a slope, from a start the seed chooses (Cobyla alone
always starts at the box's centre), and Cobyla descends it in few runs. The figures that
chose it are in ``benchmarks/README.md``, *Falsification*.
"""

from __future__ import annotations

from typing import Any

RANDOM_RUNS = {"RandomCobyla": 10}
"""Our optimisers, by name: the random runs before Cobyla takes over."""


def optimizer_registry() -> Any:
    """nevergrad's registry of optimisers, with ours registered in it (once)."""
    import nevergrad as ng
    from nevergrad.optimization import registry

    for name, runs in RANDOM_RUNS.items():
        if name not in registry:
            ng.families.Chaining([ng.optimizers.RandomSearch, ng.optimizers.Cobyla],
                                 [runs]).set_name(name, register=True)
    return registry
