"""Bind the scenario's vehicle roles (``testbench.config.roles``) to the plant, before it runs.

Each role the scenario sets (``plant.v`` ...) goes to the plant as: the variable the map
names (``--map v=speed``: a parameter or a start value), else a parameter of the role's own
name, else, for the initial state, the start value of the variable its signal is mapped to
(``y0`` -> the start of ``pos_y``, when FMI lets it be set before initialization). A role
mapped to ``none`` is not applicable and not passed on. A set role the FMU cannot take is
refused with one line naming the roles, the FMU's candidates and the ``--map`` to write.
The binding also says, for the summary, which value each role got in the plant and where.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from models import BUILTIN_MODELS
from testbench.config.roles import INITIAL_STATE, NOT_APPLICABLE, VEHICLE_ROLES, split_map
from testbench.config.scenario import PlantSettings, Scenario
from testbench.core.errors import ScenarioError, TestbenchError
from testbench.fmi.description import FmuFile, own_signals, read_fmu, settable_start

GUESSES: dict[str, tuple[str, ...]] = {
    "v": ("speed", "velocity", "vx", "v_x", "u", "vel", "v0"),
    "l": ("wheelbase", "wheel_base", "wheelBase", "L", "length", "lwb"),
    "x0": ("x_init", "x_start", "x_0", "X0", "pos_x0", "x_initial"),
    "y0": ("y_init", "y_start", "y_0", "Y0", "pos_y0", "y_initial"),
    "theta0": ("theta_init", "yaw0", "yaw_init", "psi0", "heading0", "theta_0"),
}
"""Names other tools give a role, tried in order for the ``--map`` a refusal suggests."""


@dataclass(frozen=True)
class RoleValue:
    """What one role got in the plant."""

    value: float | None
    """The value (the scenario's, or the plant's own default); None: not applicable/unknown."""
    variable: str | None
    """The plant's parameter or variable that holds it."""
    how: str
    """'parameter', 'start value', either with ', default' when the scenario did not set
    it; 'not applicable', 'not taken by the model' or 'not set'."""


@dataclass(frozen=True)
class PlantBinding:
    """The plant's parameters and signal map after binding, and what each role got."""

    parameters: dict[str, float]
    """By the plant's own names (``speed``, ``pos_y``, ``integration_step`` ...)."""
    signal_map: dict[str, str]
    """Signal -> FMU variable (the map's role entries taken out)."""
    roles: dict[str, RoleValue] = field(default_factory=dict)


def bind_roles(scenario: Scenario) -> PlantBinding:
    """The scenario's ``[plant]`` bound to its model (a built-in name or an .fmu file)."""
    plant = scenario.plant
    signals, roles = split_map(plant.map)
    spec = BUILTIN_MODELS.get(plant.model)
    if spec is not None:
        return _bind_builtin(plant, signals, roles, spec, scenario.source)
    path = Path(plant.model)
    if path.suffix.lower() != ".fmu":
        return PlantBinding(dict(plant.parameters), signals)  # load_plant says what is wrong
    try:
        info = read_fmu(path)
    except TestbenchError:  # loading the plant reports it, as for any FMU
        return PlantBinding(dict(plant.parameters), signals)
    if own_signals(info) is not None and not signals and not roles:
        return PlantBinding(_free_running(plant.parameters, info), signals)
    return _bind_fmu(plant.parameters, signals, roles, info, scenario.source)


def _free_running(given: Mapping[str, float], info: FmuFile) -> dict[str, float]:
    """An FMU with no inputs is no vehicle the controllers steer: the scenario's vehicle
    roles go to it only where it has a parameter of that name."""
    names = {v.name for v in info.description.modelVariables if v.causality == "parameter"}
    return {k: v for k, v in given.items() if k in names or k not in VEHICLE_ROLES}


def _bind_builtin(plant: PlantSettings, signals: dict[str, str], roles: dict[str, str],
                  spec: Any, source: str) -> PlantBinding:
    """A built-in model takes the roles by their own names; a map renames or drops one (the
    model judges the new name)."""
    parameters = {k: v for k, v in plant.parameters.items() if k not in VEHICLE_ROLES}
    origin = {k: f"plant.{k}" for k in parameters}  # parameter -> the setting that set it
    report: dict[str, RoleValue] = {}
    for role in VEHICLE_ROLES:
        target = roles.get(role, role)
        value = plant.parameters.get(role)
        if target == NOT_APPLICABLE:
            report[role] = RoleValue(None, None, "not applicable")
            continue
        if target != role and target not in spec.parameters:
            raise ScenarioError(f"{source}: {spec.name}: role {role!r} ({VEHICLE_ROLES[role]}) "
                                f"is mapped to {target!r}, which is not a parameter of the "
                                f"model; its parameters: {', '.join(spec.parameters)}; write "
                                f"--map {role}=<parameter> or --map {role}=none")
        if value is not None:
            if target in parameters:
                raise ScenarioError(f"{source}: {spec.name}: {origin[target]} and plant.{role} "
                                    f"both set parameter {target!r}; set it once")
            parameters[target], origin[target] = value, f"plant.{role}"
        if role in spec.ignored_parameters and target == role:
            report[role] = RoleValue(None, None, f"not taken by {spec.name}")
        elif value is not None:
            report[role] = RoleValue(value, target, "parameter")
        elif target in spec.parameters:
            report[role] = RoleValue(float(spec.parameters[target]), target, "parameter, default")
        else:
            report[role] = RoleValue(None, None, "not set")
    return PlantBinding(parameters, signals, report)


def _bind_fmu(given: Mapping[str, float], signals: dict[str, str], roles: dict[str, str],
              info: FmuFile, source: str) -> PlantBinding:
    by_name = {v.name: v for v in info.description.modelVariables}
    parameters = {k: v for k, v in given.items() if k not in VEHICLE_ROLES}
    report: dict[str, RoleValue] = {}
    missing: list[str] = []
    holder: dict[str, str] = {}  # FMU variable -> the role that set it
    for role in VEHICLE_ROLES:
        target = roles.get(role)
        if target == NOT_APPLICABLE:
            report[role] = RoleValue(None, None, "not applicable")
            continue
        variable = (_mapped(role, target, by_name, info, source) if target is not None
                    else _default_variable(role, signals, by_name))
        value = given.get(role)
        if variable is None:
            if value is not None:
                missing.append(role)
            else:
                report[role] = RoleValue(None, None, "not set")
            continue
        how = "parameter" if by_name[variable].causality == "parameter" else "start value"
        if value is None:
            report[role] = RoleValue(_start(by_name[variable]), variable, f"{how}, default")
            continue
        if variable in parameters or variable in holder:
            other = f"plant.{holder[variable]}" if variable in holder else f"plant.{variable}"
            raise ScenarioError(f"{source}: {info.path}: plant.{role} and {other} both set FMU "
                                f"variable {variable!r}; set it once")
        holder[variable] = role
        parameters[variable] = value
        report[role] = RoleValue(value, variable, how)
    if missing:
        raise ScenarioError(_refusal(missing, by_name, info, source))
    return PlantBinding(parameters, signals, report)


def _mapped(role: str, target: str, by_name: dict[str, Any], info: FmuFile,
            source: str) -> str:
    """The variable ``--map role=target`` names, checked to take a value before the run."""
    variable = by_name.get(target)
    if variable is not None and settable_start(variable):
        return target
    initial = f", initial {variable.initial!r}" if variable is not None and variable.initial else ""
    what = ("does not exist" if variable is None else
            f"cannot be set before the run (causality {variable.causality!r}{initial})")
    raise ScenarioError(f"{source}: {info.path}: role {role!r} ({VEHICLE_ROLES[role]}) is "
                        f"mapped to FMU variable {target!r}, which {what}; "
                        f"{_candidates(by_name)}; write --map {role}={_guess(role, by_name)} "
                        f"or --map {role}=none if it does not apply")


def _default_variable(role: str, signals: Mapping[str, str],
                      by_name: dict[str, Any]) -> str | None:
    """A parameter of the role's name; for the initial state, else the start value of the
    variable the state's signal is mapped to; else None."""
    variable = by_name.get(role)
    if variable is not None and settable_start(variable):
        return role
    signal = INITIAL_STATE.get(role)
    if signal is None:
        return None
    name = signals.get(signal, signal)
    variable = by_name.get(name)
    if variable is not None and variable.causality != "parameter" and settable_start(variable):
        return name
    return None


def _start(variable: Any) -> float | None:
    try:
        value = float(variable.start)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _settable(by_name: dict[str, Any]) -> tuple[list[str], list[str]]:
    """Names of the FMU's Real parameters and of its settable start values."""
    real = [v for v in by_name.values() if v.type in ("Real", "Float64")]
    parameters = [v.name for v in real if v.causality == "parameter"]
    starts = [v.name for v in real if v.causality != "parameter" and settable_start(v)]
    return parameters, starts


def _candidates(by_name: dict[str, Any]) -> str:
    parameters, starts = _settable(by_name)
    return (f"its parameters: {', '.join(parameters) or 'none'}; start values it lets be set: "
            f"{', '.join(starts) or 'none'}")


def _guess(role: str, by_name: dict[str, Any]) -> str:
    """The candidate a role most likely is, else ``<variable>``."""
    parameters, starts = _settable(by_name)
    pool = parameters + starts
    lowered = {name.lower(): name for name in pool}
    for name in GUESSES[role]:
        if name.lower() in lowered:
            return lowered[name.lower()]
    return "<variable>"


def _refusal(missing: list[str], by_name: dict[str, Any], info: FmuFile, source: str) -> str:
    roles = ", ".join(f"{r} ({VEHICLE_ROLES[r]})" for r in missing)
    maps = " ".join(f"--map {r}={_guess(r, by_name)}" for r in missing)
    state = [r for r in missing if r in INITIAL_STATE]
    where = (f" (nor a start value of the variable of signal "
             f"{', '.join(INITIAL_STATE[r] for r in state)} that may be set)" if state else "")
    return (f"{source}: {info.path}: the scenario sets plant role{'s' if len(missing) > 1 else ''}"
            f" {roles}, but the FMU has no parameter of that name{where}; "
            f"{_candidates(by_name)}; write {maps} ([plant.map] in a scenario), or "
            f"--map ROLE=none for a role the FMU does not have")


def controller_roles(controller: str, scenario: Scenario) -> dict[str, tuple[float, str]]:
    """The roles the controller's own model uses, with the setting each comes from: an MPC's
    ``mpc.v`` and ``mpc.l``; the PID's overtake reference switches lanes at Greibe's x_s of
    the speed ``plant.v``. Other controllers have no model of the car."""
    if controller.startswith("mpc"):
        mpc = scenario.mpc_settings
        return {"v": (float(mpc.v), "mpc.v"), "l": (float(mpc.l), "mpc.l")}
    if controller == "pid" and scenario.lead.enabled:
        return {"v": (float(scenario.ego_speed), "plant.v: the PID reference's x_s")}
    return {}


def role_summary(binding: PlantBinding, controller: Mapping[str, tuple[float, str]]
                 ) -> dict[str, dict[str, Any]]:
    """Per role: the plant's value, variable and how it got there, and the controller's value
    and setting (None where it has none): the summary's ``roles``."""
    rows: dict[str, dict[str, Any]] = {}
    for role, got in binding.roles.items():
        value, setting = controller.get(role, (None, None))
        rows[role] = {"plant": got.value, "plant_variable": got.variable, "plant_how": got.how,
                      "controller": value, "controller_setting": setting}
    return rows
