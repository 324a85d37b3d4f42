"""A Plant backed by a Model Exchange FMU (FMI 2.0 or 3.0): the master integrates it.

Between communication points ``FmuMePlant`` integrates the FMU's continuous states itself,
with a fixed-step classic RK4 (substeps of ``step``, by default 1 ms: an interval of length
L between events takes ceil(L / step - 1e-9) equal substeps, the rule of the kinematic
bicycle's own doStep, so its CS and ME runs agree bit for bit) or with CVODE (SUNDIALS, the
build bundled with fmpy, driven through its ctypes libraries with a stop time at every
segment end and root finding on the event indicators; one step per call when the FMU needs
completedIntegratorStep after every step, else straight to the segment end).

Events follow the FMI 2.0 / 3.0 Model Exchange calling sequence:

- input events: inputs are held over a communication interval; when they change, the master
  enters event mode at the interval's start, sets them and iterates (the standard's
  "external event": a continuous-time input with a discontinuous change);
- time events: the FMU's nextEventTime ends an integration segment; the event is handled
  there (at the communication point when it falls within 1e-12 s of one);
- state events: a change of domain of an event indicator ((z > 0) != (z_prev > 0)) is
  located by CVODE's root finding or, for RK4, by bisection over the substep (re-stepping
  RK4 from the substep's start, to ``event_tolerance``), then the states at the event are
  set, ``completedIntegratorStep`` is called, and event mode is entered;
- step events: ``completedIntegratorStep`` (after every accepted RK4 substep or CVODE step,
  when the FMU needs it) asking for event mode.

An event iteration is: enterEventMode, (inputs,) newDiscreteStates / updateDiscreteStates
until no new discrete states are needed (or the FMU asks to terminate: RunError), then
enterContinuousTimeMode, re-read the states and nominals, read the next event time, and
restart the integrator. ``open_fmu_plant`` picks Co-Simulation or Model Exchange.
"""

from __future__ import annotations

import collections
import ctypes
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from testbench.core.blocks import Plant
from testbench.core.errors import ModelError, RunError, ScenarioError
from testbench.fmi.common import (
    FmuFile,
    _check_binary,
    _double_buffer,
    _FmuBase,
    _status_name,
    read_fmu,
)
from testbench.fmi.cs_plant import FmuPlant
from testbench.core.suggest import did_you_mean

SOLVERS = ("rk4", "cvode")
INTERFACES = ("auto", "cs", "me")
CVODE_METHODS = ("bdf", "adams")

_TIME_EPS = 1e-12
"""Relative closeness (times max(1, |t|)) under which two instants are the same."""


# --- settings --------------------------------------------------------------------------------

@dataclass(frozen=True)
class MeSolverSettings:
    """How an FmuMePlant integrates between communication points and locates events."""

    solver: str = "rk4"
    """``"rk4"`` (fixed step) or ``"cvode"`` (adaptive, variable order)."""
    step: float | None = None
    """RK4: largest substep (s); None: 1 ms, or period / ``substeps`` when that is given."""
    substeps: int | None = None
    """RK4: instead of ``step``, n equal substeps per communication step."""
    rtol: float = 1e-8
    """CVODE relative tolerance (also passed to the FMU as its tolerance). Tight by default:
    every event (an input that changes is one) restarts CVODE, and the local errors of the
    restarts add up (the bicycle under the PID overtake: 1.7e-5 m at 1e-8, 3e-4 m at 1e-6)."""
    atol: float | None = None
    """CVODE absolute tolerance for every state; None: rtol * the FMU's nominal of each."""
    method: str = "bdf"
    """CVODE linear multistep method: ``"bdf"`` (stiff, Newton with a dense Jacobian by
    differences, fmpy's choice) or ``"adams"`` (non-stiff, fixed-point iteration)."""
    max_step: float | None = None
    """CVODE largest internal step (s); None: no limit."""
    max_steps: int = 100_000
    """Integrator steps (RK4 substeps, CVODE steps) allowed per communication interval."""
    event_tolerance: float = 1e-12
    """RK4: width (s) to which bisection brackets a state event."""
    max_event_iterations: int = 1000
    """newDiscreteStates / updateDiscreteStates calls allowed in one event."""
    max_events: int = 10_000
    """Events allowed within one communication interval (guards against chattering)."""

    def check(self, where: str) -> None:
        """One-line ScenarioError for a setting that cannot work."""
        if self.solver not in SOLVERS:
            raise ScenarioError(f"{where}: solver {self.solver!r} is not known"
                                f"{did_you_mean(str(self.solver), SOLVERS)}; use "
                                f"{' or '.join(repr(s) for s in SOLVERS)}")
        if self.method not in CVODE_METHODS:
            raise ScenarioError(f"{where}: CVODE method {self.method!r} is not known"
                                f"{did_you_mean(str(self.method), CVODE_METHODS)}; use "
                                f"{' or '.join(repr(s) for s in CVODE_METHODS)}")
        if self.step is not None and self.substeps is not None:
            raise ScenarioError(f"{where}: give the RK4 step ({self.step:g} s) or substeps "
                                f"({self.substeps}), not both")
        for name in ("step", "max_step"):
            value = getattr(self, name)
            if value is not None and not (_real(value) and math.isfinite(value) and value > 0):
                raise ScenarioError(f"{where}: solver {name} must be a finite number of seconds "
                                    f"> 0, got {value!r}")
        for name in ("substeps", "max_steps", "max_event_iterations", "max_events"):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
                raise ScenarioError(f"{where}: solver {name} must be a whole number >= 1, "
                                    f"got {value!r}")
        if not (_real(self.rtol) and 0 < self.rtol < 1):
            raise ScenarioError(f"{where}: rtol must be a number in (0, 1), got {self.rtol!r}")
        if self.atol is not None and not (_real(self.atol) and math.isfinite(self.atol)
                                          and self.atol > 0):
            raise ScenarioError(f"{where}: atol must be a finite number > 0, got {self.atol!r}")
        if not (_real(self.event_tolerance) and math.isfinite(self.event_tolerance)
                and self.event_tolerance > 0):
            raise ScenarioError(f"{where}: event_tolerance must be a finite number of seconds "
                                f"> 0, got {self.event_tolerance!r}")

    def rk4_step(self, dt: float) -> float:
        """The largest RK4 substep for a communication step ``dt``."""
        if self.step is not None:
            return float(self.step)
        if self.substeps is not None:
            return dt / self.substeps
        return 1e-3


def _real(value: Any) -> bool:
    return isinstance(value, (int, float, np.floating, np.integer)) and not isinstance(value, bool)


# --- reading and checking the FMU ------------------------------------------------------------

def _check_me_loadable(info: FmuFile) -> None:
    """Model Exchange interface and a binary for this platform, or a one-line ModelError."""
    md = info.description
    if md.modelExchange is None:
        kinds = "Co-Simulation only" if md.coSimulation is not None else "no interface"
        raise ModelError(f"{info.path}: no Model Exchange interface ({kinds}); run it with "
                         f"interface 'cs' or 'auto', or export the model as a Model Exchange FMU")
    _check_binary(info, "modelExchange")


# --- RK4 arithmetic --------------------------------------------------------------------------

_SCALAR_MAX_STATES = 8
"""Up to this many states, plain float loops over the ctypes buffers beat numpy's per-call
overhead (about 2x for 3 states); both do the same IEEE operations in the same order."""


def _rk4_kernels(x: Any, xs: Any, k1: Any, k2: Any, k3: Any, k4: Any, nx: int,
                 arrays: tuple[np.ndarray, ...]):
    """``stage(base, k, f)``: xs = base + f k; ``advance(dst, base, sixth)``:
    dst = base + sixth (k1 + 2 k2 + 2 k3 + k4), in model.c's order of operations.

    ``x, xs, k1..k4`` are ctypes buffers, ``arrays`` numpy views of the same memory
    (x, xs, k1, k2, k3, k4, acc, tmp); ``base`` / ``dst`` are x or x0 of either kind."""
    if nx <= _SCALAR_MAX_STATES:
        r = range(nx)

        def stage(base: Any, k: Any, f: float) -> None:
            for j in r:
                xs[j] = base[j] + f * k[j]

        def advance(dst: Any, base: Any, sixth: float) -> None:
            for j in r:
                dst[j] = base[j] + sixth * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])

        return stage, advance
    _, vxs, v1, v2, v3, v4, acc, tmp = arrays
    multiply, add = np.multiply, np.add

    def stage_np(base: Any, k: Any, f: float) -> None:
        multiply(k, f, out=vxs)
        add(base, vxs, out=vxs)

    def advance_np(dst: Any, base: Any, sixth: float) -> None:
        multiply(v2, 2.0, out=acc)
        add(v1, acc, out=acc)
        multiply(v3, 2.0, out=tmp)
        add(acc, tmp, out=acc)
        add(acc, v4, out=acc)
        multiply(acc, sixth, out=acc)
        add(base, acc, out=dst)

    return stage_np, advance_np


# --- the FMI calls of one instance -----------------------------------------------------------

class _Calls:
    """The Model Exchange functions of one FMU instance as bare ctypes function objects.

    Like FmuPlant's step path, every argument is a prebuilt ctypes object, so a call
    converts nothing. The functions for CVODE's callbacks get argtypes instead, because there
    the pointers arrive as Python ints.
    """

    def __init__(self, model: Any, v3: bool, nx: int, nz: int) -> None:
        dll = model.dll
        raw = lambda name: dll._FuncPtr((name, dll))  # noqa: E731
        p = "fmi3" if v3 else "fmi2"
        self.names = {
            "set_real": "fmi3SetFloat64" if v3 else "fmi2SetReal",
            "get_real": "fmi3GetFloat64" if v3 else "fmi2GetReal",
            "set_time": p + "SetTime",
            "set_x": p + "SetContinuousStates",
            "get_dx": "fmi3GetContinuousStateDerivatives" if v3 else "fmi2GetDerivatives",
            "get_z": p + "GetEventIndicators",
            "get_x": p + "GetContinuousStates",
            "get_nominals": p + "GetNominalsOfContinuousStates",
            "completed": p + "CompletedIntegratorStep",
            "enter_event": p + "EnterEventMode",
            "update": "fmi3UpdateDiscreteStates" if v3 else "fmi2NewDiscreteStates",
            "enter_ct": p + "EnterContinuousTimeMode",
            "reset": p + "Reset",
        }
        for attr, name in self.names.items():
            fn = raw(name)
            fn.restype = ctypes.c_int
            setattr(self, attr, fn)
        # For CVODE's callbacks (pointer arguments arrive as ints).
        self.cb_set_time = raw(p + "SetTime")
        self.cb_set_time.argtypes = [ctypes.c_void_p, ctypes.c_double]
        for attr in ("cb_set_x", "cb_get_dx", "cb_get_z"):
            fn = raw(self.names[attr[3:]])
            fn.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
            setattr(self, attr, fn)
        for fn in (self.cb_set_time, self.cb_set_x, self.cb_get_dx, self.cb_get_z):
            fn.restype = ctypes.c_int
        self.c = ctypes.c_void_p(model.component)
        self.c_int = model.component
        self.v3 = v3
        self.n_x = ctypes.c_size_t(nx)
        self.n_z = ctypes.c_size_t(nz)
        self.time = ctypes.c_double()
        true = ctypes.c_bool(True) if v3 else ctypes.c_int(1)
        self.no_set_prior = true
        flag = ctypes.c_bool if v3 else ctypes.c_int
        self.step_flags = (flag(), flag())  # enterEventMode, terminateSimulation
        self.p_step_flags = tuple(ctypes.c_void_p(ctypes.addressof(f)) for f in self.step_flags)
        if v3:
            self.event_flags = tuple(ctypes.c_bool() for _ in range(5))
            self.next_time = ctypes.c_double()
            self.p_update = tuple(ctypes.c_void_p(ctypes.addressof(f))
                                  for f in (*self.event_flags, self.next_time))
        else:
            from fmpy.fmi2 import fmi2EventInfo

            self.event_info = fmi2EventInfo()
            self.p_update = (ctypes.c_void_p(ctypes.addressof(self.event_info)),)

    def update_discrete(self) -> tuple[int, bool, bool, bool, bool, bool, float]:
        """newDiscreteStates / updateDiscreteStates: status, needed, terminate, nominals
        changed, values changed, next event time defined, next event time."""
        status = self.update(self.c, *self.p_update)
        if self.v3:
            f = self.event_flags
            return (status, f[0].value, f[1].value, f[2].value, f[3].value, f[4].value,
                    self.next_time.value)
        e = self.event_info
        return (status, bool(e.newDiscreteStatesNeeded), bool(e.terminateSimulation),
                bool(e.nominalsOfContinuousStatesChanged),
                bool(e.valuesOfContinuousStatesChanged), bool(e.nextEventTimeDefined),
                e.nextEventTime)


# --- CVODE -----------------------------------------------------------------------------------

_CV_ADAMS, _CV_BDF = 1, 2
_CV_NORMAL, _CV_ONE_STEP = 1, 2
_CV_TSTOP_RETURN, _CV_ROOT_RETURN = 1, 2


def _sundials() -> dict[str, Any]:
    """Fresh function objects of the SUNDIALS libraries bundled with fmpy (fmpy's own keep
    their argtypes; these get ours). Loading fmpy.sundials checks the SUNDIALS version."""
    import fmpy.sundials  # noqa: F401  (version check)
    from fmpy.sundials import libraries as libs

    vp, i, d, L = ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_long
    table = {
        # name: (library, restype, argtypes)
        "SUNContext_Create": (libs.sundials_core, i, [i, vp]),
        "SUNContext_Free": (libs.sundials_core, i, [vp]),
        "SUNContext_ClearErrHandlers": (libs.sundials_core, i, [vp]),
        "SUNContext_PushErrHandler": (libs.sundials_core, i, [vp, vp, vp]),
        "N_VNew_Serial": (libs.sundials_nvecserial, vp, [ctypes.c_int64, vp]),
        "N_VDestroy": (libs.sundials_core, None, [vp]),
        "N_VGetArrayPointer": (libs.sundials_core, vp, [vp]),
        "SUNDenseMatrix": (libs.sundials_sunmatrixdense, vp, [ctypes.c_int64, ctypes.c_int64, vp]),
        "SUNMatDestroy": (libs.sundials_core, None, [vp]),
        "SUNLinSol_Dense": (libs.sundials_sunlinsoldense, vp, [vp, vp, vp]),
        "SUNLinSolFree": (libs.sundials_core, i, [vp]),
        "SUNNonlinSol_FixedPoint": (libs.sundials_cvode, vp, [vp, i, vp]),
        "SUNNonlinSolFree": (libs.sundials_core, i, [vp]),
        "CVodeCreate": (libs.sundials_cvode, vp, [i, vp]),
        "CVodeInit": (libs.sundials_cvode, i, [vp, vp, d, vp]),
        "CVodeReInit": (libs.sundials_cvode, i, [vp, d, vp]),
        "CVodeSVtolerances": (libs.sundials_cvode, i, [vp, d, vp]),
        "CVodeRootInit": (libs.sundials_cvode, i, [vp, i, vp]),
        "CVodeSetLinearSolver": (libs.sundials_cvode, i, [vp, vp, vp]),
        "CVodeSetNonlinearSolver": (libs.sundials_cvode, i, [vp, vp]),
        "CVodeSetMaxStep": (libs.sundials_cvode, i, [vp, d]),
        "CVodeSetMaxNumSteps": (libs.sundials_cvode, i, [vp, L]),
        "CVodeSetNoInactiveRootWarn": (libs.sundials_cvode, i, [vp]),
        "CVodeSetStopTime": (libs.sundials_cvode, i, [vp, d]),
        "CVode": (libs.sundials_cvode, i, [vp, d, vp, vp, i]),
        "CVodeGetNumRhsEvals": (libs.sundials_cvode, i, [vp, vp]),
        "CVodeGetNumSteps": (libs.sundials_cvode, i, [vp, vp]),
        "CVodeFree": (libs.sundials_cvode, None, [vp]),
    }
    out = {}
    for name, (lib, restype, argtypes) in table.items():
        fn = lib._FuncPtr((name, lib))
        fn.restype = restype
        fn.argtypes = argtypes
        out[name] = fn
    return out


_RHS_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p,
                           ctypes.c_void_p)
_ROOT_FN = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_double, ctypes.c_void_p, ctypes.c_void_p,
                            ctypes.c_void_p)
_ERR_FN = ctypes.CFUNCTYPE(None, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                           ctypes.c_char_p, ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)


class _CVode:
    """CVODE on an FMU's continuous states.

    The right-hand side and root callbacks call the FMU directly (setTime,
    setContinuousStates, getDerivatives / getEventIndicators) and hold no reference to the
    plant, so the plant can be collected and this freed. A failed FMU call is remembered
    (``failure``) and reported to CVODE as unrecoverable, or as recoverable for a discard, so
    CVODE retries with a smaller step.
    """

    def __init__(self, calls: _Calls, nx: int, nz: int, settings: MeSolverSettings,
                 t0: float, x0: np.ndarray, nominals: np.ndarray) -> None:
        self._handles: dict[str, Any] = {}
        self.sun = _sundials()
        try:
            self._create(calls, nx, nz, settings, t0, x0, nominals)
        except BaseException:
            self.free()
            raise

    def _create(self, calls: _Calls, nx: int, nz: int, settings: MeSolverSettings,
                t0: float, x0: np.ndarray, nominals: np.ndarray) -> None:
        sun = self.sun
        self.nx, self.nz = nx, nz
        self.settings = settings
        self.failure: tuple[str, int, float] | None = None
        self.message = ""
        ctx = ctypes.c_void_p()
        self._check(sun["SUNContext_Create"](0, ctypes.byref(ctx)), "SUNContext_Create",
                    ModelError)
        self._handles["ctx"] = ctx
        # Replace SUNDIALS' default handler (it prints to stderr) by one that keeps the text.
        self._err_cb = _ERR_FN(self._on_error)
        sun["SUNContext_ClearErrHandlers"](ctx)
        sun["SUNContext_PushErrHandler"](ctx, ctypes.cast(self._err_cb, ctypes.c_void_p), None)
        self.y = sun["N_VNew_Serial"](nx, ctx)
        self._handles["y"] = self.y
        self.abstol = sun["N_VNew_Serial"](nx, ctx)
        self._handles["abstol"] = self.abstol
        self.y_ptr = sun["N_VGetArrayPointer"](self.y)
        self.y_view = np.ctypeslib.as_array((ctypes.c_double * nx).from_address(self.y_ptr))
        self.atol_view = np.ctypeslib.as_array(
            (ctypes.c_double * nx).from_address(sun["N_VGetArrayPointer"](self.abstol)))
        method = _CV_BDF if settings.method == "bdf" else _CV_ADAMS
        self.mem = sun["CVodeCreate"](method, ctx)
        if not self.mem:
            raise ModelError("CVODE: CVodeCreate failed (out of memory?)")

        def checked(flag: int, what: str) -> None:
            self._check(flag, what, ModelError)

        self._handles["mem"] = self.mem
        self._rhs_cb = _RHS_FN(self._make_rhs(calls))
        self.y_view[:] = x0
        checked(sun["CVodeInit"](self.mem, ctypes.cast(self._rhs_cb, ctypes.c_void_p), t0,
                                 self.y), "CVodeInit")
        self.set_tolerances(nominals, ModelError)
        if nz > 0:
            self._root_cb = _ROOT_FN(self._make_root(calls))
            checked(sun["CVodeRootInit"](self.mem, nz,
                                         ctypes.cast(self._root_cb, ctypes.c_void_p)),
                    "CVodeRootInit")
            sun["CVodeSetNoInactiveRootWarn"](self.mem)
        if method == _CV_BDF:
            self.A = sun["SUNDenseMatrix"](nx, nx, ctx)
            self._handles["A"] = self.A
            self.LS = sun["SUNLinSol_Dense"](self.y, self.A, ctx)
            self._handles["LS"] = self.LS
            checked(sun["CVodeSetLinearSolver"](self.mem, self.LS, self.A),
                    "CVodeSetLinearSolver")
        else:
            self.NLS = sun["SUNNonlinSol_FixedPoint"](self.y, 0, ctx)
            self._handles["NLS"] = self.NLS
            checked(sun["CVodeSetNonlinearSolver"](self.mem, self.NLS),
                    "CVodeSetNonlinearSolver")
        if settings.max_step is not None:
            checked(sun["CVodeSetMaxStep"](self.mem, settings.max_step), "CVodeSetMaxStep")
        checked(sun["CVodeSetMaxNumSteps"](self.mem, settings.max_steps), "CVodeSetMaxNumSteps")
        self.tret = ctypes.c_double()
        self.p_tret = ctypes.byref(self.tret)
        self._counter = ctypes.c_long()

    def _on_error(self, line, func, file, msg, code, user_data, ctx) -> None:
        self.message = (msg or b"").decode("utf-8", "replace").strip()

    def _check(self, flag: int, what: str, error: type[Exception] = RunError) -> None:
        if flag < 0:
            detail = f": {self.message}" if self.message else ""
            raise error(f"CVODE: {what} failed (flag {flag}){detail}")

    def _make_rhs(self, calls: _Calls):
        set_time, set_x, get_dx = calls.cb_set_time, calls.cb_set_x, calls.cb_get_dx
        data = self.sun["N_VGetArrayPointer"]
        c, nx = calls.c_int, self.nx
        pointers: dict[int, int] = {}
        names = calls.names
        solver = self

        def rhs(t: float, y: int, ydot: int, user_data: Any) -> int:
            py = pointers.get(y)
            if py is None:
                py = pointers[y] = data(y)
            pd = pointers.get(ydot)
            if pd is None:
                pd = pointers[ydot] = data(ydot)
            status = set_time(c, t)
            if status <= 1:
                status = set_x(c, py, nx)
                if status <= 1:
                    status = get_dx(c, pd, nx)
                    if status <= 1:
                        return 0
                    name = names["get_dx"]
                else:
                    name = names["set_x"]
            else:
                name = names["set_time"]
            if status == 2:  # discard: CVODE retries with a smaller step
                return 1
            solver.failure = (name, status, t)
            return -1

        return rhs

    def _make_root(self, calls: _Calls):
        set_time, set_x, get_z = calls.cb_set_time, calls.cb_set_x, calls.cb_get_z
        data = self.sun["N_VGetArrayPointer"]
        c, nx, nz = calls.c_int, self.nx, self.nz
        pointers: dict[int, int] = {}
        names = calls.names
        solver = self

        def root(t: float, y: int, gout: int, user_data: Any) -> int:
            py = pointers.get(y)
            if py is None:
                py = pointers[y] = data(y)
            status = set_time(c, t)
            name = names["set_time"]
            if status <= 1:
                status, name = set_x(c, py, nx), names["set_x"]
                if status <= 1:
                    status, name = get_z(c, gout, nz), names["get_z"]
                    if status <= 1:
                        return 0
            solver.failure = (name, status, t)
            return -1

        return root

    def set_tolerances(self, nominals: np.ndarray, error: type[Exception] = RunError) -> None:
        s = self.settings
        if s.atol is not None:
            self.atol_view[:] = s.atol
        else:
            self.atol_view[:] = s.rtol * nominals
        self._check(self.sun["CVodeSVtolerances"](self.mem, s.rtol, self.abstol),
                    "CVodeSVtolerances", error)

    def reinit(self, t0: float, x0: np.ndarray) -> None:
        self.y_view[:] = x0
        self._check(self.sun["CVodeReInit"](self.mem, t0, self.y), "CVodeReInit")

    def set_stop_time(self, t_stop: float) -> None:
        self._check(self.sun["CVodeSetStopTime"](self.mem, t_stop), "CVodeSetStopTime")

    def advance(self, t_stop: float, one_step: bool) -> int:
        """One CVode call towards t_stop: the flag; the time in ``tret``, states in ``y_view``."""
        self.failure = None
        self.message = ""
        return self.sun["CVode"](self.mem, t_stop, self.y, self.p_tret,
                                 _CV_ONE_STEP if one_step else _CV_NORMAL)

    def counters(self) -> tuple[int, int]:
        """Integrator steps and right-hand-side evaluations so far (since creation)."""
        self.sun["CVodeGetNumSteps"](self.mem, ctypes.byref(self._counter))
        steps = self._counter.value
        self.sun["CVodeGetNumRhsEvals"](self.mem, ctypes.byref(self._counter))
        return steps, self._counter.value

    def free(self) -> None:
        """Release CVODE's memory, its solvers, vectors and context; safe to call twice."""
        h, sun = self._handles, self.sun
        if "mem" in h:
            sun["CVodeFree"](ctypes.byref(ctypes.c_void_p(h.pop("mem"))))
        if "LS" in h:
            sun["SUNLinSolFree"](h.pop("LS"))
        if "A" in h:
            sun["SUNMatDestroy"](h.pop("A"))
        if "NLS" in h:
            sun["SUNNonlinSolFree"](h.pop("NLS"))
        for key in ("y", "abstol"):
            if key in h:
                sun["N_VDestroy"](h.pop(key))
        if "ctx" in h:
            sun["SUNContext_Free"](ctypes.byref(h.pop("ctx")))


# --- the plant -------------------------------------------------------------------------------

class FmuMePlant(_FmuBase):
    """A Plant that integrates a Model Exchange FMU (FMI 2.0 or 3.0) between steps.

    Constructed like ``FmuPlant`` (``mapping`` maps a testbench signal to an FMU variable,
    ``parameters`` are set by FMU variable name before every initialization) plus the
    integrator: ``solver`` ``"rk4"`` or ``"cvode"``, ``solver_step`` (RK4 substep, s) or
    ``substeps`` (per communication step), ``rtol`` / ``atol`` (CVODE); ``settings`` gives
    all of them at once (a ``MeSolverSettings``; the keyword arguments override it).

    ``events`` counts the events handled (input, time, state, step) since the last reset;
    ``event_log`` keeps the time and kind of the last 10 000 time and state events.
    The variable checks and their messages, extraction and cleanup, instantiation, parameters,
    reset and get_outputs are ``_FmuBase``'s (``testbench.fmi.common``), shared with FmuPlant.
    """

    interface = "me"
    _PART = "modelExchange"
    _INSTANTIATE_WHAT = " for Model Exchange"

    def __init__(
        self,
        path: str | Path,
        parameters: Mapping[str, float] | None = None,
        mapping: Mapping[str, str] | None = None,
        inputs: Sequence[str] = ("delta",),
        outputs: Sequence[str] = ("x", "y", "theta"),
        period: float = 0.01,
        name: str = "plant",
        solver: str | None = None,
        solver_step: float | None = None,
        substeps: int | None = None,
        rtol: float | None = None,
        atol: float | None = None,
        settings: MeSolverSettings | None = None,
        start_time: float = 0.0,
        label: str | None = None,
    ) -> None:
        self._setup(path, parameters, mapping, inputs, outputs, period, name, start_time, label)
        overrides = {k: v for k, v in (("solver", solver), ("step", solver_step),
                                        ("substeps", substeps), ("rtol", rtol), ("atol", atol))
                     if v is not None}
        base = settings or MeSolverSettings()
        if "step" in overrides:
            base = replace(base, substeps=None)
        elif "substeps" in overrides:
            base = replace(base, step=None)
        self.settings = replace(base, **overrides)
        self.settings.check(self.label)
        self.events: collections.Counter = collections.Counter()
        self.event_log: collections.deque = collections.deque(maxlen=10_000)
        """(time, kind) of recent time and state events (input and step events are counted)."""

        self._load(_check_me_loadable)
        md = self.info.description
        self.nx = int(md.numberOfContinuousStates)
        self.nz = int(md.numberOfEventIndicators)
        self._needs_completed = bool(md.modelExchange.needsCompletedIntegratorStep)
        self._use_cvode = self.settings.solver == "cvode" and self.nx > 0
        # An archive error's full text, where the Co-Simulation plant gives its first line.
        self._start(extract_detail=str)

    # -- life cycle --

    def _build_buffers(self) -> None:
        self._build_io_buffers()
        n_in, nx, nz = len(self._in_vrs), self.nx, self.nz
        buffer = _double_buffer  # (ctypes array, numpy view, address)
        self._pending = np.full(n_in, np.nan)
        """Inputs given by set_inputs for the next interval."""
        self._applied = np.full(n_in, np.nan)
        """Inputs the FMU has (NaN before the first set_inputs: its start values)."""
        self._has_pending = False
        # States and RK4 work vectors; every one a ctypes buffer with a numpy view.
        (self._x_buf, self._x, self._p_x) = buffer(nx)
        (self._x0_buf, self._x0, self._p_x0) = buffer(nx)
        (self._xs_buf, self._xs, self._p_xs) = buffer(nx)
        ks = [buffer(nx) for _ in range(4)]
        self._k_bufs = tuple(k[0] for k in ks)
        (self._k1, self._k2, self._k3, self._k4) = (k[1] for k in ks)
        (self._p_k1, self._p_k2, self._p_k3, self._p_k4) = (k[2] for k in ks)
        (_, self._nominals, self._p_nominals) = buffer(nx)
        (_, self._z, self._p_z) = buffer(nz)
        acc, tmp = np.zeros(nx), np.zeros(nx)
        scalar = nx <= _SCALAR_MAX_STATES
        self._stage, self._advance = _rk4_kernels(
            self._x_buf, self._xs_buf, *self._k_bufs, nx,
            (self._x, self._xs, self._k1, self._k2, self._k3, self._k4, acc, tmp))
        # The operands the kernels take: the ctypes buffers (scalar loops) or numpy views.
        self._kx = (self._x_buf, self._x0_buf, *self._k_bufs) if scalar else (
            self._x, self._x0, self._k1, self._k2, self._k3, self._k4)
        self._z_positive = np.zeros(nz, dtype=bool)

    def _fmu_class(self) -> type:
        from fmpy.fmi2 import FMU2Model
        from fmpy.fmi3 import FMU3Model

        return FMU3Model if self._v3 else FMU2Model

    def _bind(self, model: Any) -> None:
        """The FMI calls of a new instance (``_Calls``); FMI 3 checks the binary's sizes."""
        if self._v3:
            nx, nz = model.getNumberOfContinuousStates(), model.getNumberOfEventIndicators()
            if (nx, nz) != (self.nx, self.nz):
                raise ModelError(f"{self.label}: the model description declares {self.nx} "
                                 f"continuous states and {self.nz} event indicators, the binary "
                                 f"reports {nx} and {nz}; export the FMU again")
        self._calls = calls = _Calls(model, self._v3, self.nx, self.nz)
        # What _FmuBase's reset and get_outputs call.
        self._c, self._fmi_get, self._fmi_reset = calls.c, calls.get_real, calls.reset

    def _initialize(self) -> None:
        """Parameters, initialization mode, the initial event iteration; then the FMU is in
        continuous-time mode at start_time with states, nominals and indicators read."""
        s = self.settings
        super()._initialize(s.rtol if self._use_cvode else None)
        self._failed: str | None = None
        self._time = self.start_time
        self._next_event: float | None = None
        self.events.clear()
        self.event_log.clear()
        self._applied[:] = np.nan
        self._has_pending = False
        try:
            # Right after initialization the FMU is in event mode (FMI 2 and 3 alike).
            self._event_iteration(self.start_time, in_event_mode=True)
        except RunError as error:
            raise ModelError(f"{error}; the initial event iteration failed") from None
        if self._use_cvode:
            solver = self._state.get("cvode")
            if solver is None:
                self._state["cvode"] = _CVode(self._calls, self.nx, self.nz, s, self._time,
                                              self._x, self._nominals)
            else:
                solver.set_tolerances(self._nominals)
                solver.reinit(self._time, self._x)
        self._restart = False

    def _free_instance(self) -> None:
        """CVODE first (its callbacks call the old instance), then the instance."""
        solver = self._state.pop("cvode", None)
        if solver is not None:
            solver.free()
        super()._free_instance()

    # -- FMI calls with one-line errors --

    def _fail(self, what: str, status: int, t: float) -> RunError:
        """The RunError for a failed call; the plant refuses to step after it."""
        name = self._calls.names.get(what, what)
        self._failed = f"{name} failed at t = {t:.6g} s"
        return RunError(f"{self.label}: {name} at t = {t:.6g} s failed with status "
                        f"{_status_name(status)}{self._last_message()}")

    def _read_states(self, t: float) -> None:
        calls = self._calls
        if self.nx:
            status = calls.get_x(calls.c, self._p_x, calls.n_x)
            if status > 1:
                raise self._fail("get_x", status, t)

    def _read_indicators(self, t: float) -> None:
        calls = self._calls
        if self.nz:
            status = calls.get_z(calls.c, self._p_z, calls.n_z)
            if status > 1:
                raise self._fail("get_z", status, t)
            np.greater(self._z, 0.0, out=self._z_positive)

    def _event_iteration(self, t: float, in_event_mode: bool = False,
                         apply_inputs: bool = False) -> None:
        """Handle an event at t: event mode, inputs, discrete-state iteration, back to
        continuous-time mode with states, nominals, indicators and next event time read."""
        calls, c = self._calls, self._calls.c
        if not in_event_mode:
            status = calls.enter_event(c)
            if status > 1:
                raise self._fail("enter_event", status, t)
        if apply_inputs:
            self._apply_inputs(t)
        for _ in range(self.settings.max_event_iterations):
            status, needed, terminate, nominals, values, defined, next_time = \
                calls.update_discrete()
            if status > 1:
                raise self._fail("update", status, t)
            if terminate:
                self._failed = f"the FMU asked to terminate at t = {t:.6g} s"
                raise RunError(f"{self.label}: the FMU asked to terminate the simulation at "
                               f"t = {t:.6g} s{self._last_message()}")
            if not needed:
                break
        else:
            self._failed = f"the event iteration at t = {t:.6g} s did not converge"
            raise RunError(f"{self.label}: the event iteration at t = {t:.6g} s did not "
                           f"converge in {self.settings.max_event_iterations} "
                           f"{calls.names['update']} calls")
        status = calls.enter_ct(c)
        if status > 1:
            raise self._fail("enter_ct", status, t)
        # The states are read after every event (one call; the flag is trusted for nominals).
        self._read_states(t)
        if self.nx and (nominals or in_event_mode):
            status = calls.get_nominals(c, self._p_nominals, calls.n_x)
            if status > 1:
                raise self._fail("get_nominals", status, t)
            # The standard requires nominals > 0; a broken one would break CVODE's tolerances.
            bad = ~(np.isfinite(self._nominals) & (self._nominals > 0))
            self._nominals[bad] = 1.0
            if "cvode" in self._state:
                self._state["cvode"].set_tolerances(self._nominals)
        self._read_indicators(t)
        self._next_event = float(next_time) if defined else None
        self._restart = True

    def _apply_inputs(self, t: float) -> None:
        calls = self._calls
        self._in_view[:] = self._pending
        if self._v3:
            status = calls.set_real(calls.c, self._in_vr, self._n_in, self._in_buf, self._n_in)
        else:
            status = calls.set_real(calls.c, self._in_vr, self._n_in, self._in_buf)
        if status > 1:
            self._failed = f"setting inputs failed at t = {t:.6g} s"
            raise RunError(f"{self.label}: setting inputs {', '.join(self.inputs)} at "
                           f"t = {t:.6g} s failed ({_status_name(status)}){self._last_message()}")
        self._applied[:] = self._pending

    def _set_time(self, t: float) -> None:
        calls = self._calls
        calls.time.value = t
        status = calls.set_time(calls.c, calls.time)
        if status > 1:
            raise self._fail("set_time", status, t)

    def _set_states(self, pointer: ctypes.c_void_p, t: float) -> None:
        calls = self._calls
        if self.nx:
            status = calls.set_x(calls.c, pointer, calls.n_x)
            if status > 1:
                raise self._fail("set_x", status, t)

    def _completed_step(self, t: float) -> bool:
        """completedIntegratorStep when the FMU needs it; True if it asks for event mode."""
        if not self._needs_completed:
            return False
        calls = self._calls
        status = calls.completed(calls.c, calls.no_set_prior, *calls.p_step_flags)
        if status > 1:
            raise self._fail("completed", status, t)
        if calls.step_flags[1].value:
            self._failed = f"the FMU asked to terminate at t = {t:.6g} s"
            raise RunError(f"{self.label}: the FMU asked to terminate the simulation at "
                           f"t = {t:.6g} s{self._last_message()}")
        return bool(calls.step_flags[0].value)

    def _event(self, t: float, kind: str) -> None:
        """An internal event at t (the FMU already at t with its states set)."""
        self.events[kind] += 1
        if kind != "step":
            self.event_log.append((t, kind))
        self._event_iteration(t)

    # -- the per-step path --

    def set_inputs(self, values: np.ndarray) -> None:
        if self._in_vrs:
            self._pending[:] = values
            self._has_pending = True

    def do_step(self, t: float, dt: float) -> None:
        if self._state["slave"] is None:
            raise self._closed()
        if self._failed is not None:
            raise RunError(f"{self.label}: cannot step from t = {t:.6g} s: the plant failed "
                           f"earlier ({self._failed}); reset it")
        if not (dt > 0.0 and math.isfinite(dt) and math.isfinite(t)):
            raise RunError(f"{self.label}: step from t = {t:.6g} s: communication step {dt} "
                           f"must be finite and > 0")
        if abs(t - self._time) > _TIME_EPS * 1e3 * max(1.0, abs(t)):
            raise RunError(f"{self.label}: step from t = {t:.9g} s, but the plant is at "
                           f"t = {self._time:.9g} s; Model Exchange plants step without gaps "
                           f"(reset to start again)")
        # k * step and (k - 1) * step + step may differ in the last bit: never step the FMU
        # back in time over such a difference (the standard forbids going back past the last
        # completed step); start where it is and end at the master's t + dt.
        t_start = max(t, self._time)
        if self._has_pending and not np.array_equal(self._pending, self._applied):
            self.events["input"] += 1
            self._event_iteration(t_start, apply_inputs=True)
        self._has_pending = False
        t_end = t + dt
        self._steps = 0
        if self._use_cvode:
            self._integrate(t_start, t_end, dt, self._cvode_segment)
        else:
            self._h = self.settings.rk4_step(dt)
            self._integrate(t_start, t_end, dt, self._rk4_segment)
        if self.nx and not np.all(np.isfinite(self._x)):
            self._failed = f"the states became non-finite by t = {t_end:.6g} s"
            states = ", ".join(f"{v:g}" for v in self._x)
            raise RunError(f"{self.label}: step from t = {t:.6g} s (step {dt:g} s): the "
                           f"continuous states became non-finite ({states})")
        self._time = t_end

    def _segment_end(self, t_a: float, t_end: float) -> tuple[float, bool]:
        """Where the next integration segment ends: a time event or the communication point."""
        te = self._next_event
        eps = _TIME_EPS * max(1.0, abs(t_end))
        if te is None or te > t_end + eps:
            return t_end, False
        if te >= t_end - eps:
            return t_end, True
        return max(te, t_a), True

    def _integrate(self, t: float, t_end: float, dt: float,
                   segment: Callable[[float, float, float], float]) -> None:
        """From t to t_end in segments that end at time events (or the communication point);
        ``segment(t_a, t_b, length)`` integrates one and returns where it stopped (earlier
        than t_b after a state or step event, which it has handled)."""
        events_before = sum(self.events.values())
        t_a = t
        while True:
            t_b, time_event = self._segment_end(t_a, t_end)
            # The exact dt for a whole interval, so an event-free interval matches doStep.
            length = dt if (t_a == t and t_b == t_end) else t_b - t_a
            t_stop = segment(t_a, t_b, length) if length > 0.0 else t_b
            if t_stop >= t_b and time_event:
                self._set_time(t_b)
                self._event(t_b, "time")
            if sum(self.events.values()) - events_before > self.settings.max_events:
                raise self._too_many(t, "events", self.settings.max_events)
            if t_stop >= t_end:
                return
            t_a = t_stop

    def _rk4_segment(self, t_a: float, t_b: float, length: float) -> float:
        """Classic RK4 over [t_a, t_b] in n = ceil(length / h - 1e-9) equal substeps: the
        bicycle's doStep, operation by operation, so the two agree to rounding."""
        h = self._h
        n = max(1, math.ceil(length / h - 1e-9))
        self._steps += n
        if self._steps > self.settings.max_steps:
            raise self._too_many(t_a, "RK4 substeps", self.settings.max_steps)
        hs = length / n
        half = 0.5 * hs
        sixth = hs / 6.0
        calls = self._calls
        c, n_x = calls.c, calls.n_x
        set_time, set_x, get_dx, tm = calls.set_time, calls.set_x, calls.get_dx, calls.time
        stage, advance = self._stage, self._advance
        x, x0, k1, k2, k3, k4 = self._kx
        p_x, p_xs = self._p_x, self._p_xs
        p_k1, p_k2, p_k3, p_k4 = self._p_k1, self._p_k2, self._p_k3, self._p_k4
        has_states, has_z = self.nx > 0, self.nz > 0
        for i in range(n):
            t0 = t_a + i * hs if i else t_a
            t1 = t_b if i == n - 1 else t_a + (i + 1) * hs
            if has_states:
                # The FMU is at (t0, x): k1 there, then the three other stages.
                if (st := get_dx(c, p_k1, n_x)) > 1:
                    raise self._fail("get_dx", st, t0)
                stage(x, k1, half)
                tm.value = t0 + half
                if (st := set_time(c, tm)) > 1:
                    raise self._fail("set_time", st, tm.value)
                if (st := set_x(c, p_xs, n_x)) > 1:
                    raise self._fail("set_x", st, tm.value)
                if (st := get_dx(c, p_k2, n_x)) > 1:
                    raise self._fail("get_dx", st, tm.value)
                stage(x, k2, half)
                if (st := set_x(c, p_xs, n_x)) > 1:
                    raise self._fail("set_x", st, tm.value)
                if (st := get_dx(c, p_k3, n_x)) > 1:
                    raise self._fail("get_dx", st, tm.value)
                stage(x, k3, hs)
                tm.value = t0 + hs
                if (st := set_time(c, tm)) > 1:
                    raise self._fail("set_time", st, tm.value)
                if (st := set_x(c, p_xs, n_x)) > 1:
                    raise self._fail("set_x", st, tm.value)
                if (st := get_dx(c, p_k4, n_x)) > 1:
                    raise self._fail("get_dx", st, tm.value)
                if has_z:
                    self._x0[:] = self._x
                advance(x, x, sixth)
            tm.value = t1
            if (st := set_time(c, tm)) > 1:
                raise self._fail("set_time", st, t1)
            if has_states and (st := set_x(c, p_x, n_x)) > 1:
                raise self._fail("set_x", st, t1)
            if has_z and self._state_event_in(t1):
                te = self._locate_rk4(t0, t1 - t0)
                self._completed_step(te)
                self._event(te, "state")
                return te
            if self._completed_step(t1):
                self._event(t1, "step")
                return t1
        return t_b

    def _too_many(self, t: float, what: str, limit: int) -> RunError:
        self._failed = f"more than {limit} {what} from t = {t:.6g} s"
        return RunError(f"{self.label}: more than {limit} {what} in the communication step "
                        f"from t = {t:.6g} s (chattering, or a far too small step?)")

    def _state_event_in(self, t1: float) -> bool:
        """Whether an event indicator changed its domain ((z > 0) against the last accepted
        point) over the step that ended at t1, where the FMU now is."""
        calls = self._calls
        if (st := calls.get_z(calls.c, self._p_z, calls.n_z)) > 1:
            raise self._fail("get_z", st, t1)
        return not np.array_equal(self._z > 0.0, self._z_positive)

    def _locate_rk4(self, t0: float, hs: float) -> float:
        """Bisection for the first domain change of an event indicator within the RK4 step
        of length hs from (t0, x0), re-stepping RK4 from x0 (never before t0, the last
        completed step); leaves the FMU (and self._x) at the right end of the final bracket,
        just past the change, and returns its time."""
        lo, hi = 0.0, hs
        tol = self.settings.event_tolerance
        at_hi = True  # the FMU holds the state at t0 + hi
        calls = self._calls
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if mid <= lo or mid >= hi:
                break
            self._rk4_from_start(t0, mid)
            if (st := calls.get_z(calls.c, self._p_z, calls.n_z)) > 1:
                raise self._fail("get_z", st, t0 + mid)
            if np.array_equal(self._z > 0.0, self._z_positive):
                lo, at_hi = mid, False
            else:
                hi, at_hi = mid, True
        if not at_hi:
            self._rk4_from_start(t0, hi)
        return t0 + hi

    def _rk4_from_start(self, t0: float, tau: float) -> None:
        """One RK4 step of length tau from (t0, x0) reusing k1; the FMU is left at t0 + tau
        with the result set (also in self._x)."""
        calls = self._calls
        c, n_x = calls.c, calls.n_x
        x, x0, k1, k2, k3, k4 = self._kx
        if self.nx:
            half = 0.5 * tau
            for k_in, p_out, f, t_stage in ((k1, self._p_k2, half, t0 + half),
                                            (k2, self._p_k3, half, t0 + half),
                                            (k3, self._p_k4, tau, t0 + tau)):
                self._stage(x0, k_in, f)
                self._set_time(t_stage)
                self._set_states(self._p_xs, t_stage)
                if (st := calls.get_dx(c, p_out, n_x)) > 1:
                    raise self._fail("get_dx", st, t_stage)
            self._advance(x, x0, tau / 6.0)
        self._set_time(t0 + tau)
        self._set_states(self._p_x, t0 + tau)

    def _cvode_segment(self, t_a: float, t_b: float, length: float) -> float:
        """CVODE over [t_a, t_b] (stop time t_b): one step per call when the FMU needs
        completedIntegratorStep after every step, else straight to t_b; root finding on the
        event indicators."""
        solver: _CVode = self._state["cvode"]
        one_step = self._needs_completed
        if self._restart:
            solver.reinit(t_a, self._x)
            self._restart = False
        solver.set_stop_time(t_b)
        while True:
            flag = solver.advance(t_b, one_step)
            if flag < 0:
                raise self._cvode_failure(solver, flag, t_a)
            self._steps += 1
            if self._steps > self.settings.max_steps:
                raise self._too_many(t_a, "CVODE calls", self.settings.max_steps)
            t_now = t_b if flag == _CV_TSTOP_RETURN else solver.tret.value
            self._x[:] = solver.y_view
            self._set_time(t_now)
            self._set_states(self._p_x, t_now)
            if flag == _CV_ROOT_RETURN:
                self._completed_step(t_now)
                self._event(t_now, "state")
                return t_now
            if self._completed_step(t_now):
                self._event(t_now, "step")
                return t_now
            if flag == _CV_TSTOP_RETURN or t_now >= t_b:
                return t_b

    def _cvode_failure(self, solver: _CVode, flag: int, t: float) -> RunError:
        if solver.failure is not None:
            what, status, at = solver.failure
            self._failed = f"{what} failed at t = {at:.6g} s"
            return RunError(f"{self.label}: {what} at t = {at:.6g} s (called by CVODE) failed "
                            f"with status {_status_name(status)}{self._last_message()}")
        self._failed = f"CVODE failed after t = {t:.6g} s"
        detail = f": {solver.message}" if solver.message else ""
        return RunError(f"{self.label}: CVODE failed in the step from t = {t:.6g} s (flag "
                        f"{flag}){detail}; try a smaller rtol/atol, max_step, or the rk4 solver")

    def solver_counters(self) -> dict[str, int]:
        """CVODE's steps and right-hand-side evaluations since its last restart (CVodeReInit
        zeroes them, and every event restarts CVODE): a view of the current segment only."""
        solver = self._state.get("cvode")
        if solver is None:
            return {}
        steps, rhs = solver.counters()
        return {"steps": steps, "rhs_evaluations": rhs}

    def __repr__(self) -> str:
        s = self.settings
        how = (f"rk4 step {s.rk4_step(self.period):g} s" if not self._use_cvode
               else f"cvode {s.method} rtol {s.rtol:g}")
        return (f"FmuMePlant({str(self.path)!r}, FMI {self.info.description.fmiVersion}, "
                f"{how}, inputs={self.inputs}, outputs={self.outputs})")


# --- the chooser -----------------------------------------------------------------------------

def open_fmu_plant(
    path: str | Path,
    parameters: Mapping[str, float] | None = None,
    mapping: Mapping[str, str] | None = None,
    inputs: Sequence[str] = ("delta",),
    outputs: Sequence[str] = ("x", "y", "theta"),
    period: float = 0.01,
    name: str = "plant",
    interface: str = "auto",
    solver: str | None = None,
    solver_step: float | None = None,
    substeps: int | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    settings: MeSolverSettings | None = None,
    start_time: float = 0.0,
    label: str | None = None,
) -> Plant:
    """The Plant for an FMU file through the interface asked for.

    ``interface="auto"`` takes Co-Simulation when the FMU has it (the FMU integrates itself,
    as its author tuned it) and Model Exchange when that is all it has; ``"cs"`` and ``"me"``
    force one. The solver settings are for Model Exchange; giving one while Co-Simulation is
    used is a ScenarioError rather than silently ignored.
    """
    where = label or str(path)
    if interface not in INTERFACES:
        raise ScenarioError(f"{where}: interface {interface!r} is not known"
                            f"{did_you_mean(str(interface), INTERFACES)}; use 'auto', 'cs' "
                            f"(Co-Simulation) or 'me' (Model Exchange)")
    info = read_fmu(path)
    md = info.description
    have = [k for k, part in (("cs", md.coSimulation), ("me", md.modelExchange))
            if part is not None]
    if interface == "auto":
        if not have:
            raise ModelError(f"{info.path}: neither a Co-Simulation nor a Model Exchange "
                             f"interface; export the model as an FMI 2.0/3.0 CS or ME FMU")
        chosen = have[0]
    elif interface not in have:
        offered = {"cs": "Co-Simulation", "me": "Model Exchange"}
        other = (f"it offers only {offered[have[0]]}: use interface {have[0]!r} or 'auto'"
                 if have else "it has neither interface")
        raise ModelError(f"{info.path}: no {offered[interface]} interface ({other})")
    else:
        chosen = interface
    me_options = {"solver": solver, "solver_step": solver_step, "substeps": substeps,
                  "rtol": rtol, "atol": atol, "settings": settings}
    if chosen == "cs":
        given = [k for k, v in me_options.items() if v is not None]
        if given:
            raise ScenarioError(f"{where}: {', '.join(given)} set the Model Exchange solver, "
                                f"but interface {interface!r} runs the FMU's Co-Simulation "
                                f"interface (it integrates itself): set interface = 'me' to "
                                f"integrate it here, or drop the solver settings")
        return FmuPlant(path, parameters, mapping, inputs, outputs, period, name,
                        start_time=start_time, label=label)
    return FmuMePlant(path, parameters, mapping, inputs, outputs, period, name,
                      start_time=start_time, label=label, **me_options)

