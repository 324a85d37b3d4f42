"""A Plant backed by a Co-Simulation FMU (FMI 2.0 or 3.0), driven through fmpy.

The FMU is checked, extracted and instantiated once; ``reset`` uses the FMU's own reset and
re-applies the parameters. The per-step path (``set_inputs``, ``do_step``, ``get_outputs``)
calls the FMI functions of ``testbench.fmi.binding`` with every argument built once, not
fmpy's ``setReal`` / ``getReal`` (which build new arrays and lists on every call): a step
costs about 2-3 us instead of 5-8 us on this kind of machine (``benchmarks/fmu_step.py``).
The life cycle it shares with the Model Exchange plant is ``testbench.fmi.instance``'s.

An FMU that asks to end the simulation ends the run normally (``SimulationEnded``, see
``testbench.core.blocks``): FMI 3 by ``terminateSimulation`` of fmi3DoStep (status OK,
warning or discard; ``lastSuccessfulTime`` says where it stopped); FMI 2, as its standard
says, by a doStep that returns discard and then ``fmi2GetBooleanStatus(fmi2Terminated)``
true (``fmi2LastSuccessfulTime`` says where; fmi2Terminated is asked only after a
discard, so an OK step costs nothing more).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, NoReturn

import numpy as np
from fmpy.fmi2 import fmi2LastSuccessfulTime, fmi2Terminated

from testbench.core.blocks import SimulationEnded
from testbench.core.errors import ModelError, RunError
from testbench.fmi.binding import FmiBinding, status_name
from testbench.fmi.description import FmuFile, check_binary
from testbench.fmi.fmpy_classes import Fmi2Slave, Fmi3Slave
from testbench.fmi.instance import FmuInstance
from testbench.fmi.options import FmuOptions, plant_options


@dataclass(frozen=True)
class CompiledStep:
    """One FMU's step path as addresses, for a loop in C: the FMI functions (set, get,
    doStep), the instance, the input and output value references and buffers (the plant's
    own, so the ``*_failed`` methods word a failure the loop hands back exactly as the
    plant's own calls would: each takes the FMI status, and the step's also t and dt)."""

    fmi3: bool
    component: int
    set_real: int
    get_real: int
    do_step: int
    in_vr: int
    in_buf: int
    n_in: int
    out_vr: int
    out_buf: int
    n_out: int
    flags: int
    """Three C bools (FMI 3: eventHandlingNeeded, terminateSimulation, earlyReturn)."""
    last_time: int
    read_failed: Callable[[int], NoReturn]
    set_failed: Callable[[int], NoReturn]
    step_failed: Callable[[int, float, float], NoReturn]


def _check_loadable(info: FmuFile) -> None:
    """Co-Simulation interface and a binary for this platform, or a one-line ModelError."""
    md = info.description
    if md.coSimulation is None:
        kinds = "Model Exchange only" if md.modelExchange is not None else "no interface"
        hint = ("run it through Model Exchange (--interface me, or auto)"
                if md.modelExchange is not None else "export the model as an FMI 2.0/3.0 FMU")
        raise ModelError(f"{info.path}: no Co-Simulation interface ({kinds}); {hint}")
    check_binary(info, "coSimulation")


class FmuPlant(FmuInstance):
    """A Plant that steps a Co-Simulation FMU.

    ``mapping`` maps a testbench signal to an FMU variable (identity by default), e.g.
    ``{"delta": "steer"}``; ``inputs`` / ``outputs`` are testbench signal names;
    ``parameters`` are set (by FMU variable name) before every initialization.
    ``start_time`` is the FMU's start time; the master's first step should start there.
    ``FmuPlant.open(path, options)`` takes the same as one ``FmuOptions``.
    """

    interface = "cs"
    _PART = "coSimulation"
    _FMI3_OPTIONS: ClassVar[dict[str, Any]] = {"eventModeUsed": False, "earlyReturnAllowed": False}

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
        self._open(path, plant_options(parameters, mapping, inputs, outputs, period, name,
                                       start_time, label))

    def _open(self, path: str | Path, options: FmuOptions) -> None:
        self._setup(path, options)
        self._load(_check_loadable)
        self._start()

    # -- life cycle --

    def _fmu_class(self) -> type:
        return Fmi3Slave if self._v3 else Fmi2Slave

    def _build_buffers(self) -> None:
        self._build_io_buffers()
        self._flags = (ctypes.c_bool * 3)()  # one array: a C loop writes them by one pointer
        self._last_time = ctypes.c_double()
        self._t = ctypes.c_double()
        self._dt = ctypes.c_double()
        self._true = ctypes.c_bool(True) if self._v3 else ctypes.c_int(1)
        # Prebuilt c_void_p arguments: the cheapest way to pass pointers through ctypes.
        flags, size = ctypes.addressof(self._flags), ctypes.sizeof(ctypes.c_bool)
        (self._p_event, self._p_terminate, self._p_early) = (
            ctypes.c_void_p(flags + i * size) for i in range(3))
        self._p_last = ctypes.c_void_p(ctypes.addressof(self._last_time))

    def _bind(self, fmi: FmiBinding) -> None:
        self._fmi_set, self._fmi_step = fmi.set_real, fmi.do_step

    # -- the per-step path (the status checks inline: a call costs more than a check) --

    def set_inputs(self, values: np.ndarray) -> None:
        if not self._in_vrs:
            return
        self._in_view[:] = values
        if self._v3:
            status = self._fmi_set(self._c, self._in_vr, self._n_in, self._in_buf, self._n_in)
        else:
            status = self._fmi_set(self._c, self._in_vr, self._n_in, self._in_buf)
        if status > 1:
            self._set_failed(status)

    def _set_failed(self, status: int) -> NoReturn:
        raise RunError(f"{self.label}: setting inputs {', '.join(self.inputs)} failed "
                       f"({status_name(status)}){self._last_message()}")

    def do_step(self, t: float, dt: float) -> None:
        self._t.value = t
        self._dt.value = dt
        if self._v3:
            status = self._fmi_step(self._c, self._t, self._dt, self._true, self._p_event,
                                    self._p_terminate, self._p_early, self._p_last)
            if status <= 1 and not self._flags[1]:
                return
        else:
            status = self._fmi_step(self._c, self._t, self._dt, self._true)
            if status <= 1:
                return
        self._step_failed(status, t, dt)

    def _step_failed(self, status: int, t: float, dt: float) -> NoReturn:
        """A doStep from ``t`` that did not simply succeed: the FMU asks to end the run
        (SimulationEnded), else it failed (RunError)."""
        if self._v3:
            if status <= 2 and self._flags[1]:  # terminateSimulation (OK, or with discard)
                self._end(self._last_time.value, t, dt)
        elif status == 2 and self._fmi2_terminated():
            self._end(self._fmi2_last_successful_time(t), t, dt)
        raise RunError(f"{self.label}: doStep from t = {t:.6g} s (step {dt:g} s) failed with "
                       f"status {status_name(status)}{self._last_message()}")

    # -- what a compiled loop needs to step this FMU without Python --

    def compiled_step(self) -> CompiledStep | None:
        """The FMI functions, instance, value references and this plant's own buffers, for
        ``testbench.master.fast_loop``; None when the plant is closed, has ended, or a
        subclass changes the step path (then only the Python path is exact)."""
        own = all(getattr(type(self), m) is getattr(FmuPlant, m)
                  for m in ("set_inputs", "do_step", "get_outputs"))
        if not own or self._state["slave"] is None or "do_step" in self.__dict__:
            return None
        fmi = self._fmi
        return CompiledStep(
            self._v3, fmi.component,
            *(ctypes.cast(fn, ctypes.c_void_p).value for fn in
              (fmi.set_real, fmi.get_real, fmi.do_step)),
            ctypes.addressof(self._in_vr), ctypes.addressof(self._in_buf), len(self._in_vrs),
            ctypes.addressof(self._out_vr), ctypes.addressof(self._out_buf),
            len(self._out_vrs), ctypes.addressof(self._flags),
            ctypes.addressof(self._last_time), self._read_failed, self._set_failed,
            self._step_failed)

    # -- the FMU asks to end the simulation (off the step path) --

    def _fmi2_terminated(self) -> bool:
        """FMI 2 after a doStep that returned discard: fmi2GetBooleanStatus(fmi2Terminated),
        the standard's way to ask whether the slave wants to end the simulation."""
        try:
            return bool(self._state["slave"].getBooleanStatus(fmi2Terminated))
        except Exception:  # noqa: BLE001 - an FMU without the status: a plain discard
            return False

    def _fmi2_last_successful_time(self, t: float) -> float:
        """fmi2LastSuccessfulTime, where the slave stopped (``t`` if it cannot say)."""
        try:
            return float(self._state["slave"].getRealStatus(fmi2LastSuccessfulTime))
        except Exception:  # noqa: BLE001 - not every FMU reports it
            return t

    def _end(self, stopped: float, t: float, dt: float) -> None:
        """Raise SimulationEnded at where the FMU stopped (within [t, t + dt]); the plant
        refuses further steps until it is reset."""
        stopped = min(max(stopped, t), t + dt) if math.isfinite(stopped) else t
        self.do_step = self._refuse_ended  # an instance attribute: reset restores the method
        raise SimulationEnded(self.label, stopped, "the FMU asked to end the simulation")

    def _refuse_ended(self, t: float, dt: float) -> None:
        raise RunError(f"{self.label}: cannot step from t = {t:.6g} s: the FMU ended the "
                       f"simulation; reset it to run again")

    def reset(self) -> None:
        if self.__dict__.get("do_step") == self._refuse_ended:
            del self.do_step
        super().reset()

    def __repr__(self) -> str:
        return (f"FmuPlant({str(self.path)!r}, FMI {self.info.description.fmiVersion}, "
                f"inputs={self.inputs}, outputs={self.outputs})")
