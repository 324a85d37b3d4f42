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
goes into the wiring the master takes, which uses it to pass values through such plants
within a tick and to refuse algebraic loops before the run.

What it builds. Plants stay as they were built: each connection into a plant or component
input becomes a ``PlantConnection`` of the master's ``Wiring`` (a component's inputs keep its
model's variable names). The table itself is read by ``testbench.config.system``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from models import BUILTIN_MODELS
from testbench.config.system import LEAD_MODELS, Component, SystemSpec, lead_defaults
from testbench.core.blocks import DiscreteBlock, Plant
from testbench.core.errors import ScenarioError
from testbench.core.suggest import did_you_mean
from testbench.assembly.plants import load_plant
from testbench.fmi.cs_plant import FmuPlant
from testbench.fmi.description import read_fmu
from testbench.fmi.protocol import fmu_info
from testbench.master.connections import PlantConnection, Wiring
from testbench.master.feedthrough import feedthrough_order

Input = tuple[str, str]
"""(plant or component name, input name)."""


@dataclass
class _Model:
    """What a component's model offers, read before it is instantiated."""

    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    parameters: tuple[str, ...]


def build_system(scenario: Any, plants: list[Plant], blocks: Sequence[DiscreteBlock],
                 system: SystemSpec | None) -> tuple[list[Plant], Wiring]:
    """The run's plants with the system's components added, and how they are wired.

    ``plants`` are ``runner.build_plants(scenario)`` (ego first, then the lead car, if
    any); ``blocks`` the run's blocks. The connections into ``plant.*`` and into the
    components come back as the master's ``Wiring``, the plants unchanged; a component
    publishing ``lead_x`` replaces the built-in lead car (closed here). Without a system,
    ``plants`` come back as they are, wired by name, with the FMUs' direct feedthrough
    (the ego plant's ModelStructure holds with or without a ``[system]`` table).
    """
    if system is None or (not system.components and not system.connections):
        return plants, Wiring((), _declared_feedthrough(plants))
    models = _component_models(system)
    plants = _replace_builtin_lead(scenario, plants, system, models)
    _check_names_free(system, plants, blocks)
    writers = _writer_signals(system, plants, blocks, models)
    feeds = _connection_signals(system, plants, writers, models)
    built: list[Plant] = []
    try:
        for c in system.components:
            _check_inputs_fed(c, models[c.name], feeds, writers, system.source)
            built.append(_build_component(scenario, c, models[c.name], writers[c.name],
                                          system.source))
        every = [*plants, *built]
        wiring = Wiring([PlantConnection(signal, name, variable)
                         for (name, variable), signal in feeds.items()],
                        _declared_feedthrough(every))
        feedthrough_order(every, wiring)  # an algebraic loop is an error now, before the run
    except BaseException:
        for p in built:
            p.close()
        raise
    return every, wiring


def _model_variables(model: str, where: str) -> _Model:
    spec = BUILTIN_MODELS.get(model)
    if spec is not None:
        return _Model(tuple(spec.inputs), tuple(spec.outputs), tuple(spec.parameters))
    path = Path(model)
    if path.suffix.lower() != ".fmu":
        raise ScenarioError(f"{where}: unknown model {model!r}{did_you_mean(model, BUILTIN_MODELS)}; "
                            f"built-in models: {', '.join(BUILTIN_MODELS)}, or the path of an "
                            f".fmu file")
    md = read_fmu(path).description
    real = ("Real", "Float64")
    pick = lambda causality: tuple(v.name for v in md.modelVariables  # noqa: E731
                                   if v.causality == causality and v.type in real)
    return _Model(pick("input"), pick("output"), pick("parameter"))


def _component_models(system: SystemSpec) -> dict[str, _Model]:
    """Step 1: each component's model variables; its ``signals`` must name outputs."""
    models = {}
    for c in system.components:
        where = f"{system.source}: component '{c.name}'"
        model = models[c.name] = _model_variables(c.model, where)
        for variable in c.signals:
            if variable not in model.outputs:
                raise ScenarioError(f"{where}: signals.{variable}: the model has no output "
                                    f"{variable!r}{did_you_mean(variable, model.outputs)}"
                                    f"; its outputs: {', '.join(model.outputs) or 'none'}")
    return models


def _replace_builtin_lead(scenario: Any, plants: list[Plant], system: SystemSpec,
                          models: dict[str, _Model]) -> list[Plant]:
    """Step 2: without the built-in lead car (closed) when a component publishes lead_x."""
    publishes_lead = [c for c in system.components
                      if "lead_x" in models[c.name].outputs and "lead_x" not in c.signals]
    builtin = [p for p in plants[1:] if p.name == "lead" and "lead_x" in p.outputs]
    if not publishes_lead or not builtin:
        return list(plants)
    if scenario.lead.manoeuvres.any:
        raise ScenarioError(f"{system.source}: component '{publishes_lead[0].name}' replaces the "
                            f"built-in lead car, but the lead-car faults act on the "
                            f"built-in one: remove the faults or the component")
    for p in builtin:
        p.close()
    return [p for p in plants if all(p is not q for q in builtin)]


def _check_names_free(system: SystemSpec, plants: Sequence[Plant],
                      blocks: Sequence[DiscreteBlock]) -> None:
    """Step 3: no component takes the name of a plant or block of the run."""
    taken = {p.name for p in plants} | {b.name for b in blocks}
    for c in system.components:
        if c.name in taken:
            raise ScenarioError(f"{system.source}: component '{c.name}': the name is taken by a "
                                f"plant or block of the run; choose another")


def _writer_signals(system: SystemSpec, plants: Sequence[Plant],
                    blocks: Sequence[DiscreteBlock], models: dict[str, _Model]
                    ) -> dict[str, dict[str, str]]:
    """Step 4: writer -> {output name -> bus signal}, for plants, blocks, ``controller``
    (every block's outputs) and components (variable name unless taken, see the module)."""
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
                raise ScenarioError(f"{system.source}: component '{c.name}': output {v!r} would "
                                    f"be bus signal {signal!r}, which {owner[signal]} already "
                                    f"writes; rename it with signals = {{{v} = \"<name>\"}}")
            owner[signal] = f"component '{c.name}'"
            names[v] = signal
        writers[c.name] = names
    return writers


def _connection_signals(system: SystemSpec, plants: Sequence[Plant],
                        writers: dict[str, dict[str, str]], models: dict[str, _Model]
                        ) -> dict[Input, str]:
    """Step 5: each connection's target input -> the bus signal that feeds it."""
    readers: dict[str, tuple[str, ...]] = {p.name: tuple(p.inputs) for p in plants}
    readers.update({c.name: models[c.name].inputs for c in system.components})
    feeds: dict[Input, str] = {}
    for conn in system.connections:
        where = f"{system.source}: connection {conn}"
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
        inputs = readers.get(r_name)
        if inputs is None:
            hint = (": blocks read bus signals by name; publish the signal under the name the "
                    "block reads with the component's signals table"
                    if r_name in writers else did_you_mean(r_name, _reader_names(system, plants)))
            raise ScenarioError(f"{where}: cannot connect into {r_name!r}{hint}")
        if r_var not in inputs:
            raise ScenarioError(f"{where}: {r_name!r} has no input {r_var!r}"
                                f"{did_you_mean(r_var, inputs)}; its inputs: "
                                f"{', '.join(inputs) or 'none'}")
        if (r_name, r_var) in feeds:
            raise ScenarioError(f"{where}: {conn.target} is already fed by another connection; "
                                f"an input takes one connection")
        feeds[(r_name, r_var)] = writers[w_name][w_var]
    return feeds


def _reader_names(system: SystemSpec, plants: Sequence[Plant]) -> list[str]:
    """Components first, then plants: the order the suggestions are taken from."""
    return [*(c.name for c in system.components), *(p.name for p in plants)]


def _check_inputs_fed(c: Component, model: _Model, feeds: dict[Input, str],
                      writers: dict[str, dict[str, str]], source: str) -> None:
    """An input without a connection reads the bus signal of its name: there must be one."""
    all_signals = {s for names in writers.values() for s in names.values()}
    for v in model.inputs:
        if (c.name, v) not in feeds and v not in all_signals:
            raise ScenarioError(f"{source}: component '{c.name}': input {v!r} is not connected "
                                f"and no bus signal has its name{did_you_mean(v, all_signals)}; "
                                f"add [[system.connections]] with to = \"{c.name}.{v}\"")


def _build_component(scenario: Any, c: Component, model: _Model, signals: dict[str, str],
                     source: str) -> Plant:
    """Step 6: the component's plant, inputs by its model's names, outputs by bus signal."""
    where = f"{source}: component '{c.name}'"
    out_signals = [signals[v] for v in model.outputs]
    mapping = {s: v for s, v in zip(out_signals, model.outputs) if s != v}
    parameters = dict(c.parameters)
    if c.model in LEAD_MODELS:
        parameters = {**lead_defaults(scenario), **parameters}
    period = c.period if c.period is not None else scenario.plant.period
    if c.model in BUILTIN_MODELS:
        return load_plant(c.model, parameters, mapping, period, prefer=c.implementation,
                          fmi_version=c.fmi_version or scenario.plant.fmi_version,
                          source=where, name=c.name, inputs=model.inputs, outputs=out_signals)
    # a file: FmuPlant itself, as load_plant reads no inputs as "delta"
    if c.implementation != "fmu":
        raise ScenarioError(f"{where}: a Python twin exists only for built-in "
                            f"models; use implementation 'fmu'")
    try:
        return FmuPlant(c.model, parameters, mapping, model.inputs, out_signals, period, c.name)
    except ScenarioError as error:
        raise ScenarioError(f"{where}: {error}") from None


def _declared_feedthrough(plants: Sequence[Plant]) -> dict[str, dict[str, tuple[str, ...]]]:
    """Step 7: the FMUs' feedthrough from their ModelStructure, for the wiring (a plant's
    own ``feedthrough`` attribute, where it has one, is left to say it)."""
    declared = {}
    for p in plants:
        if fmu_info(p) is not None and not hasattr(p, "feedthrough"):
            declared[p.name] = fmu_feedthrough(p)
    return declared


def fmu_feedthrough(plant: Plant) -> dict[str, tuple[str, ...]]:
    """An FmuPlant's direct feedthrough from its ModelStructure, by the plant's own signal names.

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


__all__ = ["build_system", "fmu_feedthrough"]
