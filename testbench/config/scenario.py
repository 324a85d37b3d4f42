"""Scenarios: TOML files that say everything a run needs, checked before the run starts.

A scenario is read from a built-in name (``testbench/scenarios/NAME.toml``) or a file; then
``--set key=value`` overrides are applied to the parsed tables, and only then is the whole
checked and turned into dataclasses. Unknown keys and wrong types are errors that name the
file and the field, with the nearest valid name as a suggestion.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from controllers.open_loop import OpenLoopSettings
from controllers.pid import PidSettings
from testbench.core.errors import ScenarioError
from testbench.config.faults import parse_faults
from testbench.config.system import parse_system
from testbench.core.tables import apply_override, fill_dataclass, parse_value
from testbench.core.timebase import TimeBase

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
    """Testbench signal -> FMU variable, for FMUs whose names differ (delta = "steer")."""
    parameters: dict[str, float] = field(default_factory=dict)
    """Model parameters and start values (v, l, y0, ...), checked against the model."""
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


@dataclass
class ReferenceSettings:
    """The lanes a controller aims for."""

    y: float = 2.5
    """The lane the controller tracks (MPC cost, PID target): right lane 2.5, left 7.5."""
    passing_y: float = 7.5
    """The lane used to pass the lead car (the overtake reference switches to it)."""


@dataclass
class Scenario:
    """A whole run, checked."""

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
    """The ``[mpc]`` table, checked against the MPC settings when an MPC is built."""
    system: Any = None
    """The ``[system]`` table: more FMUs and their connections (``testbench.assembly.system``)."""
    faults: list[Any] = field(default_factory=list)
    """The ``[[faults]]`` list: sensor, actuator and lead-car faults (testbench.config.faults)."""
    source: str = "<defaults>"
    """Where the scenario came from (file path or built-in name), for error messages."""

    def plant_parameter(self, name: str, default: float) -> float:
        return float(self.plant.parameters.get(name, default))


MAX_LANES = 100
MAX_TICKS = 10_000_000
"""Most base steps in one run: the trace holds every signal at every tick (~80 B a tick)."""

_PLANT_FIELDS = {f.name for f in dataclasses.fields(PlantSettings)} - {"parameters"}
_TABLES = ("road", "plant", "lead", "reference", "pid", "open_loop", "mpc")


def builtin_scenarios() -> list[str]:
    """Names of the scenarios that ship with the testbench."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))


def load_scenario(
    name_or_path: str | Path,
    overrides: typing.Iterable[str] = (),
    duration: float | None = None,
) -> Scenario:
    """Read a built-in scenario or a TOML file, apply ``key=value`` overrides, check it."""
    path = Path(name_or_path)
    if not path.suffix and (SCENARIO_DIR / f"{path.name}.toml").exists():
        path = SCENARIO_DIR / f"{path.name}.toml"
    if not path.is_file():
        known = ", ".join(builtin_scenarios())
        raise ScenarioError(
            f"scenario '{name_or_path}': no such built-in scenario or file (built-in: {known})"
        )
    source = str(name_or_path) if path.parent == SCENARIO_DIR else str(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{source}: not valid TOML: {error}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{source}: cannot be read: {error}") from None
    for item in overrides:
        apply_override(data, item)
    if duration is not None:
        data["duration"] = duration
    return scenario_from_dict(data, source)


def scenario_from_dict(data: dict[str, Any], source: str = "<dict>") -> Scenario:
    """Check raw tables and turn them into a ``Scenario``."""
    data = dict(data)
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

    raw_faults = data.pop("faults", [])
    raw_system = data.pop("system", None)
    scenario = fill_dataclass(Scenario, data, source, "",
                              skip={"source", "faults", "system", *_TABLES})
    scenario.faults = parse_faults(raw_faults, source)
    scenario.road = fill_dataclass(RoadSettings, tables["road"], source, "road.")
    scenario.plant = fill_dataclass(PlantSettings, plant_raw, source, "plant.")
    # Not through the type check: the model itself judges its parameters (an FMU may take inf).
    scenario.plant.parameters = {k: float(v) for k, v in parameters.items()}
    scenario.lead = fill_dataclass(LeadSettings, tables["lead"], source, "lead.")
    scenario.reference = fill_dataclass(ReferenceSettings, tables["reference"], source, "reference.")
    scenario.pid = fill_dataclass(PidSettings, tables["pid"], source, "pid.")
    scenario.open_loop = fill_dataclass(OpenLoopSettings, tables["open_loop"], source, "open_loop.")
    scenario.mpc = tables["mpc"]
    scenario.source = source
    scenario.system = parse_system(raw_system, source)
    _check(scenario)
    return scenario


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
    if s.road.lanes < 1 or not s.road.lane_width > 0:
        raise ScenarioError(f"{where}: road: need at least one lane of positive width")
    if s.road.lanes > MAX_LANES:  # the recording draws every lane: 10^6 of them take GBs
        raise ScenarioError(f"{where}: road.lanes = {s.road.lanes}: at most {MAX_LANES} lanes")
    if not s.road.friction > 0:
        raise ScenarioError(f"{where}: road.friction = {s.road.friction!r}: must be > 0")
    for name in ("duration", "plant.period", "pid.period", "open_loop.period"):
        check_period(s, name)
    ticks = TimeBase.from_seconds(s.base_step).ticks(s.duration, "duration")
    if ticks > MAX_TICKS:
        raise ScenarioError(
            f"{where}: duration = {s.duration!r} s is {ticks} base steps of {s.base_step!r} s, "
            f"more than the {MAX_TICKS} a run can hold: shorten the duration or raise base_step")
    _check_latency(s)
    for key in ("T", "period"):  # the [mpc] table is checked when an MPC is built, but a
        value = s.mpc.get(key)  # period too long for the clock must not reach the scheduler
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value > 1e9:
            raise ScenarioError(f"{where}: mpc.{key} = {value!r} s: too long, at most 1e9 s")


def _check_latency(s: Scenario) -> None:
    """The latency is one of the words or a delay within the run (a longer one never arrives)."""
    from testbench.master.algorithm import Latency

    try:
        latency = Latency.parse(s.latency)
    except ScenarioError as error:
        raise ScenarioError(f"{s.source}: {error}") from None
    if latency.mode == "fixed" and latency.seconds > s.duration:
        raise ScenarioError(f"{s.source}: latency = {s.latency!r}: a delay of "
                            f"{latency.seconds:g} s is longer than the run (duration "
                            f"{s.duration:g} s): use a delay below the duration")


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
