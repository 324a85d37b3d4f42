"""A Plant backed by a Co-Simulation FMU (FMI 2.0 or 3.0), driven through fmpy.

The FMU is checked, extracted and instantiated once; ``reset`` uses the FMU's own reset and
re-applies the parameters. The per-step path (``set_inputs``, ``do_step``, ``get_outputs``)
calls the FMI functions through ctypes with every argument built once, not fmpy's
``setReal`` / ``getReal`` (which build new arrays and lists on every call): a step costs
about 2-3 us instead of 5-8 us on this kind of machine (``benchmarks/fmu_step.py``).
What it shares with the Model Exchange plant (reading and checking the FMU, the variable
and parameter checks, extraction and cleanup, instantiation, initialization, reset,
get_outputs) is in ``testbench.fmi.common``.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from testbench.core.errors import ModelError, RunError
from testbench.fmi.common import (
    FmuFile,  # FmuFile and read_fmu live in fmu_common; importable from here as before
    _check_binary,
    _FmuBase,
    _library_entry,
    _status_name,
    read_fmu,
)

# --- checking the FMU ------------------------------------------------------------------------

def _check_loadable(info: FmuFile) -> None:
    """Co-Simulation interface and a binary for this platform, or a one-line ModelError."""
    md = info.description
    if md.coSimulation is None:
        kinds = "Model Exchange only" if md.modelExchange is not None else "no interface"
        hint = ("run it through Model Exchange (--interface me, or auto)"
                if md.modelExchange is not None else "export the model as an FMI 2.0/3.0 FMU")
        raise ModelError(f"{info.path}: no Co-Simulation interface ({kinds}); {hint}")
    _check_binary(info, "coSimulation")


# --- the plant -------------------------------------------------------------------------------

class FmuPlant(_FmuBase):
    """A Plant that steps a Co-Simulation FMU.

    ``mapping`` maps a testbench signal to an FMU variable (identity by default), e.g.
    ``{"delta": "steer"}``; ``inputs`` / ``outputs`` are testbench signal names;
    ``parameters`` are set (by FMU variable name) before every initialization.
    ``start_time`` is the FMU's start time; the master's first step should start there.
    The checks, life cycle and get_outputs are ``_FmuBase``'s (``testbench.fmi.common``).
    """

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
        self._setup(path, parameters, mapping, inputs, outputs, period, name, start_time, label)
        self._load(_check_loadable)
        self._start()

    # -- life cycle --

    def _fmu_class(self) -> type:
        from fmpy.fmi2 import FMU2Slave
        from fmpy.fmi3 import FMU3Slave

        return FMU3Slave if self._v3 else FMU2Slave

    def _build_buffers(self) -> None:
        self._build_io_buffers()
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

    def __repr__(self) -> str:
        return (f"FmuPlant({str(self.path)!r}, FMI {self.info.description.fmiVersion}, "
                f"inputs={self.inputs}, outputs={self.outputs})")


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
