"""One closed-loop run, end to end: scenario -> plant and blocks -> scheduler -> results.

This is the Python API behind ``testbench run``: ``testbench.run(...)`` returns a
``RunResult`` with numpy arrays and the summary. A run that fails midway still returns (and
writes) its recording and summary up to the failure, marked failed.
"""

from __future__ import annotations

import datetime
import json
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from models.lead_vehicle import LeadVehicle
from testbench.core.blocks import Plant
from testbench.core.errors import ScenarioError
from testbench.assembly.metrics import DiagnosticsLog, Summary, summarize
from testbench.assembly.off_road import tyre_peak_slip
from testbench.core.observers import Geometry, Observer
from testbench.assembly.plant_roles import (PlantBinding, bind_roles, controller_roles,
                                            role_summary)
from testbench.assembly.plants import load_plant, release_plant
from testbench.fmi.description import NO_INPUTS_HINT
from testbench.fmi.protocol import fmu_info
from testbench.fmi.options import FmuOptions
from testbench.fmi.controller_block import ControllerFmuOptions, is_controller_fmu
from testbench.assembly.registry import make_blocks, own_tables
from testbench.assembly.user_code import is_class_spec
from testbench.config.scenario import Scenario, load_scenario, resolve_defaults
from testbench.core.latency import Latency
from testbench.master.algorithm import simulate
from testbench.assembly.requirement_signals import RequirementMonitor
from testbench.requirements import Requirement, Verdict
from testbench.assembly.system import build_system

if TYPE_CHECKING:
    from testbench.config.ssp import SspSystem


@dataclass
class BlockRecord:
    """Every call of one block: times (s), wall times (s), statuses and scalar diagnostics."""

    times: np.ndarray
    wall_times: np.ndarray
    delay_ticks: np.ndarray
    statuses: list[str]
    scalars: dict[str, np.ndarray]
    overruns: int


@dataclass
class RunResult:
    """What ``testbench.run`` returns."""

    scenario: Scenario
    controller: str
    plant: str
    times: np.ndarray
    signals: dict[str, np.ndarray]
    blocks: dict[str, BlockRecord]
    summary: Summary
    plants: tuple[str, ...] = ()
    """Names of the plants that ran (the ego plant first)."""
    recording: Path | None = None
    summary_path: Path | None = None
    failure: str | None = None
    error: BaseException | None = field(default=None, repr=False)
    verdicts: list[Verdict] = field(default_factory=list)
    """One per requirement judged (the scenario's, or ``requirements``), in their order."""

    @property
    def ok(self) -> bool:
        return self.failure is None


def default_output(scenario: str, controller: str, directory: Path = Path("runs")) -> Path:
    """A new file under ``runs/`` named after scenario, controller and the time."""
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    controller = re.sub(r"[^\w.-]+", "_", controller)  # your own: examples/x.py:Class
    path = directory / f"{scenario}-{controller}-{stamp}.rrd"
    n = 1
    while path.exists():
        n += 1
        path = directory / f"{scenario}-{controller}-{stamp}-{n}.rrd"
    return path


def summary_path_for(recording: Path) -> Path:
    """``run.rrd`` -> ``run.summary.json``."""
    return recording.with_name(recording.stem + ".summary.json")


def build_plants(scenario: Scenario, binding: PlantBinding | None = None) -> list[Plant]:
    """The ego plant (FMU or twin) and, if the scenario has one, the lead vehicle; the
    vehicle's roles go to the plant as ``binding`` (default: ``bind_roles``) says."""
    p = scenario.plant
    binding = binding or bind_roles(scenario)
    options = FmuOptions(parameters=binding.parameters, map=binding.signal_map, period=p.period,
                         interface=p.interface, solver=p.solver, solver_step=p.solver_step,
                         rtol=p.rtol)
    plants = [load_plant(p.model, prefer=p.implementation, fmi_version=p.fmi_version,
                         source=scenario.source, options=options)]
    if p.actuator is not None:
        from models.actuator import wrap_with_actuator  # only for a [plant.actuator]

        plants[0] = wrap_with_actuator(plants[0], p.actuator,
                                       where=f"{scenario.source}: plant.actuator")
    if scenario.lead.enabled:
        start = binding.roles.get("x0")
        plants.append(lead_car(scenario, None if start is None else start.value))
    elif scenario.lead.manoeuvres.any:
        raise ScenarioError(f"{scenario.source}: a lead-car fault needs a lead car: "
                            "set lead.enabled = true")
    return plants


def lead_car(scenario: Scenario, ego_x0: float | None = None) -> LeadVehicle:
    """The built-in lead car: ``lead.gap`` ahead of the ego car (``ego_x0``, the x0 its
    plant got: ``plant.x0``, else the plant's own start), with its manoeuvres."""
    lead = scenario.lead
    manoeuvres: dict[str, float] = {}
    if lead.manoeuvres.brake is not None:
        brake = lead.manoeuvres.brake
        manoeuvres.update(brake_at=brake.at, decel=brake.decel, min_speed=brake.min_speed)
    if lead.manoeuvres.lane_change is not None:
        change = lead.manoeuvres.lane_change
        manoeuvres.update(lane_change_at=change.at, lane_change_y=change.y,
                          lane_change_duration=change.duration)
    x0 = (scenario.plant_parameter("x0", 0.0) if ego_x0 is None else ego_x0) + lead.gap
    return LeadVehicle(x0=x0, y0=lead.y, v=lead.v, period=scenario.plant.period, **manoeuvres)


def scene_geometry(scenario: Scenario) -> Geometry:
    """The road and the cars' outline, for pictures and clearances (``scenario.vehicle``)."""
    road, vehicle = scenario.road, scenario.vehicle
    return Geometry(road.lane_width, road.lanes, vehicle.length, vehicle.width)


def plant_label(scenario: Scenario, plant: Plant) -> str:
    """What ran as the plant, for the summary: model and implementation."""
    info = fmu_info(plant)  # the FMU an FMU plant (or an actuator around one) runs
    kind = f"FMU, FMI {info.description.fmiVersion}" if info else (
        "Python class" if is_class_spec(scenario.plant.model) else "Python twin")
    solver = getattr(getattr(plant, "settings", None), "solver", None)
    if info and solver:  # integrated by the master (Model Exchange)
        kind += f", model exchange, {solver}"
    return f"{Path(scenario.plant.model).name} ({kind})"


def run(
    plant: str | None = None,
    controller: str | None = None,
    scenario: str | Path | Scenario = "overtake",
    *,
    duration: float | None = None,
    overrides: Iterable[str] = (),
    mapping: Mapping[str, str] | None = None,
    latency: str | float | None = None,
    out: str | Path | None = None,
    record: bool = True,
    view: bool = False,
    observers: Iterable[Observer] = (),
    controller_map: Mapping[str, str] | None = None,
    controller_period: float | None = None,
    controller_parameters: Mapping[str, float] | None = None,
    requirements: Sequence[Requirement] | None = None,
) -> RunResult:
    """Run one closed loop and return its arrays and summary.

    ``plant`` is a built-in model name or an .fmu path (default: the scenario's), or an
    .ssp file whose system (its plant, the other FMUs, their connections) replaces it;
    ``controller`` a name from ``testbench list`` or your own class (``file.py:Class``,
    ``module:Class``; default: the scenario's); ``overrides``
    are ``key=value`` strings as for ``--set``; ``mapping`` maps testbench signals to FMU
    variables. A controller FMU (``controller`` an .fmu path) takes ``controller_map``
    (signal -> its variable), ``controller_period`` (s) and ``controller_parameters``.
    With ``record`` the run goes to ``out`` (default: a new file under runs/)
    with its summary as JSON beside it; ``view`` also streams to a live Rerun viewer
    (``view`` without ``record`` writes no file). ``requirements`` replace the scenario's
    (``[[requirements]]``); each is checked before the run and judged on its trace
    (``RunResult.verdicts``, the summary, the recording).
    """
    spec, _ssp = _scenario_of_run(scenario, plant, duration, overrides, mapping, latency,
                                  controller)
    name = controller or spec.controller
    latency_setting = Latency.parse(spec.latency)
    blocks = make_blocks(name, spec, ControllerFmuOptions(
        dict(controller_map or {}), controller_period, dict(controller_parameters or {})))
    binding = bind_roles(spec)
    plants, wiring = build_system(spec, build_plants(spec, binding), blocks, spec.system)
    label = plant_label(spec, plants[0])
    geometry = scene_geometry(spec)

    diagnostics = DiagnosticsLog()
    monitor = RequirementMonitor(spec.requirements if requirements is None else requirements,
                                 geometry, blocks[-1].period if blocks else None,
                                 strict=requirements is not None)
    all_observers: list[Observer] = [diagnostics, *observers]
    if monitor.requirements:  # first: a bad formula stops the run before anything starts
        all_observers.insert(0, monitor)
    recording = _recording_path(record, out, spec.name,
                                 Path(name).stem if is_controller_fmu(name) else name)
    if recording is not None or view:
        from testbench.recording import RerunRecorder  # rerun loads only when recording

        all_observers.append(RerunRecorder(recording, live=view,
                                           verdicts=lambda: monitor.verdicts))
    elif not observers:  # nobody draws the blocks' geometry: they need not make it
        for block in blocks:
            if getattr(block, "diagnostic_arrays", None) is True:
                block.diagnostic_arrays = False
    manipulators = []
    if spec.faults:  # the fault types load only for a scenario that has faults
        from testbench.config.faults import make_manipulators

        manipulators = make_manipulators(spec.faults, spec.base_step)
    try:
        _check_steered(plants[0], name)
        trace = simulate(plants, blocks, spec.duration, spec.base_step, all_observers,
                         latency_setting, spec.name, name, geometry, manipulators,
                         wiring=wiring)
    except BaseException:
        for p in plants:
            p.close()
        raise
    for p in plants:  # a plant that ended the run is closed too (its FMU terminated)
        release_plant(p, healthy=trace.failure is None and trace.ended is None)

    signals = _signals(trace)
    records = _block_records(trace, blocks, diagnostics)
    summary = _summary(trace, spec, name, label, geometry, signals, records, blocks[-1].name,
                       tyre_peak_slip(plants[0], binding.parameters))
    summary.roles = role_summary(binding, controller_roles(name, spec))
    summary.requirements = monitor.summary_entries()
    summary_file = None
    if recording is not None:
        summary_file = summary_path_for(recording)
        summary_file.write_text(json.dumps(summary.to_dict(), indent=2))
    result = RunResult(spec, name, label, signals["time"], signals, records, summary,
                       tuple(p.name for p in plants), recording, summary_file, trace.failure,
                       trace.error, monitor.verdicts)
    if isinstance(trace.error, KeyboardInterrupt):
        trace.error.result = result  # the CLI still shows what was kept
        raise trace.error
    return result


def _check_steered(plant: Plant, controller: str) -> None:
    """A plant with no inputs (an FMU such as VanDerPol) runs only open loop."""
    if plant.inputs or controller == "none":
        return
    what = "the FMU" if fmu_info(plant) is not None else "the plant"
    raise ScenarioError(f"{getattr(plant, 'label', plant.name)}: {what} has no inputs "
                        f"(outputs: {', '.join(plant.outputs) or 'none'}), so controller "
                        f"{controller!r} cannot steer it; {NO_INPUTS_HINT}")


def _is_ssp(plant: str | Path | None) -> bool:
    return plant is not None and Path(plant).suffix.lower() == ".ssp"


def _scenario_of_run(scenario: str | Path | Scenario, plant: str | Path | None,
                     duration: float | None, overrides: Iterable[str],
                     mapping: Mapping[str, str] | None,
                     latency: str | float | None, controller: str | None = None
                     ) -> tuple[Scenario, SspSystem | None]:
    """The checked scenario of a run, with the arguments of ``run`` applied, and the SSP
    system it takes from an .ssp ``plant`` (None without; keep it: it holds the FMUs);
    with the tables of the run's ``controller`` (your own's settings table)."""
    if isinstance(scenario, Scenario):
        if list(overrides) or duration is not None:
            raise ScenarioError("overrides and duration apply to a scenario name or file")
        spec = scenario
    else:
        values: dict[str, str | float] = {}
        if plant is not None and not _is_ssp(plant):
            values["plant.model"] = str(plant)
        for signal, variable in (mapping or {}).items():
            values[f"plant.map.{signal}"] = variable
        if latency is not None:
            values["latency"] = latency
        spec = load_scenario(scenario, overrides, duration, values=values,
                             controller=controller, own_tables=own_tables)
    if not _is_ssp(plant):
        return spec, None
    from testbench.config.ssp import ssp_scenario  # SSP's XML reader: only for an .ssp

    spec, ssp = ssp_scenario(spec, plant)
    return resolve_defaults(spec), ssp  # the SSP's plant parameters: the MPC's v and l


def _recording_path(record: bool, out: str | Path | None, scenario: str,
                    controller: str) -> Path | None:
    """Where the run is recorded (its directory made), or None when it is not (a run that
    is only viewed live writes no file)."""
    if not record:
        return None
    recording = Path(out) if out is not None else default_output(scenario, controller)
    recording.parent.mkdir(parents=True, exist_ok=True)
    return recording


def _signals(trace) -> dict[str, np.ndarray]:
    """The trace's valid rows as one array per signal, "time" first.

    Each signal is a contiguous copy of its column (one transposing pass over the trace):
    the summary and the user read each signal several times, and a column of the row-major
    trace puts each of its values on another cache line; as views they cost the summary
    ~4x. The trace itself is then free to go."""
    n = trace.last_tick + 1
    signals = {"time": trace.times[:n]}
    signals.update(zip(trace.signal_names, trace.values[:n].T.copy()))
    return signals


def _block_records(trace, blocks: list, diagnostics: DiagnosticsLog) -> dict[str, BlockRecord]:
    """Every block's calls: the scheduler's timings beside the block's own diagnostics."""
    records = {}
    for block in blocks:
        calls = trace.calls[block.name]
        count = len(calls.ticks)
        records[block.name] = BlockRecord(
            times=np.asarray(diagnostics.times[block.name]),
            wall_times=np.asarray(calls.wall_times),
            delay_ticks=np.asarray(calls.delay_ticks, dtype=int),
            statuses=diagnostics.statuses[block.name],
            scalars={k: _padded(v, count) for k, v in diagnostics.scalars[block.name].items()},
            overruns=calls.overruns,
        )
    return records


def _summary(trace, spec: Scenario, controller: str, label: str, geometry: Geometry,
             signals: dict[str, np.ndarray], records: dict[str, BlockRecord],
             main_block: str, peak_slip: float | None = None) -> Summary:
    """The run's summary, from the signals and the controller's (the last block's) record;
    ``peak_slip``: the ego plant's tyre peak slip angle (None without a Pacejka tyre)."""
    main = records[main_block]
    fallbacks = main.scalars.get("fallbacks")
    calls = trace.calls[main_block]
    return summarize(
        signals,
        scenario=spec.name, controller=controller, plant=label,
        passing_y=spec.reference.passing_y, lane_width=spec.road.lane_width, geometry=geometry,
        wall_times=main.wall_times, overruns=main.overruns, statuses=main.statuses,
        fallbacks=int(np.nanmax(fallbacks)) if fallbacks is not None and len(fallbacks) else 0,
        failure=trace.failure,
        ended=trace.ended,
        errors=calls.errors,
        last_error=calls.last_error,
        scalars=main.scalars,
        peak_slip=peak_slip,
    )


def _padded(values: list[float], count: int) -> np.ndarray:
    return np.asarray(values + [np.nan] * (count - len(values)), dtype=float)
