"""How to open an FMU as a plant, in one value: ``FmuOptions``.

``testbench.assembly.plants.load_plant``, the reuse pool (``testbench.fmi.pool``) and the
chooser (``testbench.fmi.chooser.open_fmu_plant``) pass it down instead of a dozen loose
arguments; the plants take it whole (``FmuPlant.open`` / ``FmuMePlant.open``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from testbench.fmi.me_settings import MeSolverSettings

INTERFACES = ("auto", "cs", "me")
FILE_INPUTS, FILE_OUTPUTS = ("delta",), ("x", "y", "theta")
"""The signals of an .fmu file when none are given: the kinematic bicycle's."""


@dataclass(frozen=True)
class FmuOptions:
    """A plant's signals, parameters and step, and the FMU interface and solver to run it."""

    parameters: Mapping[str, float] = field(default_factory=dict)
    """Set (by FMU variable name) before every initialization."""
    map: Mapping[str, str] = field(default_factory=dict)
    """Testbench signal -> FMU variable (identity for signals not named)."""
    inputs: tuple[str, ...] | None = None
    """Testbench input signals; None: the model's own (an .fmu file: ``FILE_INPUTS``)."""
    outputs: tuple[str, ...] | None = None
    """Testbench output signals; None: the model's own (an .fmu file: ``FILE_OUTPUTS``)."""
    period: float = 0.01
    name: str = "plant"
    label: str | None = None
    """How messages name the FMU; None: its path."""
    start_time: float = 0.0
    interface: str = "auto"
    """``"auto"`` (Co-Simulation when the FMU has it), ``"cs"`` or ``"me"``."""
    solver: str | None = None
    solver_step: float | None = None
    substeps: int | None = None
    rtol: float | None = None
    atol: float | None = None
    settings: MeSolverSettings | None = None
    """Model Exchange: all solver settings at once; ``solver`` .. ``atol`` override them."""

    def with_default_signals(self, inputs: tuple[str, ...],
                             outputs: tuple[str, ...]) -> FmuOptions:
        """These options with the signals not given set to ``inputs`` / ``outputs``."""
        return replace(self,
                       inputs=tuple(inputs if self.inputs is None else self.inputs),
                       outputs=tuple(outputs if self.outputs is None else self.outputs))

    def given_solver_options(self) -> list[str]:
        """Names of the Model Exchange solver options that are set."""
        return [k for k in ("solver", "solver_step", "substeps", "rtol", "atol", "settings")
                if getattr(self, k) is not None]

    def me_settings(self) -> MeSolverSettings:
        """The Model Exchange solver settings these options give (unchecked)."""
        return (self.settings or MeSolverSettings()).overridden(
            self.solver, self.solver_step, self.substeps, self.rtol, self.atol)

    def reuse_fields(self) -> tuple[Any, ...]:
        """Everything but the parameters, hashable: what an idle plant must have been opened
        with to serve these options (``testbench.fmi.pool``)."""
        return (tuple(sorted(self.map.items())), self.inputs, self.outputs, self.period,
                self.name, self.label, self.start_time, self.interface, self.solver,
                self.solver_step, self.substeps, self.rtol, self.atol, self.settings)


def plant_options(parameters: Mapping[str, float] | None, mapping: Mapping[str, str] | None,
                  inputs: Any, outputs: Any, period: float, name: str, start_time: float,
                  label: str | None, **solver: Any) -> FmuOptions:
    """FmuOptions from a plant constructor's loose arguments."""
    return FmuOptions(parameters=dict(parameters or {}), map=dict(mapping or {}),
                      inputs=tuple(inputs), outputs=tuple(outputs), period=period, name=name,
                      start_time=float(start_time), label=label, **solver)
