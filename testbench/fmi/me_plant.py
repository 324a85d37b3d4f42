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
until no new discrete states are needed (or the FMU asks to end the simulation, here or
in completedIntegratorStep: ``SimulationEnded`` at that time, the run's normal end), then
enterContinuousTimeMode, re-read the states and nominals, read the next event time, and
restart the integrator. The integrators themselves (RK4 kernels, CVODE) are
``testbench.fmi.integrators``; ``testbench.fmi.chooser`` picks Co-Simulation or Model Exchange.
"""

from __future__ import annotations

import collections
import ctypes
import math
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from testbench.core.blocks import SimulationEnded
from testbench.core.errors import ModelError, RunError
from testbench.fmi.binding import FmiBinding, discrete_update_arguments, status_name
from testbench.fmi.description import FmuFile, check_binary
from testbench.fmi.fmpy_classes import Fmi2Model, Fmi3Model
from testbench.fmi.instance import FmuInstance, double_buffer
from testbench.fmi.integrators import rk4_kernels
from testbench.fmi.me_integration import SegmentIntegration
from testbench.fmi.me_settings import MeSolverSettings
from testbench.fmi.options import FmuOptions, plant_options

_TIME_EPS = 1e-12
"""Relative closeness (times max(1, |t|)) under which two instants are the same."""


def _check_me_loadable(info: FmuFile) -> None:
    """Model Exchange interface and a binary for this platform, or a one-line ModelError."""
    md = info.description
    if md.modelExchange is None:
        kinds = "Co-Simulation only" if md.coSimulation is not None else "no interface"
        raise ModelError(f"{info.path}: no Model Exchange interface ({kinds}); run it with "
                         f"interface 'cs' or 'auto', or export the model as a Model Exchange FMU")
    check_binary(info, "modelExchange")


class FmuMePlant(SegmentIntegration, FmuInstance):
    """A Plant that integrates a Model Exchange FMU (FMI 2.0 or 3.0) between steps.

    Constructed like ``FmuPlant`` (``mapping`` maps a testbench signal to an FMU variable,
    ``parameters`` are set by FMU variable name before every initialization) plus the
    integrator: ``solver`` ``"rk4"`` or ``"cvode"``, ``solver_step`` (RK4 substep, s) or
    ``substeps`` (per communication step), ``rtol`` / ``atol`` (CVODE); ``settings`` gives
    all of them at once (a ``MeSolverSettings``; the keyword arguments override it).
    ``FmuMePlant.open(path, options)`` takes the same as one ``FmuOptions``.

    ``events`` counts the events handled (input, time, state, step) since the last reset;
    ``event_log`` keeps the time and kind of the last 10 000 time and state events.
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
        self._open(path, plant_options(parameters, mapping, inputs, outputs, period, name,
                                       start_time, label, solver=solver,
                                       solver_step=solver_step, substeps=substeps, rtol=rtol,
                                       atol=atol, settings=settings))

    def _open(self, path: str | Path, options: FmuOptions) -> None:
        self._setup(path, options)
        self.settings = options.me_settings()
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
        self._pending = np.full(n_in, np.nan)
        """Inputs given by set_inputs for the next interval."""
        self._applied = np.full(n_in, np.nan)
        """Inputs the FMU has (NaN before the first set_inputs: its start values)."""
        self._has_pending = False
        # States and RK4 work vectors; every one a ctypes buffer with a numpy view.
        (self._x_buf, self._x, self._p_x) = double_buffer(nx)
        (self._x0_buf, self._x0, self._p_x0) = double_buffer(nx)
        (self._xs_buf, self._xs, self._p_xs) = double_buffer(nx)
        ks = [double_buffer(nx) for _ in range(4)]
        self._k_bufs = tuple(k[0] for k in ks)
        (self._k1, self._k2, self._k3, self._k4) = (k[1] for k in ks)
        (self._p_k1, self._p_k2, self._p_k3, self._p_k4) = (k[2] for k in ks)
        (_, self._nominals, self._p_nominals) = double_buffer(nx)
        (_, self._z, self._p_z) = double_buffer(nz)
        acc, tmp = np.zeros(nx), np.zeros(nx)
        self._stage, self._advance, scalar = rk4_kernels(
            self._x_buf, self._xs_buf, *self._k_bufs, nx,
            (self._x, self._xs, self._k1, self._k2, self._k3, self._k4, acc, tmp))
        # The operands the kernels take: the ctypes buffers (scalar loops) or numpy views.
        self._kx = (self._x_buf, self._x0_buf, *self._k_bufs) if scalar else (
            self._x, self._x0, self._k1, self._k2, self._k3, self._k4)
        self._z_positive = np.zeros(nz, dtype=bool)
        # Prebuilt arguments of the FMI calls.
        self._n_x, self._n_z, self._time_arg = ctypes.c_size_t(nx), ctypes.c_size_t(nz), \
            ctypes.c_double()
        flag = ctypes.c_bool if self._v3 else ctypes.c_int
        self._no_set_prior = flag(True)
        self._step_flags = (flag(), flag())  # enterEventMode, terminateSimulation
        self._p_step_flags = tuple(ctypes.c_void_p(ctypes.addressof(f))
                                   for f in self._step_flags)
        self._update_args, self._read_update = discrete_update_arguments(self._v3)
        self._cvode_failure: dict[str, tuple[str, int, float]] = {}
        self._rk4_stage_operands = (self._stage, self._p_xs, self._p_k2, self._p_k3,
                                    self._p_k4, *self._kx[2:5])

    def _fmu_class(self) -> type:
        return Fmi3Model if self._v3 else Fmi2Model

    def _bind(self, fmi: FmiBinding) -> None:
        """What RK4's inner loop calls, one tuple away; FMI 3: the binary's sizes must be the
        description's."""
        self._rk4_calls = (fmi.c, self._n_x, self._time_arg, fmi.set_time, fmi.set_x,
                           fmi.get_dx)
        if self._v3:
            model = self._state["slave"]
            nx, nz = model.getNumberOfContinuousStates(), model.getNumberOfEventIndicators()
            if (nx, nz) != (self.nx, self.nz):
                raise ModelError(f"{self.label}: the model description declares {self.nx} "
                                 f"continuous states and {self.nz} event indicators, the binary "
                                 f"reports {nx} and {nz}; export the FMU again")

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
        except (RunError, SimulationEnded) as error:
            raise ModelError(f"{error}; the initial event iteration failed") from None
        if self._use_cvode:
            self._start_cvode()
        self._restart = False

    def _free_instance(self) -> None:
        """CVODE first (its callbacks call the old instance), then the instance."""
        solver = self._state.pop("cvode", None)
        if solver is not None:
            solver.free()
        super()._free_instance()

    # -- FMI calls: the one status check and its one-line error --

    def _check(self, status: int, key: str, t: float) -> None:
        """A failed call (``key`` of ``testbench.fmi.binding``) at t is a RunError."""
        if status > 1:
            raise self._fail(key, status, t)

    def _fail(self, key: str, status: int, t: float) -> RunError:
        """The RunError for a failed call; the plant refuses to step after it."""
        name = self._fmi.names.get(key, key)
        self._failed = f"{name} failed at t = {t:.6g} s"
        return RunError(f"{self.label}: {name} at t = {t:.6g} s failed with status "
                        f"{status_name(status)}{self._last_message()}")

    def _terminated(self, t: float) -> SimulationEnded:
        """The FMU asks to end the simulation at t: the run's normal end (the plant refuses
        further steps until it is reset)."""
        self._failed = f"the FMU ended the simulation at t = {t:.6g} s"
        self._time = t
        return SimulationEnded(self.label, t, "the FMU asked to end the simulation")

    def _read_indicators(self, t: float) -> None:
        if self.nz:
            self._check(self._fmi.get_z(self._c, self._p_z, self._n_z), "get_z", t)
            np.greater(self._z, 0.0, out=self._z_positive)

    def _event_iteration(self, t: float, in_event_mode: bool = False,
                         apply_inputs: bool = False) -> None:
        """Handle an event at t: event mode, inputs, discrete-state iteration, back to
        continuous-time mode with states, nominals, indicators and next event time read."""
        fmi, c = self._fmi, self._c
        if not in_event_mode:
            self._check(fmi.enter_event(c), "enter_event", t)
        if apply_inputs:
            self._apply_inputs(t)
        for _ in range(self.settings.max_event_iterations):
            self._check(fmi.update(c, *self._update_args), "update", t)
            needed, terminate, nominals, _values, defined, next_time = self._read_update()
            if terminate:
                raise self._terminated(t)
            if not needed:
                break
        else:
            self._failed = f"the event iteration at t = {t:.6g} s did not converge"
            raise RunError(f"{self.label}: the event iteration at t = {t:.6g} s did not "
                           f"converge in {self.settings.max_event_iterations} "
                           f"{fmi.names['update']} calls")
        self._check(fmi.enter_ct(c), "enter_ct", t)
        # The states are read after every event (one call; the flag is trusted for nominals).
        if self.nx:
            self._check(fmi.get_x(c, self._p_x, self._n_x), "get_x", t)
        if self.nx and (nominals or in_event_mode):
            self._check(fmi.get_nominals(c, self._p_nominals, self._n_x), "get_nominals", t)
            # The standard requires nominals > 0; a broken one would break CVODE's tolerances.
            bad = ~(np.isfinite(self._nominals) & (self._nominals > 0))
            self._nominals[bad] = 1.0
            if "cvode" in self._state:
                self._state["cvode"].set_tolerances(self._nominals)
        self._read_indicators(t)
        self._next_event = float(next_time) if defined else None
        self._restart = True

    def _apply_inputs(self, t: float) -> None:
        self._in_view[:] = self._pending
        if self._v3:
            status = self._fmi.set_real(self._c, self._in_vr, self._n_in, self._in_buf,
                                        self._n_in)
        else:
            status = self._fmi.set_real(self._c, self._in_vr, self._n_in, self._in_buf)
        if status > 1:
            self._failed = f"setting inputs failed at t = {t:.6g} s"
            raise RunError(f"{self.label}: setting inputs {', '.join(self.inputs)} at "
                           f"t = {t:.6g} s failed ({status_name(status)}){self._last_message()}")
        self._applied[:] = self._pending

    # setTime and setContinuousStates run after every CVODE call: their checks inline.

    def _set_time(self, t: float) -> None:
        self._time_arg.value = t
        if (status := self._fmi.set_time(self._c, self._time_arg)) > 1:
            raise self._fail("set_time", status, t)

    def _set_states(self, pointer: ctypes.c_void_p, t: float) -> None:
        if self.nx and (status := self._fmi.set_x(self._c, pointer, self._n_x)) > 1:
            raise self._fail("set_x", status, t)

    def _completed_step(self, t: float) -> bool:
        """completedIntegratorStep when the FMU needs it; True if it asks for event mode."""
        if not self._needs_completed:
            return False
        self._check(self._fmi.completed(self._c, self._no_set_prior, *self._p_step_flags),
                    "completed", t)
        if self._step_flags[1].value:
            raise self._terminated(t)
        return bool(self._step_flags[0].value)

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

    def _too_many(self, t: float, what: str, limit: int) -> RunError:
        self._failed = f"more than {limit} {what} from t = {t:.6g} s"
        return RunError(f"{self.label}: more than {limit} {what} in the communication step "
                        f"from t = {t:.6g} s (chattering, or a far too small step?)")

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
