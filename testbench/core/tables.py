"""The table engine: TOML tables -> checked dataclasses, and ``--set key=value`` overrides.

Every settings dataclass of the project (scenario tables, faults, system components, a
controller's own settings) is filled through ``fill_dataclass``: unknown keys and wrong
types become ``ScenarioError``s that name the file and the field, with the nearest name.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import tomllib
import types
import typing
from pathlib import Path
from typing import Any

from testbench.core.errors import ScenarioError
from testbench.core.suggest import closest


def read_toml(path: Path, source: str) -> dict[str, Any]:
    """A TOML file's tables; one ``ScenarioError`` line naming ``source`` if it cannot be."""
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ScenarioError(f"{source}: not valid TOML: {error}") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ScenarioError(f"{source}: cannot be read: {error}") from None


def parse_value(text: str) -> Any:
    """A command-line value as TOML would read it (25, 0.3, true, "wet", [1, 2]); else text."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(data: dict[str, Any], item: str) -> None:
    """Apply one ``--set table.key=value`` to the raw scenario tables."""
    key, sep, text = item.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise ScenarioError(f"--set {item!r}: write it as key=value, e.g. --set plant.v=25")
    set_value(data, key, parse_value(text.strip()), shown=item)


def set_value(data: dict[str, Any], key: str, value: Any, shown: str | None = None) -> None:
    """Set ``table.key`` in the raw tables to ``value`` (already typed); ``shown`` is the
    ``--set`` text an error quotes (default: ``key=value`` as JSON). A number after a list
    of tables picks one of them: ``faults.0.delay`` is the first ``[[faults]]`` entry's."""
    *tables, leaf = key.split(".")
    target: Any = data
    text = shown if shown is not None else f"{key}={json.dumps(value)}"
    for depth, table in enumerate(tables):
        if isinstance(target, list):
            if not table.isdigit() or int(table) >= len(target):
                raise _list_error(text, ".".join(tables[:depth]), len(target))
            child = target[int(table)]
        else:
            child = target.setdefault(table, {})
        tables_list = isinstance(child, list) and child and all(isinstance(c, dict) for c in child)
        if tables_list and depth == len(tables) - 1:
            raise _list_error(text, ".".join(tables[: depth + 1]), len(child))
        if not tables_list and not isinstance(child, dict):
            where = ".".join(tables[: depth + 1])
            raise ScenarioError(f"--set {text!r}: '{where}' is a value, not a table")
        target = child
    target[leaf] = value


def _list_error(text: str, where: str, length: int) -> ScenarioError:
    return ScenarioError(f"--set {text!r}: '{where}' is a list of {length} table(s): pick one "
                         f"by its index, {where}.0 to {where}.{length - 1}")


@functools.cache
def _type_hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def fill_dataclass(cls: type, raw: dict[str, Any], source: str, prefix: str,
                   skip: typing.Collection[str] = ()) -> Any:
    """Build ``cls`` from a table: unknown keys and wrong types are ``ScenarioError``s."""
    hints = _type_hints(cls)
    fields = {f.name: hints[f.name] for f in dataclasses.fields(cls) if f.name not in skip}
    return cls(**check_table(fields, raw, source, prefix))


def check_table(fields: typing.Mapping[str, Any], raw: dict[str, Any], source: str,
                prefix: str) -> dict[str, Any]:
    """``fill_dataclass`` without the class: the table's values checked against ``fields``
    (name -> type hint, in the order a "valid: ..." message lists them)."""
    values = {}
    for key, value in raw.items():
        if key not in fields:
            names = list(fields)
            hint = closest(key, names)
            suggestion = f"did you mean '{prefix}{hint}'?" if hint else f"valid: {', '.join(names)}"
            raise ScenarioError(f"{source}: unknown key '{prefix}{key}': {suggestion}")
        values[key] = _coerce(value, fields[key], source, prefix + key)
    return values


def as_float(value: int | float) -> float:
    """``float(value)``, or inf for an integer beyond the float range (TOML reads integers of
    any length: ``--set duration=1`` followed by 400 zeros)."""
    try:
        return float(value)
    except OverflowError:
        return math.inf


def _coerce(value: Any, hint: Any, source: str, key: str) -> Any:
    """Check one value against a field's type hint (float takes ints; None where allowed)."""
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if type(None) in args and (value is None or value == "none"):
            return None
        rest = [a for a in args if a is not type(None)]
        errors = []
        for arg in rest:
            try:
                return _coerce(value, arg, source, key)
            except ScenarioError as error:
                errors.append(error)
        # The error of the type the value has (a NaN latency: "finite number", not "text").
        kinds = [(int, float) if arg is float else arg for arg in rest]
        raise next((e for e, kind in zip(errors, kinds)
                    if isinstance(kind, (type, tuple)) and isinstance(value, kind)), errors[0])
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"{source}: {key} = {value!r}: expected a number")
        number = as_float(value)
        if not math.isfinite(number):  # nan/inf would only fail later, mid-run, as exit 1
            raise ScenarioError(f"{source}: {key} = {value!r}: expected a finite number")
        return number
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"{source}: {key} = {value!r}: expected a whole number")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{source}: {key} = {value!r}: expected true or false")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ScenarioError(f"{source}: {key} = {value!r}: expected a text in quotes")
        return value
    if origin is list:
        if not isinstance(value, list):
            raise ScenarioError(f"{source}: {key} = {value!r}: expected a list like [0, 1]")
        return [_coerce(v, args[0], source, f"{key}[{i}]") for i, v in enumerate(value)]
    if origin is dict:
        if not isinstance(value, dict):
            raise ScenarioError(f"{source}: {key} = {value!r}: expected a table")
        return {k: _coerce(v, args[1], source, f"{key}.{k}") for k, v in value.items()}
    return value
