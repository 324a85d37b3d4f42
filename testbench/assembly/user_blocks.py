"""Your own controller as blocks of a run: the class loaded, its settings table, its block.

The contract (``testbench.core.blocks.DiscreteBlock``; ``testbench.core.controller`` is an
optional base that fulfils the chores): the class declares ``inputs`` and ``outputs`` (bus
signals) and, if it has settings, ``settings_type`` (a dataclass, subclass of
``testbench.core.settings.PeriodicSettings``) and ``settings_table`` (its scenario table;
default the class name in lower case). It is built as ``Class(settings)`` (``Class()``
without settings); the instance has ``period`` (default: ``settings.call_period``),
``name`` (default: the table), ``reset()``, ``step(t, inputs) -> outputs`` and, optionally,
``diagnostics``. A controller that reads ``y_ref`` gets the reference block the PID gets.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from typing import TYPE_CHECKING

from testbench.assembly.user_code import entry_points, is_class_spec, load_class, load_entry_point
from testbench.core.blocks import DiscreteBlock
from testbench.core.errors import ScenarioError
from testbench.core.settings import PeriodicSettings
from testbench.core.tables import fill_dataclass
from testbench.config.scenario import Scenario

if TYPE_CHECKING:
    from importlib import metadata

WHAT = "controller"
"""How errors name what the user gave (``--ctrl`` or the scenario's ``controller``)."""

_TAKEN = {f.name for f in dataclasses.fields(Scenario)} | {"faults", "system", "open_loop"}
"""Names a settings table cannot have: the scenario's own keys and tables."""
_NEEDS = ("inputs", "outputs", "period", "name", "reset", "step")


@functools.cache
def installed() -> dict[str, metadata.EntryPoint]:
    """The controllers of installed packages (entry-point group ``testbench.controllers``)."""
    return entry_points()


def controller_class(name: str) -> type:
    """The class of your own controller ``name`` (a file, a module or an entry point)."""
    if is_class_spec(name):
        cls = load_class(name, WHAT)
    else:
        cls = load_entry_point(installed()[name], WHAT)
    _settings_of(cls, name)  # a wrong declaration is refused before any scenario is read
    return cls


def controller_tables(name: str) -> dict[str, type]:
    """``{table: settings dataclass}`` of controller ``name``; ``{}`` without settings."""
    table, settings_type = _settings_of(controller_class(name), name)
    return {} if settings_type is None else {table: settings_type}


def user_blocks(name: str, scenario: Scenario,
                reference: Callable[[float], DiscreteBlock]) -> list[DiscreteBlock]:
    """The blocks of a run with your own controller ``name``; ``reference(period)`` makes
    the block that writes ``y_ref``, put before a controller that reads it."""
    cls = controller_class(name)
    table, settings_type = _settings_of(cls, name)
    where = f"{scenario.source}: {WHAT} {name!r}"
    try:
        if settings_type is None:
            block = cls()
        else:
            settings = scenario.controller_settings.get(table)
            if settings is None:  # a scenario loaded without its tables: the defaults
                settings = fill_dataclass(settings_type, {}, scenario.source, f"{table}.")
            block = cls(settings)
    except ScenarioError as error:
        raise ScenarioError(f"{where}: {error}") from None
    except Exception as error:  # noqa: BLE001 - the user's constructor may raise anything
        raise ScenarioError(f"{where}: {cls.__name__}(...) raised {type(error).__name__}: "
                            f"{error}; fix the class (testbench --debug shows the "
                            "traceback)") from error
    _complete(block, cls, table, settings_type, where)
    if "y_ref" in block.inputs and "y_ref" not in block.outputs:
        return [reference(block.period), block]
    return [block]


def _settings_of(cls: type, name: str) -> tuple[str, type | None]:
    """The class's settings table and dataclass, checked."""
    settings_type = getattr(cls, "settings_type", None)
    table = getattr(cls, "settings_table", None) or cls.__name__.lower()
    where = f"{WHAT} {name!r}: {cls.__name__}"
    if settings_type is None:
        return table, None
    if not (isinstance(settings_type, type) and dataclasses.is_dataclass(settings_type)):
        raise ScenarioError(f"{where}.settings_type = {settings_type!r}: must be a dataclass "
                            "(a subclass of testbench.core.settings.PeriodicSettings)")
    if not isinstance(table, str) or not table.isidentifier() or table in _TAKEN:
        raise ScenarioError(f"{where}.settings_table = {table!r}: must be a name that is not "
                            f"one of the scenario's own ({', '.join(sorted(_TAKEN))})")
    return table, settings_type


def _complete(block: object, cls: type, table: str, settings_type: type | None,
              where: str) -> None:
    """Fill what the protocol lets a class leave out; refuse what it cannot."""
    settings = getattr(block, "settings", None)
    if not hasattr(block, "period") and isinstance(settings, PeriodicSettings):
        block.period = settings.call_period
    if not hasattr(block, "name"):
        block.name = table
    if not hasattr(block, "diagnostics"):
        block.diagnostics = None
    missing = [member for member in _NEEDS if not hasattr(block, member)]
    if missing:
        raise ScenarioError(f"{where}: {cls.__name__} has no {', '.join(missing)}; a "
                            "controller needs inputs, outputs, period, name, reset() and "
                            "step(t, inputs) (testbench.core.blocks.DiscreteBlock)")
    for role in ("inputs", "outputs"):
        value = getattr(block, role)
        if not (isinstance(value, (tuple, list)) and all(isinstance(s, str) for s in value)):
            raise ScenarioError(f"{where}: {cls.__name__}.{role} = {value!r}: must be a tuple "
                                "of signal names, e.g. ('y', 'y_ref')")
        setattr(block, role, tuple(value))
    if not isinstance(block.period, (int, float)) or isinstance(block.period, bool):
        raise ScenarioError(f"{where}: {cls.__name__}.period = {block.period!r}: must be "
                            "seconds, a whole multiple of the base step")
    if block.name == "reference":
        raise ScenarioError(f"{where}: the block name 'reference' is the reference block's; "
                            f"give {cls.__name__} another name")
