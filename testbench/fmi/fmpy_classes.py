"""fmpy's FMU classes, their library's functions declared without ``inspect``.

fmpy's ``_FMU._loadFunctions`` gives each FMI function of the loaded library its argument
names, argtypes and restype, taken from the Python method of the same name through
``inspect.getmembers`` and ``inspect.signature``: 75 signatures at every instantiation,
~3 ms of a run's start. The same declarations are read here from each method's code and
annotations (fmpy evaluates its annotations: they are the ctypes types themselves), once
per class and process, by fmpy's own rules (the first type of a union; ``bytes`` is a C
string, ``int`` a status). ``tests/test_fmu_plant.py`` holds them equal to fmpy's for every
class, so an fmpy whose methods are written otherwise fails there, not in a run.
"""

from __future__ import annotations

import ctypes
import functools
import types
import typing
from typing import Any

from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

Declaration = tuple[str, tuple[str, ...], tuple[Any, ...], Any]
"""An FMI function: name, argument names, argtypes, restype."""


@functools.cache
def declarations(cls: type, prefix: str) -> tuple[Declaration, ...]:
    """The FMI functions of an fmpy class (its methods named ``prefix...``), declared as
    fmpy's ``_loadFunctions`` declares them."""
    found = []
    for name in sorted(dir(cls)):
        if not name.startswith(prefix):
            continue
        method = getattr(cls, name)
        code = method.__code__
        names = code.co_varnames[1:code.co_argcount]  # after self
        annotations = method.__annotations__
        argtypes = tuple(typing.get_args(a)[0] if isinstance(a, types.UnionType) else a
                         for a in (annotations[n] for n in names))
        restype = annotations["return"]
        restype = {bytes: ctypes.c_char_p, int: ctypes.c_int}.get(restype, restype)
        found.append((name, names, argtypes, restype))
    return tuple(found)


class _Declared:
    """Mixin: ``_loadFunctions`` from ``declarations`` (``_PREFIX``: fmi2 or fmi3)."""

    _PREFIX = ""
    dll: Any
    _functions: dict[str, Any]

    def _loadFunctions(self) -> None:
        for name, names, argtypes, restype in declarations(type(self), self._PREFIX):
            function = getattr(self.dll, name)
            function.argnames = list(names)
            function.argtypes = list(argtypes)
            function.restype = restype
            self._functions[name] = function


class Fmi2Slave(_Declared, FMU2Slave):
    _PREFIX = "fmi2"


class Fmi2Model(_Declared, FMU2Model):
    _PREFIX = "fmi2"


class Fmi3Slave(_Declared, FMU3Slave):
    _PREFIX = "fmi3"


class Fmi3Model(_Declared, FMU3Model):
    _PREFIX = "fmi3"


__all__ = ["Fmi2Model", "Fmi2Slave", "Fmi3Model", "Fmi3Slave", "declarations"]
