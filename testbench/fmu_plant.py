"""A Plant backed by a Co-Simulation FMU (FMI 2.0 or 3.0), driven through fmpy.

The FMU is checked, extracted and instantiated once; ``reset`` uses the FMU's own reset and
re-applies the parameters. The per-step path (``set_inputs``, ``do_step``, ``get_outputs``)
calls the FMI functions through ctypes with every argument built once, not fmpy's
``setReal`` / ``getReal`` (which build new arrays and lists on every call): a step costs
about 2-3 us instead of 5-8 us on this kind of machine (``benchmarks/fmu_step.py``).
"""

from __future__ import annotations

import collections
import contextlib
import ctypes
import itertools
import math
import shutil
import tempfile
import weakref
import xml.etree.ElementTree as ET
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from testbench.errors import ModelError, RunError, ScenarioError
from testbench.suggest import did_you_mean

_STATUS = ("ok", "warning", "discard", "error", "fatal", "pending")
_REAL_TYPES = ("Real", "Float64")


def _status_name(status: int) -> str:
    return _STATUS[status] if 0 <= status < len(_STATUS) else f"status {status}"


# --- FMI 2 logging ---------------------------------------------------------------------------
# fmpy formats FMI 2 log messages (a printf format plus varargs) in a small C proxy that keeps
# the Python logger in ONE global. A per-instance Python callback there could be freed while
# still referenced, so every FMI 2 instance shares this immortal dispatcher and is told
# apart by its componentEnvironment. Messages of FMUs that are not ours (fmpy's own default
# callbacks also go through the proxy) are printed the way fmpy prints them.

_FMI2_SINKS: dict[int, collections.deque] = {}
_FMI2_KEYS = itertools.count(1)


def _fmi2_dispatch(environment: Any, instance_name: bytes, status: int, category: bytes,
                   message: bytes) -> None:
    sink = _FMI2_SINKS.get(environment or 0)
    text = message.decode("utf-8", "replace") if message else ""
    if sink is None:
        print(f"[{_status_name(status).upper()}] {text}")
    else:
        sink.append((status, (category or b"").decode("utf-8", "replace"), text))


_FMI2_LOGGER = None


def _fmi2_callbacks(key: int) -> Any:
    """Callback struct for one FMI 2 instance, routed to ``_FMI2_SINKS[key]``."""
    global _FMI2_LOGGER
    from fmpy import calloc, free
    from fmpy.fmi2 import (
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.logging import addLoggerProxy

    if _FMI2_LOGGER is None:
        _FMI2_LOGGER = fmi2CallbackLoggerTYPE(_fmi2_dispatch)
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _FMI2_LOGGER
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    callbacks.componentEnvironment = key
    addLoggerProxy(ctypes.byref(callbacks))
    return callbacks


# --- reading and checking the FMU ------------------------------------------------------------

@dataclass(frozen=True)
class FmuFile:
    """What is known about an FMU file before it is extracted."""

    path: Path
    description: Any
    """fmpy ModelDescription."""
    names: tuple[str, ...]
    """Entries of the zip archive."""

    @property
    def fmi_major(self) -> int:
        return int(self.description.fmiVersion.split(".")[0])

    @property
    def has_sources(self) -> bool:
        return any(n.startswith("sources/") and n.endswith((".c", ".cpp")) for n in self.names)

    def binary_platforms(self) -> list[str]:
        """Folders under ``binaries/`` that hold a file."""
        found = {n.split("/")[1] for n in self.names
                 if n.startswith("binaries/") and n.count("/") >= 2 and not n.endswith("/")}
        return sorted(found)


def read_fmu(path: str | Path) -> FmuFile:
    """Open an FMU's model description; one-line ModelError when it is not a usable FMU file."""
    from fmpy import read_model_description

    path = Path(path)
    if path.is_dir():
        raise ModelError(f"{path}: is a directory, not an FMU file; give the path of the .fmu "
                         f"(zip) file")
    if not path.is_file():
        raise ModelError(f"{path}: no such FMU file")
    if not zipfile.is_zipfile(path):
        try:
            with open(path, "rb") as handle:
                zip_magic = handle.read(4) == b"PK\x03\x04"
        except OSError as error:
            raise ModelError(f"{path}: cannot read the file: {error.strerror}") from None
        if zip_magic:  # a zip that lost its end (an interrupted download or copy)
            raise ModelError(f"{path}: damaged FMU: the zip archive is truncated or corrupted; "
                             f"copy, download or export the FMU again")
        raise ModelError(f"{path}: not an FMU (an FMU is a zip archive with "
                         f"modelDescription.xml); check the path, or export the model as an FMU")
    try:
        with zipfile.ZipFile(path) as zf:
            names = tuple(zf.namelist())
            if "modelDescription.xml" not in names:
                raise ModelError(f"{path}: not an FMU: the archive has no modelDescription.xml; "
                                 f"export the model as an FMU again")
            xml = zf.read("modelDescription.xml")
    except OSError as error:
        raise ModelError(f"{path}: cannot read the file: {error.strerror or error}") from None
    except _ARCHIVE_ERRORS as error:
        raise ModelError(f"{path}: damaged FMU: cannot read modelDescription.xml from the zip "
                         f"archive ({_one_line(error)}); copy, download or export the FMU "
                         f"again") from None
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as error:
        raise ModelError(f"{path}: modelDescription.xml is not valid XML: {error}; fix the "
                         f"file or export the FMU again") from None
    version = root.get("fmiVersion", "")
    if version != "2.0" and not version.startswith("3."):
        raise ModelError(f"{path}: FMI version {version or '(missing)'} is not supported; use an "
                         f"FMI 2.0 or 3.0 FMU")
    try:
        description = read_model_description(str(path), validate=False)
    except Exception as error:  # fmpy raises plain Exception for malformed descriptions
        raise ModelError(f"{path}: cannot read modelDescription.xml: {_one_line(error)}; fix "
                         f"the file or export the FMU again") from None
    return FmuFile(path, description, names)


# A damaged archive shows up as any of these, depending on where the damage is.
_ARCHIVE_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError)


def _one_line(error: BaseException) -> str:
    """The first line of an exception's text (fmpy and zlib messages may span lines)."""
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__


def _library_entry(info: FmuFile) -> str:
    import fmpy

    platform = fmpy.platform if info.fmi_major < 3 else fmpy.platform_tuple
    identifier = info.description.coSimulation.modelIdentifier
    return f"binaries/{platform}/{identifier}{fmpy.sharedLibraryExtension}"


def _check_loadable(info: FmuFile) -> None:
    """Co-Simulation interface and a binary for this platform, or a one-line ModelError."""
    md = info.description
    if md.coSimulation is None:
        kinds = "Model Exchange only" if md.modelExchange is not None else "no interface"
        hint = ("run it through Model Exchange (--interface me, or auto)"
                if md.modelExchange is not None else "export the model as an FMI 2.0/3.0 FMU")
        raise ModelError(f"{info.path}: no Co-Simulation interface ({kinds}); {hint}")
    entry = _library_entry(info)
    if entry not in info.names:
        have = ", ".join(info.binary_platforms()) or "none"
        hint = (f"it carries C sources: build one with `testbench fmu build {info.path}`"
                if info.has_sources else "and it carries no sources to build one from: "
                "export the FMU for this platform or with its C sources")
        raise ModelError(f"{info.path}: no binary for this platform ({entry} missing; binaries "
                         f"for: {have}); {hint}")


# --- the plant -------------------------------------------------------------------------------

class FmuPlant:
    """A Plant that steps a Co-Simulation FMU.

    ``mapping`` maps a testbench signal to an FMU variable (identity by default), e.g.
    ``{"delta": "steer"}``; ``inputs`` / ``outputs`` are testbench signal names;
    ``parameters`` are set (by FMU variable name) before every initialization.
    ``start_time`` is the FMU's start time; the master's first step should start there.
    """

    def __init__(
        self,
        path: str | Path,
        parameters: Mapping[str, float] | None = None,
        mapping: Mapping[str, str] | None = None,
        inputs: Sequence[str] = ("delta",),
        outputs: Sequence[str] = ("x", "y", "theta"),
        period: float = 0.01,
        name: str = "plant",
        start_time: float = 0.0,
        label: str | None = None,
    ) -> None:
        self.path = Path(path)
        self.label = label or str(self.path)
        """How messages name the FMU (the path; a built-in model's name for cached builds)."""
        self.name = name
        self.period = period
        self.inputs = tuple(inputs)
        self.outputs = tuple(outputs)
        self.start_time = float(start_time)
        self.parameters = dict(parameters or {})
        self.mapping = dict(mapping or {})
        self.messages: collections.deque = collections.deque(maxlen=50)
        """The FMU's recent log messages: (status, category, text)."""

        self.info = read_fmu(self.path)
        _check_loadable(self.info)
        md = self.info.description
        self._v3 = self.info.fmi_major >= 3
        self._variables = {v.name: v for v in md.modelVariables}
        self._in_vrs = [self._signal_variable(s, "input").valueReference for s in self.inputs]
        self._out_vrs = [self._signal_variable(s, "output").valueReference for s in self.outputs]
        for signal in self.mapping:
            if signal not in self.inputs and signal not in self.outputs:
                raise ScenarioError(
                    f"{self.label}: the mapping names signal {signal!r}, which is neither an "
                    f"input ({', '.join(self.inputs) or 'none'}) nor an output "
                    f"({', '.join(self.outputs)}) of plant {self.name!r}")
        self._parameter_vars = [self._parameter_variable(k) for k in self.parameters]

        self._tmpdir = Path(tempfile.mkdtemp(prefix="testbench-fmu-"))
        self._state: dict[str, Any] = {"slave": None, "initialized": False}
        self._fmi2_keys: list[int] = []
        # Cleanup without a reference to self, so it also runs when the plant is collected.
        self._finalizer = weakref.finalize(self, _release, self._state, self._tmpdir,
                                           self._fmi2_keys)
        from fmpy import extract

        try:
            try:
                extract(str(self.path), unzipdir=str(self._tmpdir))
            except _ARCHIVE_ERRORS as error:
                raise ModelError(f"{self.label}: damaged FMU: cannot extract the zip archive "
                                 f"({_one_line(error)}); copy, download or export the FMU "
                                 f"again") from None
            self._build_buffers()
            self._instantiate()
            self._initialize()
        except BaseException:
            self._finalizer()  # free the instance and the files now, not at garbage collection
            raise

    # -- checks of names, causality, type --

    def _suggest(self, name: str, causalities: tuple[str, ...]) -> str:
        """A close name among the variables of the wanted causality, else their list."""
        pool = [v.name for v in self._variables.values()
                if v.causality in causalities and v.name != name]
        hint = did_you_mean(name, pool)
        if hint or not pool:
            return hint
        shown = ", ".join(pool[:8]) + (", ..." if len(pool) > 8 else "")
        return f" (FMU variables with causality {'/'.join(causalities)}: {shown})"

    def _signal_variable(self, signal: str, role: str) -> Any:
        variable_name = self.mapping.get(signal, signal)
        allowed = ("input",) if role == "input" else ("output", "local")
        variable = self._variables.get(variable_name)
        if variable is None:
            if signal in self.mapping:
                raise ScenarioError(
                    f"{self.label}: {role} signal {signal!r} is mapped to FMU variable "
                    f"{variable_name!r}, which does not exist{self._suggest(variable_name, allowed)}")
            raise ScenarioError(
                f"{self.label}: no FMU variable {variable_name!r} for {role} signal {signal!r}"
                f"{self._suggest(variable_name, allowed)}; map the signal to the FMU's variable "
                f"(plant.map.{signal} = \"<variable>\")")
        if variable.causality not in allowed:
            need = "causality 'input'" if role == "input" else "causality 'output' or 'local'"
            raise ModelError(
                f"{self.label}: FMU variable {variable_name!r} (for {role} signal {signal!r}) has "
                f"causality {variable.causality!r}; an {role} needs {need}"
                f"{self._suggest(variable_name, allowed)}: map the signal to such a variable "
                f"(plant.map.{signal} = \"<variable>\")")
        if variable.type not in _REAL_TYPES:
            raise ModelError(
                f"{self.label}: FMU variable {variable_name!r} (for {role} signal {signal!r}) has "
                f"type {variable.type}; signals must be {'Float64' if self._v3 else 'Real'}: "
                f"map the signal to one (plant.map.{signal} = \"<variable>\")")
        if getattr(variable, "shape", None) or getattr(variable, "dimensions", None):
            raise ModelError(f"{self.label}: FMU variable {variable_name!r} is an array; signals "
                             f"must be scalars")
        return variable

    def _parameter_variable(self, name: str) -> Any:
        variable = self._variables.get(name)
        if variable is None:
            known = [v.name for v in self._variables.values() if v.causality == "parameter"]
            raise ScenarioError(
                f"{self.label}: unknown parameter {name!r}{did_you_mean(name, known)}; "
                f"parameters of this FMU: {', '.join(known) or 'none'}")
        if variable.causality != "parameter":
            raise ScenarioError(
                f"{self.label}: {name!r} is not a parameter (causality {variable.causality!r}); "
                f"only variables with causality 'parameter' can be set"
                f"{self._suggest(name, ('parameter',))}")
        if variable.type not in (*_REAL_TYPES, "Integer", "Int32", "Boolean"):
            raise ModelError(f"{self.label}: parameter {name!r} has type {variable.type}, which "
                             f"cannot be set from a number")
        value = self.parameters[name]
        if variable.type not in _REAL_TYPES and not (math.isfinite(value) and value == int(value)):
            raise ScenarioError(f"{self.label}: parameter {name!r} is {variable.type}; "
                                f"{value!r} is not a whole number")
        return variable

    # -- life cycle --

    def _instantiate(self) -> None:
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        md = self.info.description
        kwargs = dict(guid=md.guid, unzipDirectory=str(self._tmpdir),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        slave = None
        try:
            if self._v3:
                slave = FMU3Slave(**kwargs)
                messages = self.messages  # the callback must not hold a reference to self

                def log_message(environment, status, category, message):
                    messages.append((status, (category or b"").decode("utf-8", "replace"),
                                     (message or b"").decode("utf-8", "replace")))

                slave.instantiate(visible=False, loggingOn=False, eventModeUsed=False,
                                  earlyReturnAllowed=False, logMessage=log_message)
            else:
                slave = FMU2Slave(**kwargs)
                key = next(_FMI2_KEYS)
                _FMI2_SINKS[key] = self.messages
                self._fmi2_keys.append(key)
                slave.instantiate(visible=False, callbacks=_fmi2_callbacks(key), loggingOn=False)
        except Exception as error:  # fmpy raises plain Exception when loading/instantiating fails
            if slave is not None and getattr(slave, "dll", None) is not None:
                with contextlib.suppress(Exception):
                    slave.freeLibrary()
            raise ModelError(f"{self.label}: cannot instantiate the FMU: {_one_line(error)}"
                             f"{self._last_message()}; the FMU cannot run here as it is: "
                             f"export or build it again") from None
        self._state["slave"] = slave
        self._bind(slave)

    def _build_buffers(self) -> None:
        n_in, n_out = len(self._in_vrs), len(self._out_vrs)
        self._in_vr = (ctypes.c_uint * max(n_in, 1))(*self._in_vrs)
        self._out_vr = (ctypes.c_uint * max(n_out, 1))(*self._out_vrs)
        self._in_buf = (ctypes.c_double * max(n_in, 1))()
        self._out_buf = (ctypes.c_double * max(n_out, 1))()
        self._in_view = np.frombuffer(self._in_buf, dtype=np.float64)[:n_in]
        self._out_view = np.frombuffer(self._out_buf, dtype=np.float64)[:n_out]
        self._n_in = ctypes.c_size_t(n_in)
        self._n_out = ctypes.c_size_t(n_out)
        self._flags = [ctypes.c_bool() for _ in range(3)]
        self._last_time = ctypes.c_double()
        self._t = ctypes.c_double()
        self._dt = ctypes.c_double()
        self._true = ctypes.c_bool(True) if self._v3 else ctypes.c_int(1)
        # Prebuilt c_void_p arguments: the cheapest way to pass pointers through ctypes.
        (self._p_event, self._p_terminate, self._p_early, self._p_last) = (
            ctypes.c_void_p(ctypes.addressof(f)) for f in (*self._flags, self._last_time))

    def _bind(self, slave: Any) -> None:
        """Fresh ctypes function objects without argtypes (fmpy's convert every argument):
        every argument is a prebuilt ctypes object, so a call converts nothing."""
        dll = slave.dll
        raw = lambda fn: dll._FuncPtr((fn, dll))  # noqa: E731
        self._c = ctypes.c_void_p(slave.component)
        prefix = "fmi3" if self._v3 else "fmi2"
        self._fmi_set = raw("fmi3SetFloat64" if self._v3 else "fmi2SetReal")
        self._fmi_get = raw("fmi3GetFloat64" if self._v3 else "fmi2GetReal")
        self._fmi_step = raw(prefix + "DoStep")
        self._fmi_reset = raw(prefix + "Reset")
        for fn in (self._fmi_set, self._fmi_get, self._fmi_step, self._fmi_reset):
            fn.restype = ctypes.c_int

    def _initialize(self) -> None:
        """Set parameters, run initialization mode; the FMU is then ready to step from t0."""
        from fmpy.fmi1 import FMICallException

        slave = self._state["slave"]
        try:
            if not self._v3:
                slave.setupExperiment(startTime=self.start_time)
            for variable in self._parameter_vars:
                self._set_parameter(slave, variable, self.parameters[variable.name])
            if self._v3:
                slave.enterInitializationMode(startTime=self.start_time)
            else:
                slave.enterInitializationMode()
            slave.exitInitializationMode()
        except FMICallException as error:
            given = ", ".join(f"{k}={v:g}" for k, v in self.parameters.items())
            if given:
                raise ScenarioError(f"{self.label}: the FMU rejected parameters {given}: "
                                    f"{error.function} returned {_status_name(error.status)}"
                                    f"{self._last_message()}") from None
            raise ModelError(f"{self.label}: initialization failed: {error.function} returned "
                             f"{_status_name(error.status)}{self._last_message()}") from None
        self._state["initialized"] = True

    def _set_parameter(self, slave: Any, variable: Any, value: float) -> None:
        vr = [variable.valueReference]
        if variable.type in _REAL_TYPES:
            (slave.setFloat64 if self._v3 else slave.setReal)(vr, [float(value)])
        elif variable.type == "Boolean":
            slave.setBoolean(vr, [bool(value)])
        elif self._v3:
            slave.setInt32(vr, [int(value)])
        else:
            slave.setInteger(vr, [int(value)])

    def _last_message(self) -> str:
        for status, _category, text in reversed(self.messages):
            if status >= 2:
                return f": {text}"
        return ""

    def reset(self) -> None:
        """Back to the initial state: the FMU's reset (or a fresh instance if that fails)."""
        if self._state["slave"] is None:
            raise RunError(f"{self.label}: plant {self.name!r} is closed")
        self._state["initialized"] = False
        if self._fmi_reset(self._c) > 1:
            slave = self._state["slave"]
            self._state["slave"] = None
            with contextlib.suppress(Exception):  # tearing down a possibly broken FMU
                slave.freeInstance()
            self._instantiate()
        self._initialize()

    # -- the per-step path --

    def set_inputs(self, values: np.ndarray) -> None:
        if not self._in_vrs:
            return
        self._in_view[:] = values
        if self._v3:
            status = self._fmi_set(self._c, self._in_vr, self._n_in, self._in_buf, self._n_in)
        else:
            status = self._fmi_set(self._c, self._in_vr, self._n_in, self._in_buf)
        if status > 1:
            raise RunError(f"{self.label}: setting inputs {', '.join(self.inputs)} failed "
                           f"({_status_name(status)}){self._last_message()}")

    def do_step(self, t: float, dt: float) -> None:
        self._t.value = t
        self._dt.value = dt
        if self._v3:
            status = self._fmi_step(self._c, self._t, self._dt, self._true, self._p_event,
                                    self._p_terminate, self._p_early, self._p_last)
            if status <= 1 and not self._flags[1]:
                return
            if status <= 1:
                raise RunError(f"{self.label}: the FMU asked to terminate the simulation at "
                               f"t = {t:.6g} s{self._last_message()}")
        else:
            status = self._fmi_step(self._c, self._t, self._dt, self._true)
            if status <= 1:
                return
        raise RunError(f"{self.label}: doStep from t = {t:.6g} s (step {dt:g} s) failed with "
                       f"status {_status_name(status)}{self._last_message()}")

    def get_outputs(self) -> np.ndarray:
        if self._v3:
            status = self._fmi_get(self._c, self._out_vr, self._n_out, self._out_buf, self._n_out)
        else:
            status = self._fmi_get(self._c, self._out_vr, self._n_out, self._out_buf)
        if status > 1:
            raise RunError(f"{self.label}: reading outputs {', '.join(self.outputs)} failed "
                           f"({_status_name(status)}){self._last_message()}")
        return self._out_view.copy()

    def close(self) -> None:
        """Terminate and free the instance, unload the library, delete the extracted files."""
        self._finalizer()

    def __enter__(self) -> FmuPlant:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (f"FmuPlant({str(self.path)!r}, FMI {self.info.description.fmiVersion}, "
                f"inputs={self.inputs}, outputs={self.outputs})")


def _release(state: dict[str, Any], tmpdir: Path, fmi2_keys: list[int]) -> None:
    """Finalizer: never raises, safe to run twice."""
    slave = state.get("slave")
    state["slave"] = None
    if slave is not None:
        if state.get("initialized"):
            with contextlib.suppress(Exception):  # tearing down a possibly broken FMU
                slave.terminate()
        with contextlib.suppress(Exception):  # tearing down a possibly broken FMU
            slave.freeInstance()
    for key in fmi2_keys:
        _FMI2_SINKS.pop(key, None)
    shutil.rmtree(tmpdir, ignore_errors=True)


# --- description for `testbench inspect` -----------------------------------------------------

def describe_fmu(path: str | Path) -> str:
    """Human-readable summary: version, model, interfaces, binaries, sources, variables."""
    import fmpy

    info = read_fmu(path)
    md = info.description
    interfaces = []
    if md.coSimulation is not None:
        interfaces.append(f"Co-Simulation (modelIdentifier {md.coSimulation.modelIdentifier})")
    if md.modelExchange is not None:
        me = md.modelExchange
        interfaces.append(f"Model Exchange (modelIdentifier {me.modelIdentifier}; "
                          f"{md.numberOfContinuousStates} states, "
                          f"{md.numberOfEventIndicators} event indicators)")
    if md.scheduledExecution is not None:
        interfaces.append("Scheduled Execution (not supported)")
    here = fmpy.platform if info.fmi_major < 3 else fmpy.platform_tuple
    platforms = info.binary_platforms()
    binaries = ", ".join(platforms) if platforms else "none"
    usable = "yes" if md.coSimulation is not None and _library_entry(info) in info.names else "no"
    source_files = sorted(n[len("sources/"):] for n in info.names
                          if n.startswith("sources/") and not n.endswith("/"))
    sources = (f"yes ({', '.join(source_files)})" if info.has_sources else "no")
    lines = [
        f"{info.path}",
        f"  FMI version   {md.fmiVersion}",
        f"  model name    {md.modelName}",
    ]
    if md.description:
        lines.append(f"  description   {md.description}")
    lines += [
        f"  interfaces    {'; '.join(interfaces) or 'none'}",
        f"  binaries      {binaries} (this platform, {here}: {usable})",
        f"  sources       {sources}",
    ]
    if md.defaultExperiment is not None:
        de = md.defaultExperiment
        lines.append(f"  default exp.  start {de.startTime}, stop {de.stopTime}, "
                     f"step {de.stepSize}")
    rows = [("name", "causality", "variability", "type", "start", "unit", "description")]
    for v in md.modelVariables:
        unit = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
        rows.append((v.name, v.causality or "", v.variability or "", v.type or "",
                     "" if v.start is None else str(v.start), unit or "", v.description or ""))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    lines.append(f"  variables ({len(md.modelVariables)})")
    for row in rows:
        cells = [c.ljust(w) for c, w in zip(row[:-1], widths)]
        lines.append(("    " + "  ".join(cells) + "  " + row[-1]).rstrip())
    return "\n".join(lines)
