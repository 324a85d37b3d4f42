"""How the Model Exchange plant integrates one segment between events: RK4 substeps on
the FMU with bisection for state events, or CVODE with root finding on the event
indicators (the integrators themselves are ``testbench.fmi.integrators``, free of FMI).

``SegmentIntegration`` is mixed into ``FmuMePlant`` (``testbench.fmi.me_plant``): it uses
the plant's buffers, its FMI calls with their one status check (``_check``), and its
event handling (``_event``, ``_completed_step``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from testbench.core.errors import RunError
from testbench.fmi.binding import FmiBinding, status_name
from testbench.fmi.integrators import (
    CV_ROOT_RETURN,
    CV_TSTOP_RETURN,
    CVode,
    CVodeSettings,
    Derivatives,
)


def _cvode_callbacks(fmi: FmiBinding, nx: int, nz: int,
                     failure: dict[str, tuple[str, int, float]]) -> tuple[Derivatives, Derivatives]:
    """CVODE's right-hand side and root functions on the FMU (setTime, setContinuousStates,
    getDerivatives / getEventIndicators). They hold the binding, not the plant; a failed
    call is kept in ``failure["call"]`` (FMI name, status, time) and is unrecoverable for
    CVODE, a discard in the right-hand side recoverable (CVODE retries a smaller step)."""
    set_time, set_x, get_dx, get_z = (fmi.typed(k) for k in ("set_time", "set_x", "get_dx",
                                                              "get_z"))
    c, names = fmi.component, fmi.names

    def rhs(t: float, y: int, ydot: int) -> int:
        status, key = set_time(c, t), "set_time"
        if status <= 1:
            status, key = set_x(c, y, nx), "set_x"
            if status <= 1:
                status, key = get_dx(c, ydot, nx), "get_dx"
                if status <= 1:
                    return 0
        if status == 2:  # discard: CVODE retries with a smaller step
            return 1
        failure["call"] = (names[key], status, t)
        return -1

    def roots(t: float, y: int, gout: int) -> int:
        status, key = set_time(c, t), "set_time"
        if status <= 1:
            status, key = set_x(c, y, nx), "set_x"
            if status <= 1:
                status, key = get_z(c, gout, nz), "get_z"
                if status <= 1:
                    return 0
        failure["call"] = (names[key], status, t)
        return -1

    return rhs, roots


class SegmentIntegration:
    """The segment integrators of ``FmuMePlant`` (see the module's docstring)."""

    def _start_cvode(self) -> None:
        """CVODE on the states at the plant's time: created at the first initialization,
        restarted (tolerances from the new nominals) at every later one."""
        solver = self._state.get("cvode")
        if solver is not None:
            solver.set_tolerances(self._nominals)
            solver.reinit(self._time, self._x)
            return
        s = self.settings
        rhs, roots = _cvode_callbacks(self._fmi, self.nx, self.nz, self._cvode_failure)
        settings = CVodeSettings(s.method, s.rtol, s.atol, s.max_step, s.max_steps)
        self._state["cvode"] = CVode(self.nx, self.nz, rhs, roots, settings, self._time,
                                     self._x, self._nominals)

    # RK4's innermost loop checks the statuses inline, as ``_check`` does: a call of
    # ``_check`` per FMI call costs about a tenth of an RK4 step.

    def _rk4_segment(self, t_a: float, t_b: float, length: float) -> float:
        """Classic RK4 over [t_a, t_b] in n = ceil(length / h - 1e-9) equal substeps: the
        bicycle's doStep, operation by operation, so the two agree to rounding."""
        n = max(1, math.ceil(length / self._h - 1e-9))
        self._steps += n
        if self._steps > self.settings.max_steps:
            raise self._too_many(t_a, "RK4 substeps", self.settings.max_steps)
        hs = length / n
        sixth = hs / 6.0
        c, n_x, tm, set_time, set_x, get_dx = self._rk4_calls
        stages, advance, x = self._stages, self._advance, self._kx[0]
        p_x, p_k1 = self._p_x, self._p_k1
        has_states, has_z = self.nx > 0, self.nz > 0
        for i in range(n):
            t0 = t_a + i * hs if i else t_a
            t1 = t_b if i == n - 1 else t_a + (i + 1) * hs
            if has_states:
                # The FMU is at (t0, x): k1 there, then the three other stages.
                if (st := get_dx(c, p_k1, n_x)) > 1:
                    raise self._fail("get_dx", st, t0)
                stages(x, t0, hs)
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

    def _stages(self, base: Any, t0: float, h: float) -> None:
        """k2, k3, k4 of the RK4 step of length h from (t0, ``base``) with k1 given; the FMU
        is left at t0 + h with the last stage's states."""
        c, n_x, tm, set_time, set_x, get_dx = self._rk4_calls
        stage, p_xs, p_k2, p_k3, p_k4, k1, k2, k3 = self._rk4_stage_operands
        half = 0.5 * h
        t_half, t_full = t0 + half, t0 + h
        stage(base, k1, half)  # k2 at (t0 + h/2, base + h/2 k1)
        tm.value = t_half
        if (st := set_time(c, tm)) > 1:
            raise self._fail("set_time", st, t_half)
        if (st := set_x(c, p_xs, n_x)) > 1:
            raise self._fail("set_x", st, t_half)
        if (st := get_dx(c, p_k2, n_x)) > 1:
            raise self._fail("get_dx", st, t_half)
        stage(base, k2, half)  # k3 at (t0 + h/2, base + h/2 k2)
        if (st := set_x(c, p_xs, n_x)) > 1:
            raise self._fail("set_x", st, t_half)
        if (st := get_dx(c, p_k3, n_x)) > 1:
            raise self._fail("get_dx", st, t_half)
        stage(base, k3, h)  # k4 at (t0 + h, base + h k3)
        tm.value = t_full
        if (st := set_time(c, tm)) > 1:
            raise self._fail("set_time", st, t_full)
        if (st := set_x(c, p_xs, n_x)) > 1:
            raise self._fail("set_x", st, t_full)
        if (st := get_dx(c, p_k4, n_x)) > 1:
            raise self._fail("get_dx", st, t_full)

    def _state_event_in(self, t: float) -> bool:
        """Whether an event indicator changed its domain ((z > 0) against the last accepted
        point) over the step that ended at t, where the FMU now is."""
        self._check(self._fmi.get_z(self._c, self._p_z, self._n_z), "get_z", t)
        return not np.array_equal(self._z > 0.0, self._z_positive)

    def _locate_rk4(self, t0: float, hs: float) -> float:
        """Bisection for the first domain change of an event indicator within the RK4 step
        of length hs from (t0, x0), re-stepping RK4 from x0 (never before t0, the last
        completed step); leaves the FMU (and self._x) at the right end of the final bracket,
        just past the change, and returns its time."""
        lo, hi = 0.0, hs
        tol = self.settings.event_tolerance
        at_hi = True  # the FMU holds the state at t0 + hi
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            if mid <= lo or mid >= hi:
                break
            self._rk4_from_start(t0, mid)
            if self._state_event_in(t0 + mid):
                hi, at_hi = mid, True
            else:
                lo, at_hi = mid, False
        if not at_hi:
            self._rk4_from_start(t0, hi)
        return t0 + hi

    def _rk4_from_start(self, t0: float, tau: float) -> None:
        """One RK4 step of length tau from (t0, x0) reusing k1; the FMU is left at t0 + tau
        with the result set (also in self._x)."""
        if self.nx:
            x, x0, _, _, _, _ = self._kx
            self._stages(x0, t0, tau)
            self._advance(x, x0, tau / 6.0)
        self._set_time(t0 + tau)
        self._set_states(self._p_x, t0 + tau)

    def _cvode_segment(self, t_a: float, t_b: float, length: float) -> float:
        """CVODE over [t_a, t_b] (stop time t_b): one step per call when the FMU needs
        completedIntegratorStep after every step, else straight to t_b; root finding on the
        event indicators."""
        solver: CVode = self._state["cvode"]
        one_step = self._needs_completed
        if self._restart:
            solver.reinit(t_a, self._x)
            self._restart = False
        solver.set_stop_time(t_b)
        while True:
            self._cvode_failure.clear()
            flag = solver.advance(t_b, one_step)
            if flag < 0:
                raise self._cvode_failed(solver, flag, t_a)
            self._steps += 1
            if self._steps > self.settings.max_steps:
                raise self._too_many(t_a, "CVODE calls", self.settings.max_steps)
            t_now = t_b if flag == CV_TSTOP_RETURN else solver.tret.value
            self._x[:] = solver.y_view
            self._set_time(t_now)
            self._set_states(self._p_x, t_now)
            if flag == CV_ROOT_RETURN:
                self._completed_step(t_now)
                self._event(t_now, "state")
                return t_now
            if self._completed_step(t_now):
                self._event(t_now, "step")
                return t_now
            if flag == CV_TSTOP_RETURN or t_now >= t_b:
                return t_b

    def _cvode_failed(self, solver: CVode, flag: int, t: float) -> RunError:
        failure = self._cvode_failure.get("call")
        if failure is not None:
            what, status, at = failure
            self._failed = f"{what} failed at t = {at:.6g} s"
            return RunError(f"{self.label}: {what} at t = {at:.6g} s (called by CVODE) failed "
                            f"with status {status_name(status)}{self._last_message()}")
        self._failed = f"CVODE failed after t = {t:.6g} s"
        detail = f": {solver.message}" if solver.message else ""
        return RunError(f"{self.label}: CVODE failed in the step from t = {t:.6g} s (flag "
                        f"{flag}){detail}; try a smaller rtol/atol, max_step, or the rk4 solver")
