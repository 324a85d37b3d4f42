"""Which plant runs an FMU: Co-Simulation (``FmuPlant``) or Model Exchange (``FmuMePlant``).

``interface="auto"`` takes Co-Simulation when the FMU has it (the FMU integrates itself, as
its author tuned it) and Model Exchange when that is all it has; ``"cs"`` and ``"me"`` force
one.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any

from testbench.core.blocks import Plant
from testbench.core.errors import ModelError, ScenarioError
from testbench.core.suggest import did_you_mean
from testbench.fmi.cs_plant import FmuPlant
from testbench.fmi.description import FmuFile, read_fmu
from testbench.fmi.options import FILE_INPUTS, FILE_OUTPUTS, INTERFACES, FmuOptions

_OFFERED = {"cs": "Co-Simulation", "me": "Model Exchange"}


def _chosen_interface(info: FmuFile, interface: str) -> str:
    """``"cs"`` or ``"me"`` for ``interface`` and what the FMU offers, or a ModelError."""
    md = info.description
    have = [k for k, part in (("cs", md.coSimulation), ("me", md.modelExchange))
            if part is not None]
    if interface == "auto":
        if not have:
            raise ModelError(f"{info.path}: neither a Co-Simulation nor a Model Exchange "
                             f"interface; export the model as an FMI 2.0/3.0 CS or ME FMU")
        return have[0]
    if interface not in have:
        other = (f"it offers only {_OFFERED[have[0]]}: use interface {have[0]!r} or 'auto'"
                 if have else "it has neither interface")
        raise ModelError(f"{info.path}: no {_OFFERED[interface]} interface ({other})")
    return interface


def open_fmu_plant(path: str | Path, options: FmuOptions | None = None,
                   **fields: Any) -> Plant:
    """The Plant for an FMU file through the interface ``options`` ask for.

    ``fields`` replace fields of ``options`` (``open_fmu_plant(path, interface="me")``);
    inputs and outputs not given are ``delta`` -> ``x, y, theta``. The solver settings are
    for Model Exchange; giving one while Co-Simulation is used is a ScenarioError rather
    than silently ignored.
    """
    options = replace(options or FmuOptions(), **fields).with_default_signals(FILE_INPUTS,
                                                                              FILE_OUTPUTS)
    where = options.label or str(path)
    interface = options.interface
    if interface not in INTERFACES:
        raise ScenarioError(f"{where}: interface {interface!r} is not known"
                            f"{did_you_mean(str(interface), INTERFACES)}; use 'auto', 'cs' "
                            f"(Co-Simulation) or 'me' (Model Exchange)")
    if _chosen_interface(read_fmu(path), interface) == "me":
        from testbench.fmi.me_plant import FmuMePlant  # its integrators: Model Exchange only

        return FmuMePlant.open(path, options)
    given = options.given_solver_options()
    if given:
        raise ScenarioError(f"{where}: {', '.join(given)} set the Model Exchange solver, "
                            f"but interface {interface!r} runs the FMU's Co-Simulation "
                            f"interface (it integrates itself): set interface = 'me' to "
                            f"integrate it here, or drop the solver settings")
    return FmuPlant.open(path, options)
