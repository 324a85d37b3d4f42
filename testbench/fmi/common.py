"""What the Co-Simulation and the Model Exchange plants share, written once.

``read_fmu`` / ``FmuFile`` (opening and checking an FMU file), the binary check, the FMI 2
log dispatcher, and ``_FmuBase``: the base of ``FmuPlant`` (``testbench.fmi.cs_plant``) and
``FmuMePlant`` (``testbench.fmi.me_plant``) with the signal and parameter checks and their
messages, extraction to a temporary folder with cleanup by a weakref finalizer,
instantiation, parameter setting, initialization mode, the reset sequence and reading the
outputs. A subclass says which interface it drives (``_PART``, ``_fmu_class``) and adds
its own ctypes bindings (``_bind``) and buffers (``_build_buffers``).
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
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np

from testbench.core.errors import ModelError, RunError, ScenarioError
from testbench.core.suggest import did_you_mean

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


def _library_entry(info: FmuFile, part: str = "coSimulation") -> str:
    """The archive entry of the shared library of interface ``part`` (``"coSimulation"`` or
    ``"modelExchange"``, as fmpy's ModelDescription names them) for this platform."""
    import fmpy

    platform = fmpy.platform if info.fmi_major < 3 else fmpy.platform_tuple
    identifier = getattr(info.description, part).modelIdentifier
    return f"binaries/{platform}/{identifier}{fmpy.sharedLibraryExtension}"


def _check_binary(info: FmuFile, part: str) -> None:
    """A binary of interface ``part`` for this platform, or a one-line ModelError."""
    entry = _library_entry(info, part)
    if entry not in info.names:
        have = ", ".join(info.binary_platforms()) or "none"
        hint = (f"it carries C sources: build one with `testbench fmu build {info.path}`"
                if info.has_sources else "and it carries no sources to build one from: "
                "export the FMU for this platform or with its C sources")
        raise ModelError(f"{info.path}: no binary for this platform ({entry} missing; binaries "
                         f"for: {have}); {hint}")


def _double_buffer(n: int) -> tuple[Any, np.ndarray, ctypes.c_void_p]:
    """A ctypes array of n doubles (at least one), a numpy view of its n values, its address."""
    raw = (ctypes.c_double * max(n, 1))()
    return raw, np.frombuffer(raw, dtype=np.float64)[:n], ctypes.c_void_p(ctypes.addressof(raw))


def _release(state: dict[str, Any], tmpdir: Path, fmi2_keys: list[int]) -> None:
    """Finalizer: free CVODE (a Model Exchange plant's), then terminate and free the FMU
    instance, forget its log sink, delete the extracted files. Never raises, safe to run twice."""
    solver = state.pop("cvode", None)
    if solver is not None:
        with contextlib.suppress(Exception):  # tearing down; nothing to report to
            solver.free()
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


# --- the shared plant ------------------------------------------------------------------------

class _FmuBase:
    """The life cycle of one FMU instance that both interfaces share.

    A subclass sets ``_PART`` (the ModelDescription attribute of its interface),
    ``_FMI3_OPTIONS`` (its extra ``instantiate`` arguments under FMI 3) and
    ``_INSTANTIATE_WHAT`` (the words after "cannot instantiate the FMU" in that message),
    and implements ``_fmu_class`` (the fmpy class to instantiate), ``_build_buffers``,
    ``_bind`` (the ctypes functions of a new instance; it sets at least ``_c``, ``_fmi_get``
    and ``_fmi_reset``) and, when it needs more than parameters and initialization mode,
    ``_initialize``. Its ``__init__`` calls ``_setup`` (names), ``_load`` (the file and its
    variables) and ``_start`` (extraction, instantiation, initialization).
    """

    _PART = "coSimulation"
    _FMI3_OPTIONS: ClassVar[dict[str, Any]] = {}
    _INSTANTIATE_WHAT = ""

    def _setup(self, path: str | Path, parameters: Mapping[str, float] | None,
               mapping: Mapping[str, str] | None, inputs: Sequence[str],
               outputs: Sequence[str], period: float, name: str, start_time: float,
               label: str | None) -> None:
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

    def _load(self, check_loadable: Callable[[FmuFile], None]) -> None:
        """Read and check the FMU; resolve the signals and parameters to its variables."""
        self.info = read_fmu(self.path)
        check_loadable(self.info)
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

    def _start(self, extract_detail: Callable[[BaseException], str] = _one_line) -> None:
        """Extract, build the buffers, instantiate and initialize; on any failure free what
        was made. ``extract_detail`` words an archive error in the message."""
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
                                 f"({extract_detail(error)}); copy, download or export the FMU "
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

    def _build_io_buffers(self) -> None:
        """Value references and ctypes buffers (with numpy views) of the inputs and outputs."""
        n_in, n_out = len(self._in_vrs), len(self._out_vrs)
        self._in_vr = (ctypes.c_uint * max(n_in, 1))(*self._in_vrs)
        self._out_vr = (ctypes.c_uint * max(n_out, 1))(*self._out_vrs)
        self._in_buf, self._in_view, _ = _double_buffer(n_in)
        self._out_buf, self._out_view, _ = _double_buffer(n_out)
        self._n_in = ctypes.c_size_t(n_in)
        self._n_out = ctypes.c_size_t(n_out)

    def _instantiate(self) -> None:
        md = self.info.description
        kwargs = dict(guid=md.guid, unzipDirectory=str(self._tmpdir),
                      modelIdentifier=getattr(md, self._PART).modelIdentifier,
                      instanceName=self.name)
        instance = None
        try:
            if self._v3:
                instance = self._fmu_class()(**kwargs)
                messages = self.messages  # the callback must not hold a reference to self

                def log_message(environment, status, category, message):
                    messages.append((status, (category or b"").decode("utf-8", "replace"),
                                     (message or b"").decode("utf-8", "replace")))

                instance.instantiate(visible=False, loggingOn=False, logMessage=log_message,
                                     **self._FMI3_OPTIONS)
            else:
                instance = self._fmu_class()(**kwargs)
                key = next(_FMI2_KEYS)
                _FMI2_SINKS[key] = self.messages
                self._fmi2_keys.append(key)
                instance.instantiate(visible=False, callbacks=_fmi2_callbacks(key),
                                     loggingOn=False)
        except Exception as error:  # fmpy raises plain Exception when loading/instantiating fails
            if instance is not None and getattr(instance, "dll", None) is not None:
                with contextlib.suppress(Exception):
                    instance.freeLibrary()
            raise ModelError(f"{self.label}: cannot instantiate the FMU{self._INSTANTIATE_WHAT}: "
                             f"{_one_line(error)}{self._last_message()}; the FMU cannot run "
                             f"here as it is: export or build it again") from None
        self._state["slave"] = instance
        self._bind(instance)

    def _initialize(self, tolerance: float | None = None) -> None:
        """Set parameters, run initialization mode (passing ``tolerance`` when given); the FMU
        is then ready to step from start_time."""
        from fmpy.fmi1 import FMICallException

        instance = self._state["slave"]
        try:
            if not self._v3:
                instance.setupExperiment(tolerance=tolerance, startTime=self.start_time)
            for variable in self._parameter_vars:
                self._set_parameter(instance, variable, self.parameters[variable.name])
            if self._v3:
                instance.enterInitializationMode(tolerance=tolerance, startTime=self.start_time)
            else:
                instance.enterInitializationMode()
            instance.exitInitializationMode()
        except FMICallException as error:
            given = ", ".join(f"{k}={v:g}" for k, v in self.parameters.items())
            if given:
                raise ScenarioError(f"{self.label}: the FMU rejected parameters {given}: "
                                    f"{error.function} returned {_status_name(error.status)}"
                                    f"{self._last_message()}") from None
            raise ModelError(f"{self.label}: initialization failed: {error.function} returned "
                             f"{_status_name(error.status)}{self._last_message()}") from None
        self._state["initialized"] = True

    def _set_parameter(self, instance: Any, variable: Any, value: float) -> None:
        vr = [variable.valueReference]
        if variable.type in _REAL_TYPES:
            (instance.setFloat64 if self._v3 else instance.setReal)(vr, [float(value)])
        elif variable.type == "Boolean":
            instance.setBoolean(vr, [bool(value)])
        elif self._v3:
            instance.setInt32(vr, [int(value)])
        else:
            instance.setInteger(vr, [int(value)])

    def _last_message(self) -> str:
        for status, _category, text in reversed(self.messages):
            if status >= 2:
                return f": {text}"
        return ""

    def set_parameters(self, parameters: Mapping[str, float]) -> None:
        """Parameters for the next ``reset`` (which restores every other start value)."""
        previous = self.parameters
        self.parameters = dict(parameters)
        try:
            self._parameter_vars = [self._parameter_variable(k) for k in self.parameters]
        except ScenarioError:
            self.parameters = previous
            raise

    def _closed(self) -> RunError:
        return RunError(f"{self.label}: plant {self.name!r} is closed; make a new one to run again")

    def _free_instance(self) -> None:
        """Free the current instance (before a fresh one replaces it)."""
        instance = self._state["slave"]
        self._state["slave"] = None
        with contextlib.suppress(Exception):  # tearing down a possibly broken FMU
            instance.freeInstance()

    def reset(self) -> None:
        """Back to the initial state: the FMU's reset (or a fresh instance if that fails)."""
        if self._state["slave"] is None:
            raise self._closed()
        self._state["initialized"] = False
        if self._fmi_reset(self._c) > 1:
            self._free_instance()
            self._instantiate()
        self._initialize()

    # -- the per-step path --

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
        """Free CVODE (Model Exchange), terminate and free the instance, unload the library,
        delete the extracted files. Afterwards every call into the FMU is a RunError (the
        step path has no check of its own: it must stay fast)."""
        self._finalizer()
        for method in ("set_inputs", "do_step", "get_outputs"):
            setattr(self, method, self._refuse_closed)

    def _refuse_closed(self, *args: object) -> None:
        raise self._closed()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
