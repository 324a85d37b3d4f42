"""Where an FMU instance's log messages go: a bounded deque of (status, category, text).

fmpy formats FMI 2 log messages (a printf format plus varargs) in a small C proxy that keeps
the Python logger in ONE global. A per-instance Python callback there could be freed while
still referenced, so every FMI 2 instance shares one immortal dispatcher and is told apart
by its componentEnvironment. Messages of FMUs that are not ours (fmpy's own default
callbacks also go through the proxy) are printed the way fmpy prints them. FMI 3 has no
varargs: each instance gets its own callback.
"""

from __future__ import annotations

import collections
import ctypes
import itertools
from collections.abc import Callable
from typing import Any

from fmpy import calloc, free
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.logging import addLoggerProxy

from testbench.fmi.binding import status_name

Messages = collections.deque
"""(status, category, text) of an instance's recent messages."""

_FMI2_SINKS: dict[int, Messages] = {}
_FMI2_KEYS = itertools.count(1)


def _decode(text: bytes | None) -> str:
    return (text or b"").decode("utf-8", "replace")


def _fmi2_dispatch(environment: Any, instance_name: bytes, status: int, category: bytes,
                   message: bytes) -> None:
    sink = _FMI2_SINKS.get(environment or 0)
    text = _decode(message)
    if sink is None:
        print(f"[{status_name(status).upper()}] {text}")
    else:
        sink.append((status, _decode(category), text))


_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_fmi2_dispatch)
"""Immortal: the C proxy may call it for as long as the process runs."""


def fmi2_callbacks(messages: Messages) -> tuple[int, Any]:
    """A key (for ``forget_fmi2``) and the callback struct of one FMI 2 instance whose
    messages go to ``messages``."""
    key = next(_FMI2_KEYS)
    _FMI2_SINKS[key] = messages
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _FMI2_LOGGER
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.componentEnvironment = key
    addLoggerProxy(ctypes.byref(callbacks))
    return key, callbacks


def forget_fmi2(keys: list[int]) -> None:
    """Drop the sinks of freed FMI 2 instances."""
    for key in keys:
        _FMI2_SINKS.pop(key, None)


def fmi3_logger(messages: Messages) -> Callable[[Any, int, bytes, bytes], None]:
    """The logMessage callback of one FMI 3 instance (it holds the deque, not the plant)."""

    def log_message(environment: Any, status: int, category: bytes, message: bytes) -> None:
        messages.append((status, _decode(category), _decode(message)))

    return log_message


def last_failure(messages: Messages) -> str:
    """': <text>' of the latest message with status discard or worse, else ''."""
    for status, _category, text in reversed(messages):
        if status >= 2:
            return f": {text}"
    return ""
