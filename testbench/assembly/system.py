"""Several FMUs in one run: components, connections and their rates (issue 7).

A *system* adds components (an FMU or a built-in model each, with its own period and
parameters) to a run's ego plant and blocks, and connects their variables. Everything still
meets on the one bus of the scheduler (one writer per signal): a connection only decides
which bus signal a component input, or the ego plant's input, reads.

Format (the ``[system]`` table of a scenario; ``testbench.config.ssp`` reads the same from SSP)::

    [[system.components]]
    name = "lead"                  # unique; not "plant", "controller", a block's name
    model = "lead-vehicle-fmu"     # a built-in model name or the path of an .fmu file
    period = 0.01                  # s, a multiple of base_step (default: plant.period)
    parameters = {x0 = 50, v = 20} # model parameters, by FMU variable name
    # fmi_version = 3              # of a built-in FMU (default: plant.fmi_version)
    # implementation = "fmu"       # or "python": a built-in model's twin
    # signals = {y = "delta_act"}  # output variable -> bus signal name

    [[system.components]]
    name = "actuator"
    model = "steering-actuator"
    parameters = {tau = 0.0, y_max = 0.3}

    [[system.connections]]
    from = "controller.delta"      # <writer>.<output>
    to = "actuator.u"              # <component or plant>.<input>
    [[system.connections]]
    from = "actuator.y"
    to = "plant.delta"

Names. ``<writer>`` is a component, ``plant`` (the ego plant, named by its bus signals, as
after ``[plant.map]``), the lead car ``lead`` of the ``[lead]`` table, ``controller`` (any
block's output) or a block's own name. A component's output is published on the bus under
its variable name (``lead_x`` of the lead FMU, so controllers and metrics see it unchanged)
unless another writer has an output of that name; then under ``<component>.<variable>``
(``actuator.y``, as the ego plant has a ``y``). ``signals`` names it explicitly. A component
input without a connection reads the bus signal of its own name, if there is one.

Lead car. A component that publishes ``lead_x`` replaces the built-in lead car of the
``[lead]`` table (``lead.enabled`` still tells the controllers there is one); the
parameters x0, y0 and v of ``lead-vehicle-fmu`` / ``lead-vehicle`` default to the
``[lead]`` table's (x0 = plant.x0 + lead.gap).

Direct feedthrough. Each FMU's ``ModelStructure`` (FMI 2 ``<Outputs><Unknown
dependencies>``, FMI 3 ``<Output dependencies>``; a missing list means "all inputs")
becomes the plant's ``feedthrough`` attribute, which the scheduler uses to pass values
through such plants within a tick and to refuse algebraic loops before the run.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from testbench.core.blocks import DiscreteBlock, Plant
from testbench.core.errors import ScenarioError
from testbench.core.suggest import did_you_mean
from testbench.fmi.protocol import fmu_info

RESERVED = ("plant", "controller")
_COMPONENT_KEYS = ("name", "model", "period", "parameters", "fmi_version", "implementation",
                   "signals")
_CONNECTION_KEYS = ("from", "to")
_LEAD_MODELS = ("lead-vehicle-fmu", "lead-vehicle")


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


# --- reading ---------------------------------------------------------------------------------

def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{where} = {value!r}: expected a number")
    return float(value)


def _unknown_key(key: str, known: Sequence[str], where: str) -> ScenarioError:
    return ScenarioError(f"{where}: unknown key {key!r}{did_you_mean(key, known)}; "
                         f"keys: {', '.join(known)}")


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
        where = f"{source}: system.components[{i}]"
        if not isinstance(item, Mapping):
            raise ScenarioError(f"{where}: must be a table with name and model")
        name = item.get("name")
        if not isinstance(name, str) or not name or "." in name:
            raise ScenarioError(f"{where}: name = {name!r}: give a name without dots, "
                                f"e.g. name = \"actuator\"")
        where = f"{source}: component '{name}'"
        for key in item:
            if key not in _COMPONENT_KEYS:
                raise _unknown_key(key, _COMPONENT_KEYS, where)
        if name in names:
            raise ScenarioError(f"{where}: a second component with this name; names must be "
                                f"unique")
        if name in RESERVED:
            raise ScenarioError(f"{where}: the name is reserved ({', '.join(RESERVED)}); "
                                f"choose another")
        names.add(name)
        model = item.get("model")
        if not isinstance(model, str) or not model:
            raise ScenarioError(f"{where}: model = {model!r}: give a built-in model name or "
                                f"the path of an .fmu file")
        period = item.get("period")
        if period is not None:
            period = _number(period, f"{where}: period")
            if not (period > 0 and math.isfinite(period)):
                raise ScenarioError(f"{where}: period = {period!r}: must be a positive time")
        parameters = item.get("parameters", {})
        if not isinstance(parameters, Mapping):
            raise ScenarioError(f"{where}: parameters must be a table, e.g. {{tau = 0.1}}")
        values = {str(k): _number(v, f"{where}: parameters.{k}") for k, v in parameters.items()}
        version = item.get("fmi_version")
        if version is not None and (isinstance(version, bool) or version not in (2, 3)):
            raise ScenarioError(f"{where}: fmi_version = {version!r}: use 2 or 3")
        implementation = item.get("implementation", "fmu")
        if implementation not in ("fmu", "python"):
            raise ScenarioError(f"{where}: implementation = {implementation!r}: use 'fmu' or "
                                f"'python'")
        signals = item.get("signals", {})
        if not isinstance(signals, Mapping) or not all(
                isinstance(v, str) and v for v in signals.values()):
            raise ScenarioError(f"{where}: signals must be a table of output variable = "
                                f"\"bus signal\", e.g. {{y = \"delta_actual\"}}")
        spec.components.append(Component(name, model, period, values, version, implementation,
                                         {str(k): v for k, v in signals.items()}))
    raw_connections = raw.get("connections", [])
    if not isinstance(raw_connections, list):
        raise ScenarioError(f"{source}: system.connections must be a list "
                            f"([[system.connections]])")
    for i, item in enumerate(raw_connections):
        where = f"{source}: system.connections[{i}]"
        if not isinstance(item, Mapping):
            raise ScenarioError(f"{where}: must be a table with from and to")
        for key in item:
            if key not in _CONNECTION_KEYS:
                raise _unknown_key(key, _CONNECTION_KEYS, where)
        ends = []
        for key in _CONNECTION_KEYS:
            text = item.get(key)
            if not isinstance(text, str) or text.count(".") < 1 or text.startswith(".") \
                    or text.endswith("."):
                raise ScenarioError(f"{where}: {key} = {text!r}: write it as "
                                    f"\"<component>.<variable>\", e.g. \"actuator.u\"")
            ends.append(text)
        spec.connections.append(Connection(*ends))
    return spec


# --- building --------------------------------------------------------------------------------

@dataclass
class _Model:
    """What a component's model offers, read before it is instantiated."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    parameters: tuple[str, ...]


def _model_variables(model: str, where: str) -> _Model:
    from models import BUILTIN_MODELS

    spec = BUILTIN_MODELS.get(model)
    if spec is not None:
        return _Model(tuple(spec.inputs), tuple(spec.outputs), tuple(spec.parameters))
    path = Path(model)
    if path.suffix.lower() != ".fmu":
        raise ScenarioError(f"{where}: unknown model {model!r}{did_you_mean(model, BUILTIN_MODELS)}; "
                            f"built-in models: {', '.join(BUILTIN_MODELS)}, or the path of an "
                            f".fmu file")
    from testbench.fmi.description import read_fmu

    md = read_fmu(path).description
    real = ("Real", "Float64")
    pick = lambda causality: tuple(v.name for v in md.modelVariables  # noqa: E731
                                   if v.causality == causality and v.type in real)
    return _Model(pick("input"), pick("output"), pick("parameter"))


def fmu_feedthrough(plant: Plant) -> dict[str, tuple[str, ...]]:
    """An FmuPlant's direct feedthrough from its ModelStructure, by bus signal name.

    An output whose dependency list is absent depends on every input (the FMI default);
    an empty list on none. Only dependencies on inputs count (states act through a step).
    """
    info = fmu_info(plant)
    if info is None:
        return {}
    variable_of = {signal: getattr(plant, "mapping", {}).get(signal, signal)
                   for signal in (*plant.inputs, *plant.outputs)}
    signal_in = {variable_of[s]: s for s in plant.inputs}
    signal_out = {variable_of[s]: s for s in plant.outputs}
    found: dict[str, tuple[str, ...]] = {}
    for unknown in info.description.outputs:
        out = signal_out.get(unknown.variable.name)
        if out is None:
            continue
        if unknown.dependencies is None:
            deps = tuple(plant.inputs)
        else:
            deps = tuple(signal_in[d.name] for d in unknown.dependencies if d.name in signal_in)
        if deps:
            found[out] = deps
    return found


def _lead_defaults(scenario: Any) -> dict[str, float]:
    lead = scenario.lead
    return {"x0": scenario.plant_parameter("x0", 0.0) + lead.gap, "y0": lead.y, "v": lead.v}


def build_system(scenario: Any, plants: list[Plant], blocks: Sequence[DiscreteBlock],
                 system: SystemSpec | None) -> list[Plant]:
    """The run's plants with the system's components added and connected.

    ``plants`` are ``runner.build_plants(scenario)`` (ego first, then the lead car, if
    any); ``blocks`` the run's blocks. The ego plant's inputs are re-pointed by the
    connections into ``plant.*``; a component publishing ``lead_x`` replaces the built-in
    lead car (closed here). Without a system, ``plants`` come back unchanged.
    """
    if system is None or (not system.components and not system.connections):
        return plants
    from models import BUILTIN_MODELS
    from testbench.config.faults import LeadBrakeFault, LeadLaneChangeFault
    from testbench.fmi.cs_plant import FmuPlant
    from testbench.assembly.plants import load_plant

    source = system.source
    plants = list(plants)
    taken = {p.name for p in plants} | {b.name for b in blocks}
    models = {}
    for c in system.components:
        where = f"{source}: component '{c.name}'"
        models[c.name] = _model_variables(c.model, where)
        for variable in c.signals:
            if variable not in models[c.name].outputs:
                raise ScenarioError(f"{where}: signals.{variable}: the model has no output "
                                    f"{variable!r}{did_you_mean(variable, models[c.name].outputs)}"
                                    f"; its outputs: {', '.join(models[c.name].outputs) or 'none'}")

    # A lead component replaces the built-in lead car.
    publishes_lead = [c for c in system.components
                      if "lead_x" in models[c.name].outputs and "lead_x" not in c.signals]
    if publishes_lead:
        builtin = [p for p in plants[1:] if p.name == "lead" and "lead_x" in p.outputs]
        if builtin:
            if any(isinstance(f, (LeadBrakeFault, LeadLaneChangeFault)) for f in scenario.faults):
                raise ScenarioError(f"{source}: component '{publishes_lead[0].name}' replaces the "
                                    f"built-in lead car, but the lead-car faults act on the "
                                    f"built-in one: remove the faults or the component")
            for p in builtin:
                plants.remove(p)
                p.close()
                taken.discard(p.name)
    for c in system.components:
        if c.name in taken:
            raise ScenarioError(f"{source}: component '{c.name}': the name is taken by a plant "
                                f"or block of the run; choose another")

    # Bus names of every writer's outputs: writer -> {output name -> bus signal}.
    writers: dict[str, dict[str, str]] = {p.name: {s: s for s in p.outputs} for p in plants}
    block_signals = {s: s for b in blocks for s in b.outputs}
    for b in blocks:
        writers[b.name] = {s: s for s in b.outputs}
    writers["controller"] = block_signals
    fixed = {s for p in plants for s in p.outputs} | set(block_signals)
    counts: dict[str, int] = {}
    for c in system.components:
        for v in models[c.name].outputs:
            if v not in c.signals:
                counts[v] = counts.get(v, 0) + 1
    owner: dict[str, str] = {s: "a plant or block" for s in fixed}
    for c in system.components:
        names = {}
        for v in models[c.name].outputs:
            if v in c.signals:
                signal = c.signals[v]
            elif v in fixed or counts[v] > 1:
                signal = f"{c.name}.{v}"
            else:
                signal = v
            if signal in owner:
                raise ScenarioError(f"{source}: component '{c.name}': output {v!r} would be bus "
                                    f"signal {signal!r}, which {owner[signal]} already writes; "
                                    f"rename it with signals = {{{v} = \"<name>\"}}")
            owner[signal] = f"component '{c.name}'"
            names[v] = signal
        writers[c.name] = names

    # Connections: target -> bus signal.
    readers: dict[str, tuple[str, ...]] = {c.name: models[c.name].inputs
                                           for c in system.components}
    plant_readers = {p.name: p for p in plants}
    feeds: dict[tuple[str, str], str] = {}
    for conn in system.connections:
        where = f"{source}: connection {conn}"
        w_name, _, w_var = conn.source.partition(".")
        if w_name not in writers:
            raise ScenarioError(f"{where}: no component, plant or block {w_name!r}"
                                f"{did_you_mean(w_name, writers)}; writers: {', '.join(writers)}")
        if w_var not in writers[w_name]:
            outs = list(writers[w_name])
            raise ScenarioError(f"{where}: {w_name!r} has no output {w_var!r}"
                                f"{did_you_mean(w_var, outs)}; its outputs: "
                                f"{', '.join(outs) or 'none'}")
        r_name, _, r_var = conn.target.partition(".")
        if r_name in readers:
            inputs = readers[r_name]
        elif r_name in plant_readers:
            inputs = plant_readers[r_name].inputs
        else:
            hint = (": blocks read bus signals by name; publish the signal under the name the "
                    "block reads with the component's signals table"
                    if r_name in writers else did_you_mean(r_name, [*readers, *plant_readers]))
            raise ScenarioError(f"{where}: cannot connect into {r_name!r}{hint}")
        if r_var not in inputs:
            raise ScenarioError(f"{where}: {r_name!r} has no input {r_var!r}"
                                f"{did_you_mean(r_var, inputs)}; its inputs: "
                                f"{', '.join(inputs) or 'none'}")
        if (r_name, r_var) in feeds:
            raise ScenarioError(f"{where}: {conn.target} is already fed by another connection; "
                                f"an input takes one connection")
        feeds[(r_name, r_var)] = writers[w_name][w_var]
    all_signals = {s for names in writers.values() for s in names.values()}

    # Existing plants: re-point connected inputs (the plant reads another bus signal); the
    # feedthrough of an FMU is read first, while its signals still match its mapping.
    for p in plants:
        if fmu_info(p) is not None and not hasattr(p, "feedthrough"):
            p.feedthrough = fmu_feedthrough(p)
        renamed = tuple(feeds.get((p.name, s), s) for s in p.inputs)
        if renamed != tuple(p.inputs):
            new_name = dict(zip(p.inputs, renamed))
            declared = getattr(p, "feedthrough", None)
            if isinstance(declared, dict):
                p.feedthrough = {o: tuple(new_name.get(i, i) for i in ins)
                                 for o, ins in declared.items()}
            p.inputs = renamed

    built: list[Plant] = []
    try:
        for c in system.components:
            where = f"{source}: component '{c.name}'"
            model = models[c.name]
            in_signals = []
            for v in model.inputs:
                signal = feeds.get((c.name, v))
                if signal is None:
                    if v not in all_signals:
                        raise ScenarioError(f"{where}: input {v!r} is not connected and no bus "
                                            f"signal has its name{did_you_mean(v, all_signals)}; "
                                            f"add [[system.connections]] with to = "
                                            f"\"{c.name}.{v}\"")
                    signal = v
                in_signals.append(signal)
            out_signals = [writers[c.name][v] for v in model.outputs]
            mapping = {s: v for s, v in zip(in_signals, model.inputs) if s != v}
            mapping.update({s: v for s, v in zip(out_signals, model.outputs) if s != v})
            parameters = dict(c.parameters)
            if c.model in _LEAD_MODELS:
                parameters = {**_lead_defaults(scenario), **parameters}
            period = c.period if c.period is not None else scenario.plant.period
            if c.model in BUILTIN_MODELS:
                plant = load_plant(c.model, parameters, mapping, period,
                                   prefer=c.implementation,
                                   fmi_version=c.fmi_version or scenario.plant.fmi_version,
                                   source=where, name=c.name, inputs=in_signals,
                                   outputs=out_signals)
            else:  # a file: FmuPlant itself, as load_plant reads no inputs as "delta"
                if c.implementation != "fmu":
                    raise ScenarioError(f"{where}: a Python twin exists only for built-in "
                                        f"models; use implementation 'fmu'")
                try:
                    plant = FmuPlant(c.model, parameters, mapping, in_signals, out_signals,
                                     period, c.name)
                except ScenarioError as error:
                    raise ScenarioError(f"{where}: {error}") from None
            built.append(plant)
        every = [*plants, *built]
        for p in every:
            if fmu_info(p) is not None and not hasattr(p, "feedthrough"):
                p.feedthrough = fmu_feedthrough(p)
        from testbench.master.feedthrough import feedthrough_order

        feedthrough_order(every)  # an algebraic loop is an error now, before the run
    except BaseException:
        for p in built:
            p.close()
        raise
    return every


def system_to_dict(system: SystemSpec) -> dict[str, Any]:
    """The ``[system]`` table of a SystemSpec (what parse_system reads back)."""
    components = []
    for c in system.components:
        item: dict[str, Any] = {"name": c.name, "model": c.model}
        if c.period is not None:
            item["period"] = c.period
        if c.parameters:
            item["parameters"] = dict(c.parameters)
        if c.fmi_version is not None:
            item["fmi_version"] = c.fmi_version
        if c.implementation != "fmu":
            item["implementation"] = c.implementation
        if c.signals:
            item["signals"] = dict(c.signals)
        components.append(item)
    return {"components": components,
            "connections": [{"from": c.source, "to": c.target} for c in system.connections]}


# --- running ---------------------------------------------------------------------------------

__all__ = ["Component", "Connection", "SystemSpec", "build_system", "fmu_feedthrough",
           "parse_system", "system_to_dict"]
