"""The FMI functions the plants call, Co-Simulation and Model Exchange, FMI 2 and 3, declared
once (as fmpy's ``fmi2.py`` declares its own), and the one status rule.

``FmiBinding`` looks every function of one interface up in a loaded FMU library as a bare
ctypes function object: no argtypes, so a call with prebuilt ctypes arguments converts
nothing (fmpy's own function objects convert every argument; a Co-Simulation step costs
about 2-5 us this way instead of 5-12 us). The argtypes of the table are given to
``typed`` copies, for callers whose pointers arrive as Python ints (CVODE's callbacks).
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from typing import Any

from fmpy.fmi2 import fmi2EventInfo

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")


def status_name(status: int) -> str:
    """The FMI word for a status (``ok``, ``warning``, ``discard``, ``error``, ...); a
    status above 1 (warning) is a failed call."""
    return _STATUS[status] if 0 <= status < len(_STATUS) else f"status {status}"


_P, _D, _N = ctypes.c_void_p, ctypes.c_double, ctypes.c_size_t
_INT, _BOOL = ctypes.c_int, ctypes.c_bool  # fmi2Boolean is an int, fmi3Boolean a bool

_FUNCTIONS: dict[str, tuple[str, tuple[str, tuple], tuple[str, tuple]]] = {
    # key: (interfaces, (FMI 2 name, argtypes), (FMI 3 name, argtypes)); every one returns
    # a status.
    "set_real": ("cs me", ("fmi2SetReal", (_P, _P, _N, _P)),
                 ("fmi3SetFloat64", (_P, _P, _N, _P, _N))),
    "get_real": ("cs me", ("fmi2GetReal", (_P, _P, _N, _P)),
                 ("fmi3GetFloat64", (_P, _P, _N, _P, _N))),
    "reset": ("cs me", ("fmi2Reset", (_P,)), ("fmi3Reset", (_P,))),
    "do_step": ("cs", ("fmi2DoStep", (_P, _D, _D, _INT)),
                ("fmi3DoStep", (_P, _D, _D, _BOOL, _P, _P, _P, _P))),
    "set_time": ("me", ("fmi2SetTime", (_P, _D)), ("fmi3SetTime", (_P, _D))),
    "set_x": ("me", ("fmi2SetContinuousStates", (_P, _P, _N)),
              ("fmi3SetContinuousStates", (_P, _P, _N))),
    "get_dx": ("me", ("fmi2GetDerivatives", (_P, _P, _N)),
               ("fmi3GetContinuousStateDerivatives", (_P, _P, _N))),
    "get_z": ("me", ("fmi2GetEventIndicators", (_P, _P, _N)),
              ("fmi3GetEventIndicators", (_P, _P, _N))),
    "get_x": ("me", ("fmi2GetContinuousStates", (_P, _P, _N)),
              ("fmi3GetContinuousStates", (_P, _P, _N))),
    "get_nominals": ("me", ("fmi2GetNominalsOfContinuousStates", (_P, _P, _N)),
                     ("fmi3GetNominalsOfContinuousStates", (_P, _P, _N))),
    "completed": ("me", ("fmi2CompletedIntegratorStep", (_P, _INT, _P, _P)),
                  ("fmi3CompletedIntegratorStep", (_P, _BOOL, _P, _P))),
    "enter_event": ("me", ("fmi2EnterEventMode", (_P,)), ("fmi3EnterEventMode", (_P,))),
    "update": ("me", ("fmi2NewDiscreteStates", (_P, _P)),
               ("fmi3UpdateDiscreteStates", (_P, _P, _P, _P, _P, _P, _P))),
    "enter_ct": ("me", ("fmi2EnterContinuousTimeMode", (_P,)),
                 ("fmi3EnterContinuousTimeMode", (_P,))),
}


class FmiBinding:
    """The functions of interface ``interface`` (``"cs"`` or ``"me"``) of one FMU instance
    (an fmpy FMU2Slave / FMU3Slave / FMU2Model / FMU3Model, instantiated): attributes named
    by the table's keys (``set_real``, ``do_step``, ``get_dx``, ...), each called with the
    component ``c`` first; ``names`` gives each key's FMI function name for messages."""

    def __init__(self, instance: Any, v3: bool, interface: str) -> None:
        self.v3 = v3
        self.c = ctypes.c_void_p(instance.component)
        self.component: int = instance.component
        """The instance as an int, for ``typed`` functions."""
        self._dll = instance.dll
        self.names: dict[str, str] = {}
        self._argtypes: dict[str, tuple] = {}
        for key, (interfaces, fmi2, fmi3) in _FUNCTIONS.items():
            if interface in interfaces.split():
                name, argtypes = fmi3 if v3 else fmi2
                setattr(self, key, self._function(name))
                self.names[key] = name
                self._argtypes[key] = argtypes

    def _function(self, name: str) -> Any:
        fn = self._dll._FuncPtr((name, self._dll))
        fn.restype = ctypes.c_int
        return fn

    def typed(self, key: str) -> Any:
        """A fresh function object for ``key`` with the table's argtypes (pointers may be ints)."""
        fn = self._function(self.names[key])
        fn.argtypes = self._argtypes[key]
        return fn


def discrete_update_arguments(v3: bool) -> tuple[tuple[ctypes.c_void_p, ...],
                                                 Callable[[], tuple]]:
    """The prebuilt out-arguments of newDiscreteStates (FMI 2: an fmi2EventInfo) or
    updateDiscreteStates (FMI 3: five booleans and a time), and a reader of what the call
    put there: (needed, terminate, nominals changed, values changed, next event time
    defined, next event time)."""
    if v3:
        flags = tuple(ctypes.c_bool() for _ in range(5))
        next_time = ctypes.c_double()
        pointers = tuple(ctypes.c_void_p(ctypes.addressof(f)) for f in (*flags, next_time))

        def read3() -> tuple:
            return (flags[0].value, flags[1].value, flags[2].value, flags[3].value,
                    flags[4].value, next_time.value)

        return pointers, read3
    info = fmi2EventInfo()

    def read2() -> tuple:
        return (bool(info.newDiscreteStatesNeeded), bool(info.terminateSimulation),
                bool(info.nominalsOfContinuousStatesChanged),
                bool(info.valuesOfContinuousStatesChanged), bool(info.nextEventTimeDefined),
                info.nextEventTime)

    return (ctypes.c_void_p(ctypes.addressof(info)),), read2
