"""Scenarios: TOML files that say everything a run needs, checked before the run starts.

A scenario is read from a built-in name (``testbench/scenarios/NAME.toml``) or a file; then
``--set key=value`` overrides are applied to the parsed tables, and only then is the whole
checked and turned into dataclasses. Unknown keys and wrong types are errors that name the
file and the field, with the nearest valid name as a suggestion. A program hands typed
values in with ``values`` (no round trip through ``--set`` text).

What one table leaves out and another table says (the MPC model's speed and wheelbase, the
car's outline) is resolved in one place, ``resolve_defaults``, from the study's vehicle of
``testbench.core.vehicle``.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
import sys
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controllers.open_loop import OpenLoopSettings
from controllers.pid import PidSettings
from testbench.core.errors import ScenarioError
from testbench.config.lead import LeadManoeuvres, lead_manoeuvres
from testbench.config.roles import VEHICLE_ROLES, check_map
from testbench.config.system import parse_system
from testbench.core.latency import Latency
from testbench.core.tables import (apply_override, as_float, check_table, fill_dataclass,
                                   read_toml, set_value)
from testbench.core.timebase import TimeBase
from testbench.core.vehicle import STUDY_SPEED, STUDY_VEHICLE, VehicleGeometry
from testbench.requirements.requirement import Requirement, parse_requirements

if typing.TYPE_CHECKING:
    from controllers.mpc.settings import MpcSettings

SCENARIO_DIR = Path(__file__).resolve().parent.parent / "scenarios"


@dataclass
class RoadSettings:
    """The straight road of the study: lanes side by side, right lane first (y = 0 up)."""

    lane_width: float = 5.0
    """Width of each lane (m)."""
    lanes: int = 2
    """Number of lanes."""
    friction: float = 0.8
    """Tyre-road friction factor f of Greibe's safety distance (0.8 dry, 0.1 ice)."""

    def lane_centre(self, lane: int) -> float:
        return (lane + 0.5) * self.lane_width


@dataclass
class PlantSettings:
    """Which plant to run and how; every other key of ``[plant]`` is a model parameter."""

    model: str = "kinematic-bicycle"
    """A built-in model name or the path of an .fmu file."""
    implementation: str = "fmu"
    """'fmu' (build and load the FMU) or 'python' (the pure-Python twin, built-in models)."""
    fmi_version: int = 3
    """FMI version of the built-in FMU to build: 2 or 3."""
    period: float = 0.01
    """Communication step of the plant (s)."""
    map: dict[str, str] = field(default_factory=dict)
    """Signal or vehicle role -> FMU variable, for FMUs whose names differ (delta = "steer",
    v = "speed", l = "none" for a role the plant does not have; ``testbench.config.roles``)."""
    parameters: dict[str, float] = field(default_factory=dict)
    """The vehicle's roles (v, l, x0, y0, theta0) and any other model parameter or start
    value by the model's name, checked against the model."""
    interface: str = "auto"
    """FMU interface: 'auto' (Co-Simulation when the FMU has it), 'cs' or 'me'."""
    solver: str | None = None
    """Model Exchange integrator of the master: 'rk4' (default) or 'cvode'."""
    solver_step: float | None = None
    """RK4 substep for Model Exchange (s; default 1 ms)."""
    rtol: float | None = None
    """CVODE relative tolerance for Model Exchange (default 1e-8)."""
    actuator: dict[str, Any] | None = None
    """``[plant.actuator]``: a steering actuator before the plant (tau, rate_max, dead_time)."""


@dataclass
class LeadSettings:
    """The lead vehicle: constant speed, constant lane."""

    enabled: bool = False
    """Whether there is a lead car."""
    gap: float = 50.0
    """Initial distance ahead of the ego car (m, centre to centre)."""
    y: float = 2.5
    """Lateral position (m): the right lane centre."""
    v: float = 20.0
    """Speed (m/s)."""
    manoeuvres: LeadManoeuvres = field(default_factory=LeadManoeuvres)
    """Braking and lane change, from the ``[[faults]]`` list (kinds lead-brake and
    lead-lane-change; not a key of ``[lead]``)."""


@dataclass
class ReferenceSettings:
    """The lanes a controller aims for."""

    y: float = 2.5
    """The lane the controller tracks (MPC cost, PID target): right lane 2.5, left 7.5."""
    passing_y: float = 7.5
    """The lane used to pass the lead car (the overtake reference switches to it)."""


@dataclass
class Scenario:
    """A whole run, checked.

    ``load_scenario`` and ``scenario_from_dict`` build it with its resolved fields
    (``ego_speed``, ``vehicle``) filled in; a scenario built or changed in code gets them
    from ``resolve_defaults``. ``mpc_settings`` is typed from them when first asked for.
    """

    name: str = "scenario"
    description: str = ""
    duration: float = 12.0
    """Simulated time (s)."""
    base_step: float = 0.01
    """Base step of the master clock (s); every period is a whole multiple of it."""
    controller: str = "pid"
    """Controller used when the command line names none."""
    latency: str | float = "zero"
    """When the controller output reaches the plant: 'zero', 'measured' or seconds."""
    road: RoadSettings = field(default_factory=RoadSettings)
    plant: PlantSettings = field(default_factory=PlantSettings)
    lead: LeadSettings = field(default_factory=LeadSettings)
    reference: ReferenceSettings = field(default_factory=ReferenceSettings)
    pid: PidSettings = field(default_factory=PidSettings)
    open_loop: OpenLoopSettings = field(default_factory=OpenLoopSettings)
    mpc: dict[str, Any] = field(default_factory=dict)
    """The ``[mpc]`` table as written (what the user set; ``mpc_settings`` is it typed), its
    keys and types checked against ``MPC_KEYS`` at load."""
    system: Any = None
    """The ``[system]`` table: more FMUs and their connections (``testbench.assembly.system``)."""
    faults: list[Any] = field(default_factory=list)
    """The ``[[faults]]`` list as written: sensor and actuator faults become manipulators;
    the lead-car entries are also in ``lead.manoeuvres``, where the lead car reads them."""
    requirements: tuple[Requirement, ...] = ()
    """The ``[[requirements]]`` list: STL formulas judged on the run's trace
    (``testbench.requirements``)."""
    source: str = "<defaults>"
    """Where the scenario came from (file path or built-in name), for error messages."""
    # Resolved by resolve_defaults from the tables above (not keys of the file):
    ego_speed: float = STUDY_SPEED
    """The ego car's speed (m/s): ``plant.v``, else the study's."""
    vehicle: VehicleGeometry = STUDY_VEHICLE
    """The ego car's geometry: wheelbase and outline length follow ``plant.l`` when set."""
    controller_settings: dict[str, Any] = field(default_factory=dict)
    """A user controller's own tables, typed (table name -> its settings dataclass); only
    the tables of the controller the scenario was loaded for (``own_tables``)."""

    def plant_parameter(self, name: str, default: float) -> float:
        return float(self.plant.parameters.get(name, default))

    @functools.cached_property
    def mpc_settings(self) -> MpcSettings:
        """The ``[mpc]`` table typed, what it leaves out taken from the scenario
        (``mpc_inherited``). Built when first asked for, by a run with an MPC: a run
        without one never loads the MPC's settings (six dataclasses, ~7 ms of its start).
        A scenario made by ``dataclasses.replace`` types it anew."""
        from controllers.mpc.settings import MpcSettings

        typed = fill_dataclass(MpcSettings, self.mpc, self.source, "mpc.")
        inherited = {k: v for k, v in mpc_inherited(self).items() if k not in self.mpc}
        return dataclasses.replace(typed, **inherited)


MAX_LANES = 100
MAX_TICKS = 10_000_000
"""Most base steps in one run: the trace holds every signal at every tick (~80 B a tick)."""

_PLANT_FIELDS = {f.name for f in dataclasses.fields(PlantSettings)} - {"parameters"}
_TABLES = ("road", "plant", "lead", "reference", "pid", "open_loop", "mpc")
_RESOLVED = ("ego_speed", "vehicle", "controller_settings")
_SCENARIO_KEYS = {f.name for f in dataclasses.fields(Scenario)}

MPC_KEYS: dict[str, Any] = {
    "N": int, "T": float, "q": float, "R": float, "slack_weight": float, "v": float,
    "l": float, "y_ref": float, "delta_max": float | None, "delta_rate_max": float | None,
    "y_min": float | None, "y_max": float | None, "theta_max": float | None,
    "period": float | None, "r_last": float, "qp_iter_limit": int, "solver": str,
    "rebuild": bool, "friction": float, "x_s": float | None, "y_s": float,
    "gamma1": float | None, "slope_deg": float, "big_m": float, "sqp_max_iter": int,
    "sqp_tol": float,
}
"""The keys of ``[mpc]`` and their types, in the order of ``MpcSettings``' fields
(``tests/test_scenario.py`` holds them equal): a run without an MPC checks its ``[mpc]``
table against these (a typo there is an error in a PID run too) without loading the MPC's
settings, which only a run with an MPC types (``Scenario.mpc_settings``)."""

_TABLE_KEYS = {
    table: {f.name for f in dataclasses.fields(settings)} - {"parameters", "manoeuvres"}
    for table, settings in (("road", RoadSettings), ("plant", PlantSettings),
                            ("lead", LeadSettings), ("reference", ReferenceSettings),
                            ("pid", PidSettings), ("open_loop", OpenLoopSettings))
}
_TABLE_KEYS["mpc"] = set(MPC_KEYS)
_TABLE_KEYS["plant"] |= set(VEHICLE_ROLES)  # v, l, x0, ...: the car's roles, keys of [plant]
"""The keys each table takes, for the hint to a key written without its table."""

OwnTables = Callable[[str], Mapping[str, type]]
"""For a controller name, the settings tables of its own: table name -> settings dataclass
(a user controller's; ``{}`` for the built-ins). The scenario accepts those tables, and only
those, beside its own."""


def builtin_scenarios() -> list[str]:
    """Names of the scenarios that ship with the testbench."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


_FILES: dict[str, dict[str, Any]] = {}
"""Parsed scenario files by their text: a sweep worker loads the same file for every point,
and reading it is cheap where parsing it is a few ms of a ~30 ms run."""


def _read_scenario_file(path: Path, source: str) -> dict[str, Any]:
    """The file's tables (a fresh copy: overrides are applied to it), parsed once per text."""
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError):
        return read_toml(path, source)  # its one-line error
    if text not in _FILES:
        if len(_FILES) >= 32:
            _FILES.clear()
        _FILES[text] = read_toml(path, source)
    return copy.deepcopy(_FILES[text])


def load_scenario(
    name_or_path: str | Path,
    overrides: typing.Iterable[str] = (),
    duration: float | None = None,
    *,
    values: Mapping[str, Any] | None = None,
    controller: str | None = None,
    own_tables: OwnTables | None = None,
) -> Scenario:
    """Read a built-in scenario or a TOML file, apply ``key=value`` overrides, check it.

    ``overrides`` are the user's ``--set`` texts; ``values`` maps dotted keys to values a
    program already has typed (``{"plant.model": path, "latency": 0.02}``), applied after
    them, as is ``duration``. ``own_tables`` gives the tables of the run's controller
    (``controller``, else the scenario's ``controller`` key), accepted and typed into
    ``controller_settings``.
    """
    path = Path(name_or_path)
    if not path.suffix and (SCENARIO_DIR / f"{path.name}.toml").exists():
        path = SCENARIO_DIR / f"{path.name}.toml"
    if not path.is_file():
        known = ", ".join(builtin_scenarios())
        raise ScenarioError(
            f"scenario '{name_or_path}': no such built-in scenario or file (built-in: {known})"
        )
    source = str(name_or_path) if path.parent == SCENARIO_DIR else str(path)
    data = _read_scenario_file(path, source)
    for item in overrides:
        apply_override(data, item)
    for key, value in (values or {}).items():
        set_value(data, key, value)
    if duration is not None:
        data["duration"] = duration
    return scenario_from_dict(data, source, controller=controller, own_tables=own_tables)


def scenario_from_dict(data: dict[str, Any], source: str = "<dict>", *,
                       controller: str | None = None,
                       own_tables: OwnTables | None = None) -> Scenario:
    """Check raw tables and turn them into a ``Scenario`` (``own_tables``: see
    ``load_scenario``)."""
    data = dict(data)
    controller_settings = _controller_tables(data, source, controller, own_tables)
    tables: dict[str, Any] = {}
    for table in _TABLES:
        raw = data.pop(table, {})
        if not isinstance(raw, dict):
            raise ScenarioError(f"{source}: '{table}' must be a table ([{table}]), not a value")
        tables[table] = raw
    plant_raw = dict(tables["plant"])
    parameters = {k: plant_raw.pop(k) for k in list(plant_raw) if k not in _PLANT_FIELDS}
    for key, value in parameters.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(
                f"{source}: plant.{key} = {value!r}: a model parameter must be a number"
            )
        if isinstance(value, int) and math.isinf(as_float(value)):
            raise ScenarioError(f"{source}: plant.{key} = {value!r}: too large for a float "
                                f"(at most {sys.float_info.max:.3g})")

    raw_faults = data.pop("faults", [])
    raw_system = data.pop("system", None)
    raw_requirements = data.pop("requirements", None)
    _check_table_key_at_top(data, source)
    scenario = fill_dataclass(Scenario, data, source, "",
                              skip={"source", "faults", "system", "requirements", *_TABLES,
                                    *_RESOLVED})
    scenario.faults = _parse_faults(raw_faults, source)
    scenario.road = fill_dataclass(RoadSettings, tables["road"], source, "road.")
    scenario.plant = fill_dataclass(PlantSettings, plant_raw, source, "plant.")
    # Not through the type check: the model itself judges its parameters (an FMU may take inf).
    scenario.plant.parameters = {k: float(v) for k, v in parameters.items()}
    scenario.lead = fill_dataclass(LeadSettings, tables["lead"], source, "lead.",
                                   skip={"manoeuvres"})
    scenario.lead.manoeuvres = lead_manoeuvres(scenario.faults)
    scenario.reference = fill_dataclass(ReferenceSettings, tables["reference"], source, "reference.")
    scenario.pid = fill_dataclass(PidSettings, tables["pid"], source, "pid.")
    scenario.open_loop = fill_dataclass(OpenLoopSettings, tables["open_loop"], source, "open_loop.")
    scenario.mpc = tables["mpc"]
    scenario.source = source
    scenario.system = parse_system(raw_system, source)
    scenario.requirements = parse_requirements(raw_requirements, source)
    scenario.controller_settings = controller_settings
    _check(scenario)
    scenario = resolve_defaults(scenario)
    _check_mpc_periods(scenario)
    return scenario


def _parse_faults(raw: Any, source: str) -> list[Any]:
    """The ``[[faults]]`` list parsed (``testbench.config.faults``, loaded only for a list
    that has an entry: its fault types cost ~4 ms of a run's start)."""
    if isinstance(raw, list) and not raw:
        return []
    from testbench.config.faults import parse_faults

    return parse_faults(raw, source)


def _check_table_key_at_top(data: Mapping[str, Any], source: str) -> None:
    """A table's key written at the top (``--set gap=40``): name the table(s) it is a key of."""
    for key in data:
        if key in _SCENARIO_KEYS:
            continue
        homes = [f"'{table}.{key}'" for table, names in _TABLE_KEYS.items() if key in names]
        if homes:
            raise ScenarioError(f"{source}: unknown key '{key}': did you mean "
                                f"{' or '.join(homes)}?")


def _controller_tables(data: dict[str, Any], source: str, controller: str | None,
                       own_tables: OwnTables | None) -> dict[str, Any]:
    """Take the run's controller's own tables out of ``data``, typed (defaults if absent)."""
    name = controller if controller is not None else data.get("controller", Scenario.controller)
    if own_tables is None or not isinstance(name, str):
        return {}
    typed = {}
    for table, settings_type in own_tables(name).items():
        raw = data.pop(table, {})
        if not isinstance(raw, dict):
            raise ScenarioError(f"{source}: '{table}' must be a table ([{table}]), not a value")
        typed[table] = fill_dataclass(settings_type, raw, source, f"{table}.")
    if not typed:  # a built-in controller (difflib with heapq, ~1.3 ms, is not needed)
        return typed
    import difflib

    for key in data:  # a typo of the controller's own table: name it, not the scenario's keys
        close = difflib.get_close_matches(key, typed, n=1)
        if close and key not in _SCENARIO_KEYS:
            raise ScenarioError(f"{source}: unknown key '{key}': did you mean '{close[0]}'?")
    return typed


def resolve_defaults(s: Scenario) -> Scenario:
    """The scenario with what one table takes from the others filled in: the one place.

    The ego car's speed is ``plant.v`` (else the study's); its wheelbase is ``plant.l``,
    and so is the length of its outline in pictures and clearances (the width is the
    study's car's); without ``plant.l`` both are the study's car's (``core.vehicle``). The
    ``[mpc]`` table, checked here (unknown keys and wrong types are errors) and typed as
    ``Scenario.mpc_settings`` when an MPC asks, takes what it leaves out from these:
    ``mpc.v``, ``mpc.l``, ``mpc.friction`` (``road.friction``), ``mpc.y_ref``
    (``reference.y``). Call it again after changing a loaded scenario's plant, road or
    reference (an SSP file replaces the plant).
    """
    l = s.plant.parameters.get("l")  # noqa: E741 - the paper's symbol
    vehicle = STUDY_VEHICLE if l is None else dataclasses.replace(
        STUDY_VEHICLE, wheelbase=float(l), length=float(l))
    check_table(MPC_KEYS, s.mpc, s.source, "mpc.")  # typed later, for an MPC (mpc_settings)
    return dataclasses.replace(s, ego_speed=s.plant_parameter("v", STUDY_SPEED), vehicle=vehicle)


def mpc_inherited(s: Scenario) -> dict[str, float]:
    """The ``[mpc]`` keys whose defaults come from the rest of the scenario, and those values.

    ``resolve_defaults`` does not type-check them: ``check_mpc_inherited`` does, for a run
    with an MPC (``plant.v = nan`` is the plant's error in a PID run, not the MPC's).
    """
    return {"v": s.ego_speed, "l": s.vehicle.wheelbase, "friction": s.road.friction,
            "y_ref": s.reference.y}


def check_mpc_inherited(s: Scenario) -> None:
    """Check what ``[mpc]`` takes from the scenario as its own keys are checked (same
    messages, e.g. ``mpc.v = nan: expected a finite number``), and the MPC's call period
    against the clock under the key the user wrote (``mpc.T``, or ``mpc.period`` when
    given); an MPC run calls it."""
    inherited = {k: v for k, v in mpc_inherited(s).items() if k not in s.mpc}
    check_table(MPC_KEYS, inherited, s.source, "mpc.")
    key = "period" if s.mpc_settings.period is not None else "T"
    period = s.mpc_settings.call_period
    if 0 < period <= 1e9:  # otherwise the MPC's own check names the value
        try:
            TimeBase.from_seconds(s.base_step).ticks(period, f"mpc.{key}")
        except ScenarioError as error:
            raise ScenarioError(f"{s.source}: {error}") from None


def _check(s: Scenario) -> None:
    """Rules that span fields; each error names the field and what to do."""
    where = s.source
    if not (s.base_step > 0 and math.isfinite(s.base_step)):
        raise ScenarioError(f"{where}: base_step = {s.base_step!r}: must be a positive number of seconds")
    if not 1e-9 <= s.base_step <= 1e9:  # the clock counts whole nanoseconds
        raise ScenarioError(f"{where}: base_step = {s.base_step!r} s: must be between 1 ns "
                            f"(1e-9 s) and 1e9 s, e.g. 0.01")
    if s.plant.implementation not in ("fmu", "python"):
        raise ScenarioError(
            f"{where}: plant.implementation = {s.plant.implementation!r}: use 'fmu' or 'python'"
        )
    if s.plant.fmi_version not in (2, 3):
        raise ScenarioError(f"{where}: plant.fmi_version = {s.plant.fmi_version!r}: use 2 or 3")
    check_map(s.plant.map, where)
    if s.road.lanes < 1 or not s.road.lane_width > 0:
        raise ScenarioError(f"{where}: road: need at least one lane of positive width")
    if s.road.lanes > MAX_LANES:  # the recording draws every lane: 10^6 of them take GBs
        raise ScenarioError(f"{where}: road.lanes = {s.road.lanes}: at most {MAX_LANES} lanes")
    if not s.road.friction > 0:
        raise ScenarioError(f"{where}: road.friction = {s.road.friction!r}: must be > 0")
    for name in ("duration", "plant.period", "pid.period", "open_loop.period"):
        check_period(s, name)
    for table, settings in s.controller_settings.items():
        if isinstance(getattr(settings, "period", None), (int, float)):
            _check_own_period(s, table, settings.period)
    ticks = TimeBase.from_seconds(s.base_step).ticks(s.duration, "duration")
    if ticks > MAX_TICKS:
        raise ScenarioError(
            f"{where}: duration = {s.duration!r} s is {ticks} base steps of {s.base_step!r} s, "
            f"more than the {MAX_TICKS} a run can hold: shorten the duration or raise base_step")
    _check_latency(s)


def _check_mpc_periods(s: Scenario) -> None:
    """The [mpc] values are checked when an MPC is built, but a period too long for the
    clock must not reach the scheduler (the values' types are checked by now)."""
    for key in ("T", "period"):
        value = s.mpc.get(key)
        if isinstance(value, (int, float)) and as_float(value) > 1e9:
            raise ScenarioError(f"{s.source}: mpc.{key} = {s.mpc[key]!r} s: too long, at most 1e9 s")


def _check_latency(s: Scenario) -> None:
    """The latency is one of the words or a delay within the run (a longer one never arrives)."""
    try:
        latency = Latency.parse(s.latency)
    except ScenarioError as error:
        raise ScenarioError(f"{s.source}: {error}") from None
    if latency.mode == "fixed" and latency.seconds > s.duration:
        raise ScenarioError(f"{s.source}: latency = {s.latency!r}: a delay of "
                            f"{latency.seconds:g} s is longer than the run (duration "
                            f"{s.duration:g} s): use a delay below the duration")


def _check_own_period(s: Scenario, table: str, value: float) -> None:
    """A user controller's ``period``: as ``check_period``, for a table Scenario lacks."""
    if not 0 < value <= 1e9:
        raise ScenarioError(f"{s.source}: {table}.period = {value!r} s: must be a positive "
                            "number of seconds, at most 1e9 s")
    try:
        TimeBase.from_seconds(s.base_step).ticks(value, f"{table}.period")
    except ScenarioError as error:
        raise ScenarioError(f"{s.source}: {error}") from None


def check_period(s: Scenario, name: str) -> None:
    """A period (or the duration) must be a whole, positive multiple of the base step."""
    table, _, leaf = name.rpartition(".")
    value = getattr(getattr(s, table) if table else s, leaf)
    if value > 1e9:  # far beyond any run; round(value * 1e9) would overflow or crawl
        raise ScenarioError(f"{s.source}: {name} = {value!r} s: too long, at most 1e9 s")
    try:
        TimeBase.from_seconds(s.base_step).ticks(value, name)
    except ScenarioError as error:
        raise ScenarioError(f"{s.source}: {error}") from None
