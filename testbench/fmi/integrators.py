"""Integrators of an ODE given as C-level callbacks, free of FMI: the classic RK4 step
kernels and CVODE (the SUNDIALS build bundled with fmpy, through ctypes).

The Model Exchange plant (``testbench.fmi.me_plant``) drives them; here nothing knows what
computes the derivatives.
"""

from __future__ import annotations

import ctypes
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from testbench.core.errors import ModelError, RunError

# --- RK4 arithmetic --------------------------------------------------------------------------

SCALAR_MAX_STATES = 8
"""Up to this many states, plain float loops over the ctypes buffers beat numpy's per-call
overhead (about 2x for 3 states); both do the same IEEE operations in the same order."""


def rk4_kernels(x: Any, xs: Any, k1: Any, k2: Any, k3: Any, k4: Any, nx: int,
                 arrays: tuple[np.ndarray, ...]) -> tuple[Callable, Callable, bool]:
    """``stage(base, k, f)``: xs = base + f k; ``advance(dst, base, sixth)``:
    dst = base + sixth (k1 + 2 k2 + 2 k3 + k4), in model.c's order of operations; and
    whether they are the scalar loops (operands: the ctypes buffers) or numpy (operands:
    the views).

    ``x, xs, k1..k4`` are ctypes buffers, ``arrays`` numpy views of the same memory
    (x, xs, k1, k2, k3, k4, acc, tmp); ``base`` / ``dst`` are x or x0 of either kind."""
    if nx <= SCALAR_MAX_STATES:
        r = range(nx)

        def stage(base: Any, k: Any, f: float) -> None:
            for j in r:
                xs[j] = base[j] + f * k[j]

        def advance(dst: Any, base: Any, sixth: float) -> None:
            for j in r:
                dst[j] = base[j] + sixth * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])

        return stage, advance, True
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

    return stage_np, advance_np, False


# --- CVODE -------------------------------------------------------------------------------------

_CV_ADAMS, _CV_BDF = 1, 2
_CV_NORMAL, _CV_ONE_STEP = 1, 2
CV_TSTOP_RETURN, CV_ROOT_RETURN = 1, 2
"""What ``CVode.advance`` returns when it stopped at the stop time / at a root."""


def _sundials() -> dict[str, Any]:
    """Fresh function objects of the SUNDIALS libraries bundled with fmpy (fmpy's own keep
    their argtypes; these get ours). Loading fmpy.sundials checks the SUNDIALS version."""
    # Deferred: importing fmpy.sundials loads the SUNDIALS libraries and checks their
    # version, which only a CVODE run needs.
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


@dataclass(frozen=True)
class CVodeSettings:
    """What CVODE is created with (a Model Exchange plant's ``MeSolverSettings`` give them)."""

    method: str = "bdf"
    """``"bdf"`` (Newton with a dense Jacobian by differences) or ``"adams"`` (fixed point)."""
    rtol: float = 1e-8
    atol: float | None = None
    """Absolute tolerance of every state; None: rtol * the nominal of each."""
    max_step: float | None = None
    max_steps: int = 100_000


Derivatives = Callable[[float, int, int], int]
"""``f(t, y, out)``: y and out are addresses of nx (or nz) doubles; returns 0 (done),
1 (recoverable: CVODE retries with a smaller step) or -1 (give up)."""


class CVode:
    """CVODE on nx states with nz root functions.

    ``rhs(t, y, ydot)`` and ``roots(t, y, g)`` (``Derivatives``) are called with raw
    addresses; they should hold no reference to their owner, so that owner can be collected
    and this freed.
    """

    def __init__(self, nx: int, nz: int, rhs: Derivatives, roots: Derivatives,
                 settings: CVodeSettings, t0: float, x0: np.ndarray,
                 nominals: np.ndarray) -> None:
        self._handles: dict[str, Any] = {}
        self.sun = _sundials()
        self.nx, self.nz = nx, nz
        self.settings = settings
        self.message = ""
        try:
            self._create(t0, x0)
            self._callbacks(rhs, roots)
            self.set_tolerances(nominals, ModelError)
            self._solvers()
        except BaseException:
            self.free()
            raise

    def _create(self, t0: float, x0: np.ndarray) -> None:
        sun, nx = self.sun, self.nx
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
        self._method = _CV_BDF if self.settings.method == "bdf" else _CV_ADAMS
        self.mem = sun["CVodeCreate"](self._method, ctx)
        if not self.mem:
            raise ModelError("CVODE: CVodeCreate failed (out of memory?)")
        self._handles["mem"] = self.mem
        self.y_view[:] = x0
        self._t0 = t0
        self.tret = ctypes.c_double()
        self.p_tret = ctypes.byref(self.tret)
        self._counter = ctypes.c_long()

    def _callbacks(self, rhs: Derivatives, roots: Derivatives) -> None:
        """CVodeInit with the right-hand side, CVodeRootInit with the root functions; the
        N_Vector a callback gets is turned into the address of its data (once per vector)."""
        sun, checked = self.sun, self._checked
        data = sun["N_VGetArrayPointer"]
        pointers: dict[int, int] = {}  # the lookups inline: these run ~20 times a step

        def on_rhs(t: float, y: int, ydot: int, user_data: Any) -> int:
            py = pointers.get(y)
            if py is None:
                py = pointers[y] = data(y)
            pd = pointers.get(ydot)
            if pd is None:
                pd = pointers[ydot] = data(ydot)
            return rhs(t, py, pd)

        def on_roots(t: float, y: int, gout: int, user_data: Any) -> int:
            py = pointers.get(y)
            if py is None:
                py = pointers[y] = data(y)
            return roots(t, py, gout)

        self._rhs_cb = _RHS_FN(on_rhs)
        checked(sun["CVodeInit"](self.mem, ctypes.cast(self._rhs_cb, ctypes.c_void_p), self._t0,
                                 self.y), "CVodeInit")
        if self.nz > 0:
            self._root_cb = _ROOT_FN(on_roots)
            checked(sun["CVodeRootInit"](self.mem, self.nz,
                                         ctypes.cast(self._root_cb, ctypes.c_void_p)),
                    "CVodeRootInit")
            sun["CVodeSetNoInactiveRootWarn"](self.mem)

    def _solvers(self) -> None:
        """The linear (BDF) or nonlinear (Adams) solver and the step limits."""
        sun, checked, ctx, nx = self.sun, self._checked, self._handles["ctx"], self.nx
        if self._method == _CV_BDF:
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
        settings = self.settings
        if settings.max_step is not None:
            checked(sun["CVodeSetMaxStep"](self.mem, settings.max_step), "CVodeSetMaxStep")
        checked(sun["CVodeSetMaxNumSteps"](self.mem, settings.max_steps), "CVodeSetMaxNumSteps")

    def _on_error(self, line, func, file, msg, code, user_data, ctx) -> None:
        self.message = (msg or b"").decode("utf-8", "replace").strip()

    def _check(self, flag: int, what: str, error: type[Exception] = RunError) -> None:
        if flag < 0:
            detail = f": {self.message}" if self.message else ""
            raise error(f"CVODE: {what} failed (flag {flag}){detail}")

    def _checked(self, flag: int, what: str) -> None:
        """``_check`` while creating: a failure there is the model's (ModelError)."""
        self._check(flag, what, ModelError)

    def set_tolerances(self, nominals: np.ndarray, error: type[Exception] = RunError) -> None:
        """Absolute tolerances from the states' nominals (unless atol is given)."""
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


