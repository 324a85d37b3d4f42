"""The vehicle's roles: what a scenario says about the ego car, independent of any plant's names.

A scenario describes the car by roles: its speed ``v``, wheelbase ``l`` and initial state
``x0``, ``y0``, ``theta0`` (keys of ``[plant]``), and the signals ``x``, ``y``, ``theta``
(outputs) and ``delta`` (the wheel-angle input). ``[plant.map]`` (``--map``, the
``mapping`` of ``testbench.run``) says where a plant holds each role: a signal -> an FMU
variable, a role -> a parameter or a start value, or ``none`` for a role the plant does
not have (a point mass has no wheelbase). ``testbench.assembly.plant_roles`` binds them to
a plant; here are the names and the checks of the map itself, which need no plant.
"""

from __future__ import annotations

from collections.abc import Mapping

from testbench.core.errors import ScenarioError

VEHICLE_ROLES: dict[str, str] = {
    "v": "speed",
    "l": "wheelbase",
    "x0": "initial x",
    "y0": "initial y",
    "theta0": "initial heading",
}
"""The roles of ``[plant]`` that describe the car, and what each is."""

SIGNAL_ROLES: tuple[str, ...] = ("x", "y", "theta", "delta")
"""The ego plant's signals on the bus: outputs x, y, theta; input delta."""

INITIAL_STATE: dict[str, str] = {"x0": "x", "y0": "y", "theta0": "theta"}
"""Initial-state role -> the signal whose start it is (by default the start value of the
variable that signal is mapped to)."""

NOT_APPLICABLE = "none"
"""The map value that declares a role not applicable to the plant (``--map l=none``)."""


def split_map(mapping: Mapping[str, str]) -> tuple[dict[str, str], dict[str, str]]:
    """``(signals, roles)``: the map's signal entries (and any other name, which the plant
    judges) and its vehicle-role entries."""
    signals = {k: v for k, v in mapping.items() if k not in VEHICLE_ROLES}
    roles = {k: v for k, v in mapping.items() if k in VEHICLE_ROLES}
    return signals, roles


def check_map(mapping: Mapping[str, str], where: str) -> None:
    """Refuse a map that gives one FMU variable two meanings: two signals mapped to one
    variable, two roles to one variable, a signal declared not applicable, or a role mapped to
    the variable of another signal than its own (``x0`` may name the variable of ``x``)."""
    signals, roles = split_map(mapping)
    for signal, variable in signals.items():
        if variable == NOT_APPLICABLE and signal in SIGNAL_ROLES:
            raise ScenarioError(f"{where}: plant.map.{signal} = \"none\": signal {signal!r} "
                                f"is needed by the run; map it to the FMU's variable "
                                f"(--map {signal}=<variable>)")
    _one_per_variable(signals, "signals", where)
    _one_per_variable({k: v for k, v in roles.items() if v != NOT_APPLICABLE}, "roles", where)
    by_variable = {variable: signal for signal, variable in signals.items()}
    for role, variable in roles.items():
        signal = by_variable.get(variable)
        if signal is not None and INITIAL_STATE.get(role) != signal:
            raise ScenarioError(
                f"{where}: plant.map: role {role!r} ({VEHICLE_ROLES[role]}) and signal "
                f"{signal!r} are both mapped to FMU variable {variable!r}; map {role!r} to "
                f"a parameter or start value of its own (--map {role}=<variable>)")


def _one_per_variable(entries: Mapping[str, str], kind: str, where: str) -> None:
    seen: dict[str, str] = {}
    for name, variable in entries.items():
        other = seen.setdefault(variable, name)
        if other != name:
            raise ScenarioError(
                f"{where}: plant.map: {kind} {other!r} and {name!r} are both mapped to FMU "
                f"variable {variable!r}; map each to a variable of its own "
                f"(--map {other}=<variable> --map {name}=<variable>)")
