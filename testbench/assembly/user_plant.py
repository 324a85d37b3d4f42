"""Your own plant class, named ``path/to/file.py:ClassName`` or ``package.module:ClassName``.

The class satisfies ``testbench.core.blocks.Plant`` (``inputs``, ``outputs``, ``reset``,
``set_inputs``, ``do_step``, ``get_outputs``; ``close`` and ``feedthrough`` optional). The
``[plant]`` keys that are not the testbench's own (``v``, ``l``, ``y0``, ...) are its
parameters, handed over as ``Class.from_parameters(parameters, period, name)`` when the
class has that classmethod (as the built-in twins do), else as keywords:
``Class(period=period, name=name, **parameters)`` (``period`` and ``name`` only if the
constructor takes them). An unknown parameter is refused with the ones it takes.
"""

from __future__ import annotations

import inspect

from testbench.assembly.user_code import load_class
from testbench.core.blocks import Plant
from testbench.core.errors import ModelError, ScenarioError, TestbenchError
from testbench.core.suggest import unknown_parameters
from testbench.fmi.options import FmuOptions

_NEEDS = ("name", "period", "inputs", "outputs", "reset", "set_inputs", "do_step",
          "get_outputs")


def user_plant(spec: str, options: FmuOptions) -> Plant:
    """The plant of your own class ``spec``, built with ``options``' parameters and period."""
    cls = load_class(spec, "plant")
    where = f"plant {spec!r}"
    if options.map:
        raise ScenarioError(f"{where}: plant.map renames FMU variables; a plant class names "
                            "its own signals (its inputs and outputs): drop plant.map")
    if options.interface != "auto":
        raise ScenarioError(f"{where}: plant.interface = {options.interface!r} is for FMUs; "
                            "drop it for a plant class")
    parameters = dict(options.parameters)
    try:
        if hasattr(cls, "from_parameters"):
            plant = cls.from_parameters(parameters, options.period, options.name)
        else:
            plant = cls(**_keywords(cls, parameters, options, where))
    except TestbenchError:
        raise
    except Exception as error:  # noqa: BLE001 - the user's constructor may raise anything
        raise ModelError(f"{where}: {cls.__name__}(...) raised {type(error).__name__}: "
                         f"{error}; fix the class or its [plant] parameters") from error
    _complete(plant, cls, options, where)
    return plant


def _keywords(cls: type, parameters: dict[str, float], options: FmuOptions,
              where: str) -> dict[str, object]:
    """The constructor's keywords: the parameters, and period and name if it takes them."""
    accepted = inspect.signature(cls).parameters
    takes_any = any(p.kind is p.VAR_KEYWORD for p in accepted.values())
    known = [n for n, p in accepted.items() if n not in ("period", "name")
             and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)]
    problem = None if takes_any else unknown_parameters(parameters, known, where)
    if problem:
        raise ScenarioError(problem)
    keywords: dict[str, object] = dict(parameters)
    for key in ("period", "name"):
        if key in accepted or takes_any:
            keywords[key] = getattr(options, key)
    return keywords


def _complete(plant: object, cls: type, options: FmuOptions, where: str) -> None:
    """Name and period from the options where the class sets none; the protocol checked."""
    if not hasattr(plant, "name"):
        plant.name = options.name
    if not hasattr(plant, "period"):
        plant.period = options.period
    if not hasattr(plant, "close"):
        plant.close = lambda: None
    missing = [member for member in _NEEDS if not hasattr(plant, member)]
    if missing:
        raise ModelError(f"{where}: {cls.__name__} has no {', '.join(missing)}; a plant needs "
                         "inputs, outputs, reset(), set_inputs(values), do_step(t, dt), "
                         "get_outputs() (testbench.core.blocks.Plant)")
    for role, wanted in (("inputs", options.inputs), ("outputs", options.outputs)):
        have = getattr(plant, role)
        if not (isinstance(have, (tuple, list)) and all(isinstance(s, str) for s in have)):
            raise ModelError(f"{where}: {cls.__name__}.{role} = {have!r}: must be a tuple of "
                             "signal names, e.g. ('x', 'y', 'theta')")
        setattr(plant, role, tuple(have))
        if wanted is not None and tuple(wanted) != tuple(have):
            raise ScenarioError(f"{where}: its {role} are {', '.join(have)}, not "
                                f"{', '.join(wanted)}")
