"""A Co-Simulation FMU as a discrete block: a controller exported by another tool.

``FmuBlock`` satisfies ``testbench.core.blocks.DiscreteBlock``. At its call time t it sets
the FMU's inputs from the bus at t, calls ``doStep(t, period)`` and returns the FMU's
outputs after the step as the block's outputs, held from t on (zero-order hold, as the
built-in blocks; ``--latency`` delays them as it delays any controller's). ``reset`` resets
the FMU (FMI reset, parameters set again, initialization), so every run starts afresh.

Signals. The block reads every input variable and writes every output variable of the FMU
(Real / Float64 scalars), each under a bus signal: the variable's own name, or the signal
that ``ControllerFmuOptions.map`` (signal -> variable, ``--ctrl-map y=meas``) gives it. The
FMU's local variables are the block's diagnostic scalars (recorded under
``controllers/<name>/``, like the PID's ``integral``).

A failed step (status discard, error or fatal, or a request to terminate) is handled like
a controller that raises: the call is counted as an error and the outputs stay held. The
FMU is not called again in that run (FMI allows little after an error), so every later
call is counted too, with the first failure in its message; the next run's ``reset``
starts it afresh. The instance lives in an ``FmuPlant`` (``testbench.fmi.cs_plant``),
whose life cycle and step path it reuses.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from testbench.core.blocks import Diagnostics, SimulationEnded
from testbench.core.errors import ModelError, RunError, ScenarioError
from testbench.core.suggest import did_you_mean
from testbench.core.timebase import TimeBase
from testbench.fmi.cs_plant import FmuPlant
from testbench.fmi.description import REAL_TYPES, FmuFile, read_fmu
from testbench.fmi.options import FmuOptions


@dataclass(frozen=True)
class ControllerFmuOptions:
    """How to run a controller FMU: the scenario's ``[controller_fmu]`` table (``map``,
    ``period``, ``parameters``), or ``--ctrl-map``, ``--ctrl-period``, ``--ctrl-param``."""

    map: dict[str, str] = field(default_factory=dict)
    """Testbench signal -> FMU variable (input or output); identity for the others."""
    period: float | None = None
    """Call period (s), a multiple of the base step; None: the FMU's DefaultExperiment
    stepSize."""
    parameters: dict[str, float] = field(default_factory=dict)
    """FMU parameters by variable name, set before every initialization."""

    @property
    def given(self) -> bool:
        return bool(self.map or self.parameters) or self.period is not None

    def over(self, table: ControllerFmuOptions) -> ControllerFmuOptions:
        """These options (the command line's) over the scenario's ``table``."""
        return ControllerFmuOptions({**table.map, **self.map},
                                    table.period if self.period is None else self.period,
                                    {**table.parameters, **self.parameters})


def is_controller_fmu(name: str) -> bool:
    """Whether a controller name is the path of an FMU file."""
    return name.lower().endswith(".fmu")


def _scalars(info: FmuFile, causality: str) -> list[str]:
    return [v.name for v in info.description.modelVariables
            if v.causality == causality and v.type in REAL_TYPES
            and not getattr(v, "dimensions", None)]


def _check_distinct(label: str, signals: tuple[str, ...]) -> None:
    seen: set[str] = set()
    for signal in signals:
        if signal in seen:
            raise ScenarioError(f"{label}: two FMU variables would both be signal {signal!r}; "
                                f"map one of them to another name (--ctrl-map)")
        seen.add(signal)


def open_controller_fmu(path: str | Path, options: ControllerFmuOptions,
                        base_step: float) -> FmuBlock:
    """The block of a controller FMU, its period checked against the run's base step."""
    block = FmuBlock(path, options)
    try:
        TimeBase.from_seconds(base_step).ticks(block.period, f"{block.label}: period")
    except ScenarioError as error:
        block.close()
        raise ScenarioError(f"{error} (--ctrl-period S)") from None
    return block


class FmuBlock:
    """A discrete block that steps a Co-Simulation FMU once per call (see the module)."""

    def __init__(self, path: str | Path, options: ControllerFmuOptions = ControllerFmuOptions(),
                 name: str | None = None) -> None:
        self.path = Path(path)
        self.label = f"controller FMU {self.path}"
        info = read_fmu(self.path)
        if info.description.coSimulation is None:
            kinds = ("Model Exchange only" if info.description.modelExchange is not None
                     else "no interface")
            raise ModelError(f"{self.label}: no Co-Simulation interface ({kinds}); a "
                             f"controller FMU must be exported for Co-Simulation")
        self.name = name or self.path.stem
        self.period = self._period(info, options.period)
        variables = {"input": _scalars(info, "input"), "output": _scalars(info, "output")}
        signal_of = self._check_map(options.map, variables)
        self.inputs = tuple(signal_of.get(v, v) for v in variables["input"])
        self.outputs = tuple(signal_of.get(v, v) for v in variables["output"])
        _check_distinct(self.label, (*self.inputs, *self.outputs))
        if not self.outputs:
            raise ModelError(f"{self.label}: the FMU has no output variable (Real); a "
                             f"controller must write at least one signal")
        self._locals = tuple(v for v in _scalars(info, "local") if v not in options.map)
        self._fmu = FmuPlant.open(self.path, FmuOptions(
            parameters=dict(options.parameters), map=dict(options.map), inputs=self.inputs,
            outputs=(*self.outputs, *self._locals), period=self.period, name=self.name,
            label=self.label))
        self.info = self._fmu.info
        self._n_out = len(self.outputs)
        self._failure: str | None = None
        self.diagnostics: Diagnostics | None = None

    def _period(self, info: FmuFile, period: float | None) -> float:
        if period is None:
            experiment = info.description.defaultExperiment
            period = None if experiment is None else experiment.stepSize
            if period is None:
                raise ScenarioError(f"{self.label}: the FMU gives no step size "
                                    f"(DefaultExperiment stepSize): give the call period, "
                                    f"e.g. --ctrl-period 0.1")
        period = float(period)
        if not (period > 0 and math.isfinite(period)):
            raise ScenarioError(f"{self.label}: period = {period!r}: must be a positive time "
                                f"(--ctrl-period S)")
        return period

    def _check_map(self, mapping: Mapping[str, str], variables: dict[str, list[str]]
                   ) -> dict[str, str]:
        """Variable -> signal; every mapped variable is an input or output of the FMU, and
        no two signals name one variable."""
        known = [*variables["input"], *variables["output"]]
        signal_of: dict[str, str] = {}
        for signal, variable in mapping.items():
            if variable not in known:
                raise ScenarioError(
                    f"{self.label}: --ctrl-map {signal}={variable}: the FMU has no input or "
                    f"output {variable!r}{did_you_mean(variable, known)}; inputs: "
                    f"{', '.join(variables['input']) or 'none'}, outputs: "
                    f"{', '.join(variables['output']) or 'none'}")
            if variable in signal_of:
                raise ScenarioError(
                    f"{self.label}: --ctrl-map maps both {signal_of[variable]!r} and "
                    f"{signal!r} to FMU variable {variable!r}; map each variable once")
            signal_of[variable] = signal
        return signal_of

    def reset(self) -> None:
        self._fmu.reset()
        self._failure = None
        self.diagnostics = None

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        if self._failure is not None:
            raise RunError(f"not called since its step failed ({self._failure}); outputs held")
        fmu = self._fmu
        try:
            fmu.set_inputs(inputs)
            fmu.do_step(t, self.period)
            values = fmu.get_outputs()
        except (RunError, SimulationEnded) as error:  # an end request is no step either
            self._failure = str(error)
            raise
        self.diagnostics = Diagnostics(
            "ok", dict(zip(self._locals, values[self._n_out:].tolist())))
        return values[:self._n_out]

    def close(self) -> None:
        """Free the FMU instance now (it is also freed when the block is collected)."""
        self._fmu.close()

    def __repr__(self) -> str:
        return (f"FmuBlock({str(self.path)!r}, FMI {self.info.description.fmiVersion}, "
                f"period={self.period:g}, inputs={self.inputs}, outputs={self.outputs})")


__all__ = ["ControllerFmuOptions", "FmuBlock", "is_controller_fmu", "open_controller_fmu"]
