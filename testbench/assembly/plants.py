"""Load a plant by name or path: a built-in model's FMU (built and cached), its Python twin,
or any Co-Simulation .fmu file."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

from testbench.core.blocks import Plant
from testbench.core.errors import ScenarioError
from testbench.core.suggest import did_you_mean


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
    interface: str = "auto",
    solver: str | None = None,
    solver_step: float | None = None,
    rtol: float | None = None,
) -> Plant:
    """The plant for a built-in model name or an .fmu path.

    A built-in name gives its cached FMU (FMI ``fmi_version``), or its Python twin when
    ``prefer="python"``, when the model has no FMU, or when there is no C compiler (then a
    one-line notice goes to stderr); keys the model lists in ``ignored_parameters`` (``l``
    for models with their own axle distances) are left out. A path gives an ``FmuPlant``.
    ``inputs`` / ``outputs`` (testbench signals) default to the model's own, or to
    delta -> x, y, theta for files. ``interface`` picks Co-Simulation or Model Exchange
    (``auto``: CS when the FMU has it); ``solver``, ``solver_step`` and ``rtol`` set the
    master's integrator for Model Exchange. ``source`` (the scenario file) prefixes errors
    in the user's settings.
    """
    fmu_options = {"interface": interface, "solver": solver, "solver_step": solver_step,
                   "rtol": rtol}
    try:
        return _load(model_or_path, dict(parameters or {}), dict(mapping or {}), period, prefer,
                     fmi_version, name, inputs, outputs, fmu_options)
    except ScenarioError as error:
        if source:
            raise ScenarioError(f"{source}: {error}") from None
        raise


def _load(model: str, parameters: dict[str, float], mapping: dict[str, str], period: float,
          prefer: str, fmi_version: int, name: str, inputs: Sequence[str] | None,
          outputs: Sequence[str] | None, fmu_options: dict) -> Plant:
    from models import BUILTIN_MODELS

    if prefer not in ("fmu", "python"):
        raise ScenarioError(f"plant implementation {prefer!r}: use 'fmu' or 'python'")
    if prefer == "python" and fmu_options["interface"] != "auto":
        raise ScenarioError(f"plant.interface = {fmu_options['interface']!r} is for FMUs; "
                            "the Python twin has none: use implementation 'fmu'")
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
        return _open_fmu(path, parameters, mapping, inputs or ("delta",),
                         outputs or ("x", "y", "theta"), period, name, fmu_options)

    # Keys such as l (the controllers' model length, the car outline) that this model does
    # not take: leave them to the rest of the run instead of refusing them.
    parameters = {k: v for k, v in parameters.items() if k not in spec.ignored_parameters}
    if prefer == "fmu" and spec.has_fmu:
        from testbench.fmi.build import NoCompilerError, cached_fmu

        try:
            fmu = cached_fmu(spec.name, fmi_version)
        except NoCompilerError as error:
            print(f"testbench: {error}; using the Python twin of {spec.name} instead of its FMU",
                  file=sys.stderr)
        else:
            return _open_fmu(fmu, parameters, mapping, inputs or spec.inputs,
                             outputs or spec.outputs, period, name, fmu_options,
                             label=f"{spec.name} (FMI {fmi_version} FMU)")
    return _twin(spec, parameters, mapping, period, name, inputs, outputs)


_IDLE: dict[tuple, list[Plant]] = {}
"""FMU plants that finished a run, by everything they were opened with but parameters."""


def _open_fmu(path: Path, parameters: dict[str, float], mapping: dict[str, str],
              inputs: Sequence[str], outputs: Sequence[str], period: float, name: str,
              fmu_options: dict, label: str | None = None) -> Plant:
    """An FMU plant: an idle one opened the same way before (new parameters, reset by the
    run), else a new one. Loading and instantiating an FMU costs milliseconds; a reset costs
    microseconds, and sweeps and studies run the same FMU many times in one process."""
    from testbench.fmi.me_plant import open_fmu_plant

    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        stat = None
    key = (str(path.resolve()), stat and (stat.st_mtime_ns, stat.st_size),
           tuple(sorted(mapping.items())), tuple(inputs), tuple(outputs), period, name, label,
           tuple(sorted(fmu_options.items())))
    idle = _IDLE.get(key)
    if stat is not None and idle:
        plant = idle.pop()
        try:
            plant.set_parameters(parameters)
        except ScenarioError:
            plant.close()
            raise
        return plant
    plant = open_fmu_plant(path, parameters, mapping, inputs, outputs, period, name,
                           **fmu_options, label=label)
    plant._reuse_key = key
    return plant


def release_plant(plant: Plant, healthy: bool = True) -> None:
    """A run is done with ``plant``: keep an FMU plant for the next run, close the rest.

    A plant whose run failed (``healthy=False``) is closed: its FMU may be in an error state.
    """
    key = getattr(plant, "_reuse_key", None)
    rewired = key is not None and (tuple(plant.inputs), tuple(plant.outputs)) != key[3:5]
    if key is None or not healthy or rewired:  # rewired: a system re-pointed its signals
        plant.close()
        return
    _IDLE.setdefault(key, []).append(plant)


def _twin(spec, parameters: dict[str, float], mapping: dict[str, str], period: float, name: str,
          inputs: Sequence[str] | None, outputs: Sequence[str] | None) -> Plant:
    """The Python twin, its signals renamed by ``mapping`` (signal -> model variable)."""
    plant = spec.twin.from_parameters(parameters, period, name)
    variables = (*spec.inputs, *spec.outputs)
    by_variable: dict[str, str] = {}
    for signal, variable in mapping.items():
        if variable not in variables:
            raise ScenarioError(f"{spec.name}: signal {signal!r} is mapped to {variable!r}, which "
                                f"is not a variable of the model{did_you_mean(variable, variables)}"
                                f"; its variables: {', '.join(variables)}")
        by_variable[variable] = signal
    plant.inputs = tuple(by_variable.get(v, v) for v in spec.inputs)
    plant.outputs = tuple(by_variable.get(v, v) for v in spec.outputs)
    for role, wanted, have in (("inputs", inputs, plant.inputs), ("outputs", outputs, plant.outputs)):
        if wanted is not None and tuple(wanted) != have:
            raise ScenarioError(f"{spec.name}: the Python twin's {role} are {', '.join(have)}, "
                                f"not {', '.join(wanted)}; rename signals with a mapping")
    return plant
