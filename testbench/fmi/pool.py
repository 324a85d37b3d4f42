"""FMU plants kept open between runs of one process, to be reset instead of loaded again.

Loading and instantiating an FMU costs milliseconds; a reset costs microseconds, and sweeps
and studies run the same FMU many times in one process. ``PlantPool.open`` gives an idle
plant opened the same way before (same file, unchanged on disk, same options but the
parameters, which it sets; the run resets it), else a new one; ``release`` takes it back
after a run, or closes it when the run failed (its FMU may be in an error state). Plants
are never rewired (a system's connections are the master's wiring, not plant attributes),
so a plant comes back with the signals it was opened with.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from testbench.core.blocks import Plant
from testbench.core.errors import ScenarioError
from testbench.fmi.chooser import open_fmu_plant
from testbench.fmi.options import FmuOptions


@dataclass(frozen=True)
class PoolKey:
    """What a plant was opened with, but its parameters: the file (resolved, with its
    modification time and size) and every other option."""

    path: str
    stamp: tuple[int, int]
    options: tuple[Any, ...]
    """``FmuOptions.reuse_fields()`` (signals included)."""

    @classmethod
    def of(cls, path: Path, options: FmuOptions) -> PoolKey | None:
        """The key, or None for a file that cannot be looked at (it is not reused)."""
        try:
            stat = path.stat()
        except OSError:
            return None
        return cls(str(path.resolve()), (stat.st_mtime_ns, stat.st_size),
                   options.reuse_fields())


class PlantPool:
    """Idle FMU plants by ``PoolKey``, and the key of every plant lent out."""

    def __init__(self) -> None:
        self._idle: dict[PoolKey, list[Plant]] = {}
        self._lent: weakref.WeakKeyDictionary[Plant, PoolKey] = weakref.WeakKeyDictionary()

    def open(self, path: str | Path, options: FmuOptions) -> Plant:
        """An FMU plant for ``options`` (inputs and outputs given): an idle one with the new
        parameters, else ``open_fmu_plant``'s."""
        path = Path(path)
        key = PoolKey.of(path, options)
        idle = self._idle.get(key) if key is not None else None
        if idle:
            plant = idle.pop()
            try:
                plant.set_parameters(options.parameters)
            except ScenarioError:
                plant.close()
                raise
        else:
            plant = open_fmu_plant(path, options)
        if key is not None:
            self._lent[plant] = key
        return plant

    def release(self, plant: Plant, healthy: bool = True) -> None:
        """A run is done with ``plant``: keep it if it came from here and is ``healthy``;
        close it otherwise."""
        key = self._lent.pop(plant, None)
        if key is None or not healthy:
            plant.close()
            return
        self._idle.setdefault(key, []).append(plant)

    def idle_count(self) -> int:
        """Plants waiting for a run."""
        return sum(len(plants) for plants in self._idle.values())

    def clear(self) -> None:
        """Close every idle plant."""
        idle, self._idle = self._idle, {}
        for plants in idle.values():
            for plant in plants:
                plant.close()
