"""The one way to ask whether a plant runs an FMU, importable without loading fmpy.

A plant that runs an FMU (``FmuPlant``, ``FmuMePlant``: ``testbench.fmi.instance.FmuInstance``)
or wraps one (the steering actuator, ``models.actuator``, which passes its plant's on) has
an attribute ``info``: the ``FmuFile`` it runs (``testbench.fmi.description``), None for a
wrapper of a Python plant. The master's feedthrough and the run's summary ask
``fmu_info(plant)``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, runtime_checkable

if TYPE_CHECKING:  # only for the annotations: the description module loads fmpy
    from testbench.fmi.description import FmuFile


@runtime_checkable
class RunsFmu(Protocol):
    """A plant that runs an FMU, or wraps a plant that may (see the module's docstring)."""

    info: FmuFile | None


def fmu_info(plant: object) -> FmuFile | None:
    """The FMU a plant runs, None for a Python plant."""
    return plant.info if isinstance(plant, RunsFmu) else None
