"""The compiled tick loop: the ticks between block calls stepped in C (``fast_loop.c``).

A run qualifies when it has no faults, no feedthrough plants, one plant whose step path a C
loop can drive (an FMU: its ``compiled_step()`` gives the FMI functions and buffers, see
``testbench.fmi.cs_plant``) and, besides it, only prescribed plants: no inputs, and
``outputs_after_steps(starts, dt)`` gives the outputs every step would leave, for the whole
run at once (the lead car). Python then does, at each tick where something acts (a block is
due, a delayed output arrives, the last tick), steps 1-3 of ``FixedStepAlgorithm.step``;
C does the rest of that tick and every whole tick up to the next such one, in the same order
and with the same floating-point values, writing straight into the trace. Anything unusual
in C (a failed FMI call, a non-finite output, an FMU that asks to end) is handed back, and
Python words the error or ends the run as its own path does.

Every observer must take rows in stretches (``steps_complete(first, last)``, called after
each stretch C completed): one that needs each row as it comes (``step_complete`` only, e.g.
to stop the run at a tick) keeps the run on the Python path. The prescribed plants are not
stepped (their rows are read), so after the run they are as ``reset`` left them.
``TESTBENCH_PYTHON_LOOP=1`` turns the loop off (for debugging); without a C compiler the
Python path runs.
"""

from __future__ import annotations

import ctypes
import math
import os
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from testbench.core.blocks import SimulationEnded
from testbench.core.errors import ModelError
from testbench.core.native import cached_library

SOURCE = Path(__file__).with_name("fast_loop.c")
FLAGS = ("-O2", "-shared", "-fPIC", "-ffp-contract=off")
OFF_VARIABLE = "TESTBENCH_PYTHON_LOOP"
_DONE, _READ, _SET, _STEP = 0, 1, 2, 3

_P, _I64, _D = ctypes.c_void_p, ctypes.c_int64, ctypes.c_double


class _Table(ctypes.Structure):
    _fields_ = [("rows", _P), ("bus_idx", _P), ("n_out", _I64), ("period_ticks", _I64)]


class _Loop(ctypes.Structure):
    """``tb_loop`` of fast_loop.c, field by field."""

    _fields_ = [
        ("component", _P), ("set_real", _P), ("get_real", _P), ("do_step", _P),
        ("fmi3", _I64),
        ("in_vr", _P), ("in_buf", _P), ("in_idx", _P), ("n_in", _I64),
        ("out_vr", _P), ("out_buf", _P), ("out_idx", _P), ("n_out", _I64),
        ("flags", _P), ("last_time", _P), ("period_ticks", _I64), ("period", _D),
        ("tables", _P), ("n_tables", _I64),
        ("bus", _P), ("n_bus", _I64), ("values", _P), ("n_cols", _I64), ("times", _P),
        ("phase", _I64), ("status", _I64),
    ]


@cache
def _library_function() -> Any:
    """``tb_run`` of the built library (compiled on first use), or None without a compiler."""
    try:
        library = ctypes.CDLL(str(cached_library(SOURCE, FLAGS)))
    except (ModelError, OSError):
        return None
    function = library.tb_run
    function.argtypes = (_P, _I64, _I64)
    function.restype = _I64
    return function


def _address(array: np.ndarray) -> int:
    return array.ctypes.data


def python_loop_requested() -> bool:
    """``TESTBENCH_PYTHON_LOOP`` set to anything but empty or 0."""
    return os.environ.get(OFF_VARIABLE, "") not in ("", "0")


class CompiledLoop:
    """The C loop bound to one initialized run; ``run`` replaces the master's tick loop."""

    def __init__(self, algorithm: Any, function: Any, plant: Any, step: Any,
                 period_ticks: int, out_idx: np.ndarray, in_idx: np.ndarray,
                 tables: list[tuple[np.ndarray, np.ndarray, int]]) -> None:
        self.algorithm = algorithm
        self.plant, self.step, self.period_ticks = plant, step, period_ticks
        self.out_idx = out_idx
        self.tables = tables
        # C reads these arrays by address: kept here for as long as the loop lives
        self._in_idx, self._out_idx, *table_idx = (
            np.ascontiguousarray(i, dtype=np.int64)
            for i in (in_idx, out_idx, *(i for _, i, _ in tables)))
        self._c_tables = (_Table * max(len(tables), 1))(*(
            _Table(_address(rows), _address(idx), rows.shape[1], pt)
            for (rows, _, pt), idx in zip(tables, table_idx)))
        self._table_idx = table_idx
        values = algorithm.values
        self._struct = _Loop(
            step.component, step.set_real, step.get_real, step.do_step, int(step.fmi3),
            step.in_vr, step.in_buf, _address(self._in_idx), step.n_in,
            step.out_vr, step.out_buf, _address(self._out_idx), step.n_out,
            step.flags, step.last_time, period_ticks, plant.period,
            ctypes.addressof(self._c_tables), len(tables),
            _address(algorithm.bus), len(algorithm.bus), _address(values), values.shape[1],
            _address(algorithm.times), _DONE, 0)
        self._function = function
        self._pointer = ctypes.addressof(self._struct)
        self._block_periods = sorted({port.period_ticks for port in algorithm._block_ports})
        self._steps_complete = [o.steps_complete for o in algorithm.observers]

    def run(self) -> None:
        """Every tick of the run: Python where something acts, C in between."""
        alg = self.algorithm
        struct, function, pointer, step = self._struct, self._function, self._pointer, self.step
        tick, read = 0, False
        while not self._head(tick, read):
            nxt = function(pointer, tick, self._next_stop(tick))
            phase = struct.phase
            done = nxt if phase >= _SET else nxt - 1
            alg.last_tick = done
            self._tell_observers(tick, done)
            read = phase == _DONE  # C read tick nxt's outputs
            if phase == _READ and struct.status > 1:
                step.read_failed(struct.status)
            elif phase == _SET:
                step.set_failed(struct.status)
            elif phase == _STEP:
                try:
                    step.step_failed(struct.status, alg.times[nxt], self.plant.period)
                except SimulationEnded as ended:
                    alg._end_at(nxt, self.period_ticks, ended)
                nxt += 1
            tick = nxt

    def _head(self, tick: int, read: bool) -> bool:
        """Steps 1-3 of ``FixedStepAlgorithm.step`` (step 1 only if C has not ``read`` the
        plants: the FMU, then the tables); at the last tick also its row and the end. True
        when the run is over."""
        alg = self.algorithm
        bus, t = alg.bus, alg.times[tick]
        if not read:
            if tick % self.period_ticks == 0:
                out = self.plant.get_outputs()
                if not math.isfinite(sum(out.tolist())):
                    alg.not_finite(self.plant, out, t)
                bus[self.out_idx] = out
            for rows, idx, period_ticks in self.tables:
                if tick % period_ticks == 0:
                    bus[idx] = rows[tick // period_ticks]
        if alg.pending:
            alg._deliver(tick)
        if tick != alg.final_tick:
            for port in alg._block_ports:
                if tick % port.period_ticks == 0:
                    alg._call(port, tick, t, bus, False)
            return False
        alg.values[tick, :len(bus)] = bus
        alg.last_tick = tick
        for observer in alg.observers:
            observer.step_complete(tick)
        if alg.ended is not None:
            raise alg.ended
        return True

    def _next_stop(self, tick: int) -> int:
        """The next tick where Python must act: a block due, a delayed output, the end."""
        alg = self.algorithm
        stop = alg.final_tick
        for period in self._block_periods:
            stop = min(stop, (tick // period + 1) * period)
        for due, _, _ in alg.pending:
            stop = min(stop, due)
        return stop

    def _tell_observers(self, first: int, last: int) -> None:
        """Rows first..last are complete."""
        for steps_complete in self._steps_complete:
            steps_complete(first, last)


def compiled_loop(algorithm: Any) -> CompiledLoop | None:
    """The compiled loop for an initialized run, or None when the run does not qualify (see
    the module) or the loop is turned off or cannot be built."""
    if (python_loop_requested() or algorithm.manipulators or algorithm._feeds
            or not all(hasattr(o, "steps_complete") for o in algorithm.observers)):
        return None
    stepped = [(plant, pt, out_idx) for plant, pt, out_idx in algorithm._reads
               if plant.inputs or not hasattr(plant, "outputs_after_steps")]
    if len(stepped) != 1 or not hasattr(stepped[0][0], "compiled_step"):
        return None
    plant, period_ticks, out_idx = stepped[0]
    tables = []
    for other, pt, idx in algorithm._reads:
        if other is not plant:
            rows = _prescribed_rows(algorithm, other, pt)
            if rows is None:
                return None
            tables.append((rows, idx, pt))
    function = _library_function()
    step = plant.compiled_step()
    if function is None or step is None:
        return None
    in_idx = next(i for p, _, i, _ in algorithm._steps if p is plant)
    return CompiledLoop(algorithm, function, plant, step, period_ticks, out_idx, in_idx, tables)


def _prescribed_rows(algorithm: Any, plant: Any, period_ticks: int
                     ) -> np.ndarray | None:
    """Row j: the plant's outputs at tick j * period_ticks (row 0 as reset left them), or
    None if it cannot say or a value is not finite (the Python path then words that)."""
    starts = algorithm.times[0:algorithm.n_ticks:period_ticks]
    after = plant.outputs_after_steps(starts, plant.period)
    first = np.asarray(plant.get_outputs(), dtype=float)
    n_out = len(plant.outputs)
    if after is None or np.shape(after) != (len(starts), n_out) or first.shape != (n_out,):
        return None
    rows = np.vstack([first[None, :], np.asarray(after, dtype=float)])
    return np.ascontiguousarray(rows) if np.isfinite(rows).all() else None


__all__ = ["CompiledLoop", "OFF_VARIABLE", "compiled_loop", "python_loop_requested"]
