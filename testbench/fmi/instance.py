"""The life cycle of one FMU instance, which the Co-Simulation and the Model Exchange plants
share: ``FmuInstance`` (it satisfies ``testbench.fmi.protocol.RunsFmu``).

``FmuInstance`` reads and checks the file, resolves the signals and parameters to variables,
extracts to a temporary folder (deleted by a weakref finalizer, also when the plant is
collected; a built-in build's folder is kept, ``testbench.fmi.unpacked``), instantiates with
the log routed to ``messages``, binds the interface's functions (``testbench.fmi.binding``),
sets parameters, runs initialization mode, resets and reads the outputs. A subclass names its interface (``interface``, ``_PART``,
``_FMI3_OPTIONS``, ``_INSTANTIATE_WHAT``) and adds its buffers and step path.
"""

from __future__ import annotations

import collections
import contextlib
import ctypes
import weakref
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, ClassVar, NoReturn, Self

import numpy as np
from fmpy.fmi1 import FMICallException

from testbench.core.errors import ModelError, RunError, ScenarioError
from testbench.fmi import log
from testbench.fmi.binding import FmiBinding, status_name
from testbench.fmi.description import (
    ARCHIVE_ERRORS,
    REAL_TYPES,
    FmuFile,
    FmuVariables,
    one_line,
    read_fmu,
)
from testbench.fmi.options import FmuOptions
from testbench.fmi.unpacked import release, unpack


def double_buffer(n: int) -> tuple[Any, np.ndarray, ctypes.c_void_p]:
    """A ctypes array of n doubles (at least one), a numpy view of its n values, its address."""
    raw = (ctypes.c_double * max(n, 1))()
    return raw, np.frombuffer(raw, dtype=np.float64)[:n], ctypes.c_void_p(ctypes.addressof(raw))


def _release(state: dict[str, Any], tmpdir: Path, kept: bool, fmi2_keys: list[int]) -> None:
    """Finalizer: free CVODE (a Model Exchange plant's), then terminate and free the FMU
    instance, forget its log sink, give back the extracted files (``unpacked.release``).
    Never raises, safe to run twice."""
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
    log.forget_fmi2(fmi2_keys)
    release(tmpdir, kept)


class FmuInstance:
    """One instance of an FMU, from the checked file to close."""

    interface: ClassVar[str] = "cs"
    """``"cs"`` or ``"me"``: the FMI functions ``testbench.fmi.binding`` looks up."""
    _PART: ClassVar[str] = "coSimulation"
    """The ModelDescription attribute of the interface."""
    _FMI3_OPTIONS: ClassVar[dict[str, Any]] = {}
    """Extra ``instantiate`` arguments under FMI 3."""
    _INSTANTIATE_WHAT: ClassVar[str] = ""
    """The words after "cannot instantiate the FMU" in that message."""

    info: FmuFile

    @classmethod
    def open(cls, path: str | Path, options: FmuOptions) -> Self:
        """The plant for an FMU file and ``options`` (with its inputs and outputs given)."""
        plant = cls.__new__(cls)
        plant._open(path, options)
        return plant

    def _open(self, path: str | Path, options: FmuOptions) -> None:
        raise NotImplementedError

    def _setup(self, path: str | Path, options: FmuOptions) -> None:
        """Names and settings; ``options.inputs`` / ``outputs`` must be given."""
        self.path = Path(path)
        self.options = options
        self.label = options.label or str(self.path)
        """How messages name the FMU (the path; a built-in model's name for cached builds)."""
        self.name = options.name
        self.period = options.period
        self.inputs = tuple(options.inputs)
        self.outputs = tuple(options.outputs)
        self.start_time = float(options.start_time)
        self.parameters = dict(options.parameters)
        self.mapping = dict(options.map)
        self.messages: log.Messages = collections.deque(maxlen=50)
        """The FMU's recent log messages: (status, category, text)."""

    def _load(self, check_loadable: Callable[[FmuFile], None]) -> None:
        """Read and check the FMU; resolve the signals and parameters to its variables."""
        self.info = read_fmu(self.path)
        check_loadable(self.info)
        self._v3 = self.info.fmi_major >= 3
        self._variables = FmuVariables(self.info, self.label, self.mapping)
        self._in_vrs = [self._variables.signal(s, "input").valueReference for s in self.inputs]
        self._out_vrs = [self._variables.signal(s, "output").valueReference
                         for s in self.outputs]
        for signal in self.mapping:
            if signal not in self.inputs and signal not in self.outputs:
                raise ScenarioError(
                    f"{self.label}: the mapping names signal {signal!r}, which is neither an "
                    f"input ({', '.join(self.inputs) or 'none'}) nor an output "
                    f"({', '.join(self.outputs)}) of plant {self.name!r}")
        self._parameter_vars = [self._variables.parameter(k, v)
                                for k, v in self.parameters.items()]

    def _start(self, extract_detail: Callable[[BaseException], str] = one_line) -> None:
        """Extract, build the buffers, instantiate and initialize; on any failure free what
        was made. ``extract_detail`` words an archive error in the message."""
        try:
            self._tmpdir, kept = unpack(self.path)
        except ARCHIVE_ERRORS as error:
            raise ModelError(f"{self.label}: damaged FMU: cannot extract the zip archive "
                             f"({extract_detail(error)}); copy, download or export the FMU "
                             f"again") from None
        self._state: dict[str, Any] = {"slave": None, "initialized": False}
        self._fmi2_keys: list[int] = []
        # Cleanup without a reference to self, so it also runs when the plant is collected.
        self._finalizer = weakref.finalize(self, _release, self._state, self._tmpdir, kept,
                                           self._fmi2_keys)
        try:
            self._build_buffers()
            self._instantiate()
            self._initialize()
        except BaseException:
            self._finalizer()  # free the instance and the files now, not at garbage collection
            raise

    # -- what a subclass adds --

    def _fmu_class(self) -> type:
        """The fmpy class to instantiate."""
        raise NotImplementedError

    def _build_buffers(self) -> None:
        """The prebuilt ctypes arguments of the step path."""
        raise NotImplementedError

    def _bind(self, fmi: FmiBinding) -> None:
        """A new instance's functions are bound: keep what the step path calls."""

    # -- life cycle --

    def _build_io_buffers(self) -> None:
        """Value references and ctypes buffers (with numpy views) of the inputs and outputs."""
        n_in, n_out = len(self._in_vrs), len(self._out_vrs)
        self._in_vr = (ctypes.c_uint * max(n_in, 1))(*self._in_vrs)
        self._out_vr = (ctypes.c_uint * max(n_out, 1))(*self._out_vrs)
        self._in_buf, self._in_view, _ = double_buffer(n_in)
        self._out_buf, self._out_view, _ = double_buffer(n_out)
        self._n_in = ctypes.c_size_t(n_in)
        self._n_out = ctypes.c_size_t(n_out)

    def _instantiate(self) -> None:
        md = self.info.description
        instance = None
        try:
            instance = self._fmu_class()(
                guid=md.guid, unzipDirectory=str(self._tmpdir),
                modelIdentifier=getattr(md, self._PART).modelIdentifier, instanceName=self.name)
            if self._v3:
                instance.instantiate(visible=False, loggingOn=False,
                                     logMessage=log.fmi3_logger(self.messages),
                                     **self._FMI3_OPTIONS)
            else:
                key, callbacks = log.fmi2_callbacks(self.messages)
                self._fmi2_keys.append(key)
                instance.instantiate(visible=False, callbacks=callbacks, loggingOn=False)
        except Exception as error:  # fmpy raises plain Exception when loading/instantiating fails
            if instance is not None and getattr(instance, "dll", None) is not None:
                with contextlib.suppress(Exception):
                    instance.freeLibrary()
            raise ModelError(f"{self.label}: cannot instantiate the FMU{self._INSTANTIATE_WHAT}: "
                             f"{one_line(error)}{self._last_message()}; the FMU cannot run "
                             f"here as it is: export or build it again") from None
        self._state["slave"] = instance
        self._fmi = fmi = FmiBinding(instance, self._v3, self.interface)
        # What reset and get_outputs call, one attribute away.
        self._c, self._fmi_get, self._fmi_reset = fmi.c, fmi.get_real, fmi.reset
        self._bind(fmi)

    def _initialize(self, tolerance: float | None = None) -> None:
        """Set parameters, run initialization mode (passing ``tolerance`` when given); the FMU
        is then ready to step from start_time."""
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
                                    f"{error.function} returned {status_name(error.status)}"
                                    f"{self._last_message()}") from None
            raise ModelError(f"{self.label}: initialization failed: {error.function} returned "
                             f"{status_name(error.status)}{self._last_message()}") from None
        self._state["initialized"] = True

    def _set_parameter(self, instance: Any, variable: Any, value: float) -> None:
        vr = [variable.valueReference]
        if variable.type in REAL_TYPES:
            (instance.setFloat64 if self._v3 else instance.setReal)(vr, [float(value)])
        elif variable.type == "Boolean":
            instance.setBoolean(vr, [bool(value)])
        elif self._v3:
            instance.setInt32(vr, [int(value)])
        else:
            instance.setInteger(vr, [int(value)])

    def _last_message(self) -> str:
        return log.last_failure(self.messages)

    def set_parameters(self, parameters: Mapping[str, float]) -> None:
        """Parameters for the next ``reset`` (which restores every other start value)."""
        checked = [self._variables.parameter(k, v) for k, v in parameters.items()]
        self.parameters = dict(parameters)
        self._parameter_vars = checked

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
            self._read_failed(status)
        return self._out_view.copy()

    def _read_failed(self, status: int) -> NoReturn:
        raise RunError(f"{self.label}: reading outputs {', '.join(self.outputs)} failed "
                       f"({status_name(status)}){self._last_message()}")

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
