"""The ``[system]`` table of a scenario: components, connections and their form.

What the table says is read here into a ``SystemSpec``; names are resolved, and the
components built and connected, by ``testbench.assembly.system.build_system``. The format
is described there (and in the README, *Several FMUs*); ``testbench.config.ssp`` reads the
same from an SSP file.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from testbench.core.errors import ScenarioError
from testbench.core.suggest import did_you_mean

RESERVED = ("plant", "controller")
COMPONENT_KEYS = ("name", "model", "period", "parameters", "fmi_version", "implementation",
                  "signals")
CONNECTION_KEYS = ("from", "to")
LEAD_MODELS = ("lead-vehicle-fmu", "lead-vehicle")
"""Models whose x0, y0 and v default to the scenario's [lead] table (see lead_defaults)."""


@dataclass
class Component:
    """One model instance of a system."""

    name: str
    model: str
    """A built-in model name or the path of an .fmu file."""
    period: float | None = None
    """Communication step (s); None: the ego plant's period."""
    parameters: dict[str, float] = field(default_factory=dict)
    fmi_version: int | None = None
    """FMI version of a built-in model's FMU; None: the scenario's plant.fmi_version."""
    implementation: str = "fmu"
    """'fmu' or 'python' (a built-in model's twin)."""
    signals: dict[str, str] = field(default_factory=dict)
    """Output variable -> bus signal, where the default name is not wanted."""


@dataclass
class Connection:
    """``source`` ("writer.output") feeds ``target`` ("component.input" or "plant.input")."""

    source: str
    target: str

    def __str__(self) -> str:
        return f"{self.source} -> {self.target}"


@dataclass
class SystemSpec:
    """Components and connections, checked for form (names are resolved by build_system)."""

    components: list[Component] = field(default_factory=list)
    connections: list[Connection] = field(default_factory=list)
    source: str = "<system>"
    """The file it came from, for error messages."""


def lead_defaults(scenario: Any) -> dict[str, float]:
    """x0, y0 and v of a lead-car component from the scenario's [lead] table (x0 =
    plant.x0 + lead.gap), for the parameters a component does not set itself."""
    lead = scenario.lead
    return {"x0": scenario.plant_parameter("x0", 0.0) + lead.gap, "y0": lead.y, "v": lead.v}


# --- reading ---------------------------------------------------------------------------------

def parse_system(raw: Mapping[str, Any] | None, source: str = "<system>") -> SystemSpec | None:
    """The ``[system]`` table of a scenario as a SystemSpec (None when there is none).

    Errors are one line naming ``source``, the component (or connection) and the key.
    """
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise ScenarioError(f"{source}: 'system' must be a table ([system]), not a value")
    for key in raw:
        if key not in ("components", "connections"):
            raise _unknown_key(key, ("components", "connections"), f"{source}: system")
    spec = SystemSpec(source=source)
    raw_components = raw.get("components", [])
    if not isinstance(raw_components, list):
        raise ScenarioError(f"{source}: system.components must be a list ([[system.components]])")
    names: set[str] = set()
    for i, item in enumerate(raw_components):
        component = _component(item, f"{source}: system.components[{i}]", source, names)
        names.add(component.name)
        spec.components.append(component)
    raw_connections = raw.get("connections", [])
    if not isinstance(raw_connections, list):
        raise ScenarioError(f"{source}: system.connections must be a list "
                            f"([[system.connections]])")
    for i, item in enumerate(raw_connections):
        spec.connections.append(_connection(item, f"{source}: system.connections[{i}]"))
    return spec


def _component(item: Any, where: str, source: str, taken: set[str]) -> Component:
    """One [[system.components]] entry; ``taken``: the names of the entries before it."""
    if not isinstance(item, Mapping):
        raise ScenarioError(f"{where}: must be a table with name and model")
    name = item.get("name")
    if not isinstance(name, str) or not name or "." in name:
        raise ScenarioError(f"{where}: name = {name!r}: give a name without dots, "
                            f"e.g. name = \"actuator\"")
    where = f"{source}: component '{name}'"
    for key in item:
        if key not in COMPONENT_KEYS:
            raise _unknown_key(key, COMPONENT_KEYS, where)
    if name in taken:
        raise ScenarioError(f"{where}: a second component with this name; names must be "
                            f"unique")
    if name in RESERVED:
        raise ScenarioError(f"{where}: the name is reserved ({', '.join(RESERVED)}); "
                            f"choose another")
    model = item.get("model")
    if not isinstance(model, str) or not model:
        raise ScenarioError(f"{where}: model = {model!r}: give a built-in model name or "
                            f"the path of an .fmu file")
    period, parameters = _period(item, where), _parameters(item, where)
    version = item.get("fmi_version")
    if version is not None and (isinstance(version, bool) or version not in (2, 3)):
        raise ScenarioError(f"{where}: fmi_version = {version!r}: use 2 or 3")
    implementation = item.get("implementation", "fmu")
    if implementation not in ("fmu", "python"):
        raise ScenarioError(f"{where}: implementation = {implementation!r}: use 'fmu' or "
                            f"'python'")
    return Component(name, model, period, parameters, version, implementation,
                     _signals(item, where))


def _period(item: Mapping[str, Any], where: str) -> float | None:
    period = item.get("period")
    if period is not None:
        period = _number(period, f"{where}: period")
        if not (period > 0 and math.isfinite(period)):
            raise ScenarioError(f"{where}: period = {period!r}: must be a positive time")
    return period


def _parameters(item: Mapping[str, Any], where: str) -> dict[str, float]:
    parameters = item.get("parameters", {})
    if not isinstance(parameters, Mapping):
        raise ScenarioError(f"{where}: parameters must be a table, e.g. {{tau = 0.1}}")
    return {str(k): _number(v, f"{where}: parameters.{k}") for k, v in parameters.items()}


def _signals(item: Mapping[str, Any], where: str) -> dict[str, str]:
    signals = item.get("signals", {})
    if not isinstance(signals, Mapping) or not all(
            isinstance(v, str) and v for v in signals.values()):
        raise ScenarioError(f"{where}: signals must be a table of output variable = "
                            f"\"bus signal\", e.g. {{y = \"delta_actual\"}}")
    return {str(k): v for k, v in signals.items()}


def _connection(item: Any, where: str) -> Connection:
    """One [[system.connections]] entry."""
    if not isinstance(item, Mapping):
        raise ScenarioError(f"{where}: must be a table with from and to")
    for key in item:
        if key not in CONNECTION_KEYS:
            raise _unknown_key(key, CONNECTION_KEYS, where)
    ends = []
    for key in CONNECTION_KEYS:
        text = item.get(key)
        if not isinstance(text, str) or text.count(".") < 1 or text.startswith(".") \
                or text.endswith("."):
            raise ScenarioError(f"{where}: {key} = {text!r}: write it as "
                                f"\"<component>.<variable>\", e.g. \"actuator.u\"")
        ends.append(text)
    return Connection(*ends)


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where} = {value!r}: expected a number")
    return float(value)


def _unknown_key(key: str, known: Sequence[str], where: str) -> ScenarioError:
    return ScenarioError(f"{where}: unknown key {key!r}{did_you_mean(key, known)}; "
                         f"keys: {', '.join(known)}")


__all__ = ["COMPONENT_KEYS", "CONNECTION_KEYS", "Component", "Connection", "LEAD_MODELS",
           "RESERVED", "SystemSpec", "lead_defaults", "parse_system"]
