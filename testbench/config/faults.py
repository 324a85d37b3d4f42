"""Faults injected on purpose: the ``[[faults]]`` list of a scenario.

Sensor and actuator faults are manipulators: the scheduler hands them one signal's value
per tick, on a copy of the bus (what the controllers see, or what the plant gets), and
records the changed value beside the true one. Random faults draw from their own seeded
generator, reset at the start of every run: the same seed gives the same run.

The lead car's manoeuvres (braking, changing lane) are written as ``[[faults]]`` too, but
they are not manipulators: the lead car is a prescribed trajectory, so the parsed scenario
holds them in its lead settings (``LeadManoeuvres``, ``scenario.lead.manoeuvres``) and they
become part of the lead car's model (``models.lead_vehicle``).

The scenario loads this module only when its list has an entry (its dataclasses cost ~4 ms
of a run's start), and so does the runner; the lead car's two kinds, and what the lead
settings hold of them, are ``testbench.config.lead``, which every scenario needs.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import Any

import numpy as np

from testbench.config.lead import (  # noqa: F401 - lead_manoeuvres importable from here
    LeadBrakeFault, LeadLaneChangeFault, lead_manoeuvres)
from testbench.core.errors import ScenarioError
from testbench.core.tables import fill_dataclass


@dataclass
class FaultWindow:
    """When a fault acts: from ``start`` until ``end`` (s; None: to the end of the run)."""

    start: float = 0.0
    end: float | None = None

    def active(self, t: float) -> bool:
        return t >= self.start and (self.end is None or t < self.end)


@dataclass
class NoiseFault(FaultWindow):
    """Gaussian noise of standard deviation ``std`` on a measured signal."""

    signal: str = "y"
    std: float = 0.1
    seed: int = 0


@dataclass
class BiasFault(FaultWindow):
    """A constant offset ``value`` on a measured signal."""

    signal: str = "y"
    value: float = 0.5


@dataclass
class DropoutFault(FaultWindow):
    """Measurements lost with ``probability`` per tick; the last delivered value is seen."""

    signal: str = "y"
    probability: float = 1.0
    seed: int = 0


@dataclass
class DelayFault(FaultWindow):
    """A measurement that arrives ``delay`` seconds late (whole base steps)."""

    signal: str = "y"
    delay: float = 0.1


@dataclass
class SaturationFault(FaultWindow):
    """The actuator cannot go beyond [min, max]."""

    signal: str = "delta"
    min: float = -0.1
    max: float = 0.1


@dataclass
class StuckFault(FaultWindow):
    """The actuator sticks at ``value`` (None: at the value it had when the fault began)."""

    signal: str = "delta"
    value: float | None = None


FAULT_KINDS: dict[str, type] = {
    "noise": NoiseFault,
    "bias": BiasFault,
    "dropout": DropoutFault,
    "delay": DelayFault,
    "saturation": SaturationFault,
    "stuck": StuckFault,
    "lead-brake": LeadBrakeFault,
    "lead-lane-change": LeadLaneChangeFault,
}


def parse_faults(raw: Any, source: str) -> list[Any]:
    """The ``[[faults]]`` tables as fault settings; each error names the entry and field."""

    if not isinstance(raw, list) or not all(isinstance(item, dict) for item in raw):
        raise ScenarioError(f"{source}: 'faults' must be a list of tables ([[faults]])")
    faults = []
    for i, item in enumerate(raw):
        where = f"faults[{i}]"
        table = dict(item)
        kind = table.pop("kind", None)
        if kind not in FAULT_KINDS:
            raise ScenarioError(
                f"{source}: {where}.kind = {kind!r}: use one of {', '.join(FAULT_KINDS)}"
            )
        fault = fill_dataclass(FAULT_KINDS[kind], table, source, f"{where}.")
        _check(fault, f"{source}: {where} ({kind})")
        faults.append(fault)
    if sum(isinstance(f, LeadBrakeFault) for f in faults) > 1 or \
            sum(isinstance(f, LeadLaneChangeFault) for f in faults) > 1:
        raise ScenarioError(f"{source}: faults: at most one lead-brake and one lead-lane-change")
    return faults


def _check(fault: Any, where: str) -> None:
    problem = None
    if isinstance(fault, FaultWindow) and (
            fault.start < 0 or (fault.end is not None and fault.end <= fault.start)):
        problem = f"need 0 <= start < end (got start = {fault.start}, end = {fault.end})"
    elif isinstance(fault, NoiseFault) and not fault.std >= 0:
        problem = f"std = {fault.std}: must be >= 0"
    elif isinstance(fault, DropoutFault) and not 0 <= fault.probability <= 1:
        problem = f"probability = {fault.probability}: must be in [0, 1]"
    elif isinstance(fault, DelayFault) and not fault.delay >= 0:
        problem = f"delay = {fault.delay}: must be >= 0 s"
    elif isinstance(fault, SaturationFault) and not fault.min <= fault.max:
        problem = f"min = {fault.min} is above max = {fault.max}: swap them"
    elif isinstance(fault, LeadBrakeFault) and not (
            fault.decel > 0 and fault.min_speed >= 0 and fault.at >= 0):
        problem = "need decel > 0, min_speed >= 0 and at >= 0"
    elif isinstance(fault, LeadLaneChangeFault) and not (fault.duration > 0 and fault.at >= 0):
        problem = "need duration > 0 and at >= 0"
    if problem:
        raise ScenarioError(f"{where}: {problem}")


class _Windowed:
    """Shared plumbing: a name, a stage, one signal, and the time window."""

    stage = "measure"

    def __init__(self, settings: FaultWindow, name: str) -> None:
        self.settings = settings
        self.name = name
        self.signal = settings.signal

    def reset(self) -> None:
        pass

    def apply(self, tick: int, t: float, value: float) -> float:
        return self._apply(tick, value) if self.settings.active(t) else value

    def _apply(self, tick: int, value: float) -> float:
        raise NotImplementedError


class SensorNoise(_Windowed):
    def reset(self) -> None:
        self._rng = np.random.default_rng(self.settings.seed)

    def _apply(self, tick: int, value: float) -> float:
        return value + self.settings.std * float(self._rng.standard_normal())


class SensorBias(_Windowed):
    def _apply(self, tick: int, value: float) -> float:
        return value + self.settings.value


class SensorDropout(_Windowed):
    def reset(self) -> None:
        self._rng = np.random.default_rng(self.settings.seed)
        self._last: float | None = None

    def apply(self, tick: int, t: float, value: float) -> float:
        dropped = self.settings.active(t) and self._rng.random() < self.settings.probability
        if dropped and self._last is not None:
            return self._last
        self._last = value
        return value


class SensorDelay(_Windowed):
    def __init__(self, settings: DelayFault, name: str, base_step: float) -> None:
        super().__init__(settings, name)
        self._ticks = math.ceil(round(settings.delay / base_step, 9))

    def reset(self) -> None:
        self._history: deque[float] = deque(maxlen=self._ticks + 1)

    def apply(self, tick: int, t: float, value: float) -> float:
        self._history.append(value)
        return self._history[0] if self.settings.active(t) else value


class ActuatorSaturation(_Windowed):
    stage = "actuate"

    def _apply(self, tick: int, value: float) -> float:
        return min(max(value, self.settings.min), self.settings.max)


class StuckActuator(_Windowed):
    stage = "actuate"

    def reset(self) -> None:
        self._stuck = self.settings.value

    def _apply(self, tick: int, value: float) -> float:
        if self._stuck is None:
            self._stuck = value
        return self._stuck


def make_manipulators(faults: list[Any], base_step: float) -> list[Any]:
    """The manipulators for the sensor and actuator faults (lead manoeuvres are not)."""
    classes = {NoiseFault: SensorNoise, BiasFault: SensorBias, DropoutFault: SensorDropout,
               SaturationFault: ActuatorSaturation, StuckFault: StuckActuator}
    result = []
    for i, fault in enumerate(faults):
        name = f"faults[{i}]"
        if isinstance(fault, DelayFault):
            result.append(SensorDelay(fault, name, base_step))
        elif type(fault) in classes:
            result.append(classes[type(fault)](fault, name))
    return result
