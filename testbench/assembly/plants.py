"""Load a plant by name or path: a built-in model's FMU (built and cached), its Python twin,
or any .fmu file (Co-Simulation or Model Exchange, ``testbench.fmi.chooser``); FMU plants
are reused across the runs of one process (``FMU_POOL``)."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path

from models import BUILTIN_MODELS
from testbench.assembly.user_code import is_class_spec
from testbench.assembly.user_plant import user_plant
from testbench.core.blocks import Plant
from testbench.core.errors import ScenarioError
from testbench.core.suggest import did_you_mean
from testbench.fmi.build import NoCompilerError, cached_fmu
from testbench.fmi.description import own_signals, read_fmu
from testbench.fmi.options import FILE_INPUTS, FILE_OUTPUTS, FmuOptions
from testbench.fmi.pool import PlantPool

FMU_POOL = PlantPool()
"""The FMU plants of this process that finished a run, for the next one."""


def load_plant(
    model_or_path: str,
    parameters: Mapping[str, float] | None = None,
    mapping: Mapping[str, str] | None = None,
    period: float = 0.01,
    prefer: str = "fmu",
    fmi_version: int = 3,
    source: str | None = None,
    name: str = "plant",
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    options: FmuOptions | None = None,
) -> Plant:
    """The plant for a built-in model name, an .fmu path or your own class (``file.py:Class``
    or ``module:Class``, built by ``testbench.assembly.user_plant``).

    A built-in name gives its cached FMU (FMI ``fmi_version``), or its Python twin when
    ``prefer="python"``, when the model has no FMU, or when there is no C compiler (then a
    one-line notice goes to stderr); keys the model lists in ``ignored_parameters`` (``l``
    for models with their own axle distances) are left out. A path gives an FMU plant.
    ``options`` says everything else at once (parameters, map, period, name, signals, the
    FMU interface and Model Exchange solver); without it, ``parameters`` .. ``outputs`` are
    its fields. Signals not given are the model's own, or delta -> x, y, theta for files.
    ``source`` (the scenario file) prefixes errors in the user's settings.
    """
    if options is None:
        options = FmuOptions(
            parameters=dict(parameters or {}), map=dict(mapping or {}), period=period,
            name=name, inputs=None if inputs is None else tuple(inputs),
            outputs=None if outputs is None else tuple(outputs))
    elif parameters or mapping or inputs is not None or outputs is not None:
        raise TypeError("load_plant: give options or parameters/mapping/inputs/outputs, "
                        "not both")
    try:
        return _load(model_or_path, options, prefer, fmi_version)
    except ScenarioError as error:
        if source:
            raise ScenarioError(f"{source}: {error}") from None
        raise


def _load(model: str, options: FmuOptions, prefer: str, fmi_version: int) -> Plant:
    if prefer not in ("fmu", "python"):
        raise ScenarioError(f"plant implementation {prefer!r}: use 'fmu' or 'python'")
    if prefer == "python" and options.interface != "auto":
        raise ScenarioError(f"plant.interface = {options.interface!r} is for FMUs; "
                            "the Python twin has none: use implementation 'fmu'")
    if _is_user_class(model):
        return user_plant(model, options)
    spec = BUILTIN_MODELS.get(model)
    if spec is None:
        path = Path(model)
        if path.suffix.lower() != ".fmu" and not path.exists():
            raise ScenarioError(f"unknown model {model!r}{did_you_mean(model, BUILTIN_MODELS)}; "
                                f"built-in models: {', '.join(BUILTIN_MODELS)}, or the path of "
                                f"an .fmu file")
        if prefer == "python":
            raise ScenarioError(f"{model}: a Python twin exists only for built-in models "
                                f"({', '.join(BUILTIN_MODELS)}); use implementation 'fmu'")
        return FMU_POOL.open(path, _file_options(path, options))

    # Keys such as l (the controllers' model length, the car outline) that this model does
    # not take: leave them to the rest of the run instead of refusing them.
    options = replace(options, parameters={k: v for k, v in options.parameters.items()
                                           if k not in spec.ignored_parameters})
    if prefer == "fmu" and spec.has_fmu:
        try:
            fmu = cached_fmu(spec.name, fmi_version)
        except NoCompilerError as error:
            print(f"testbench: {error}; using the Python twin of {spec.name} instead of its FMU",
                  file=sys.stderr)
        else:
            options = replace(options.with_default_signals(spec.inputs, spec.outputs),
                              label=f"{spec.name} (FMI {fmi_version} FMU)")
            return FMU_POOL.open(fmu, options)
    return _twin(spec, options)


def _is_user_class(model: str) -> bool:
    """``file.py:Class`` or ``module:Class`` (your own plant class), not a built-in or FMU."""
    return (model not in BUILTIN_MODELS and is_class_spec(model)
            and not model.lower().endswith((".fmu", ".ssp")))


def _file_options(path: Path, options: FmuOptions) -> FmuOptions:
    """The signals of an .fmu file not given: delta -> x, y, theta; for an FMU with no
    inputs (nothing to steer), none -> its own outputs."""
    own = own_signals(read_fmu(path)) if options.inputs is None else None
    if own is None:
        return options.with_default_signals(FILE_INPUTS, FILE_OUTPUTS)
    return options.with_default_signals(*own)


def release_plant(plant: Plant, healthy: bool = True) -> None:
    """A run is done with ``plant``: keep an FMU plant for the next run, close the rest.

    A plant whose run failed (``healthy=False``) is closed: its FMU may be in an error state.
    """
    FMU_POOL.release(plant, healthy)


def _twin(spec, options: FmuOptions) -> Plant:
    """The Python twin, its signals renamed by ``options.map`` (signal -> model variable)."""
    plant = spec.twin.from_parameters(dict(options.parameters), options.period, options.name)
    variables = (*spec.inputs, *spec.outputs)
    by_variable: dict[str, str] = {}
    for signal, variable in options.map.items():
        if variable not in variables:
            raise ScenarioError(f"{spec.name}: signal {signal!r} is mapped to {variable!r}, which "
                                f"is not a variable of the model{did_you_mean(variable, variables)}"
                                f"; its variables: {', '.join(variables)}")
        by_variable[variable] = signal
    plant.inputs = tuple(by_variable.get(v, v) for v in spec.inputs)
    plant.outputs = tuple(by_variable.get(v, v) for v in spec.outputs)
    for role, wanted, have in (("inputs", options.inputs, plant.inputs),
                               ("outputs", options.outputs, plant.outputs)):
        if wanted is not None and tuple(wanted) != have:
            raise ScenarioError(f"{spec.name}: the Python twin's {role} are {', '.join(have)}, "
                                f"not {', '.join(wanted)}; rename signals with a mapping")
    return plant
