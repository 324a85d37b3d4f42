"""The small protocols every block of a run satisfies: the public API of your own parts.

Signals are named floats on one bus (``x``, ``y``, ``theta``, ``delta``, ``y_ref``,
``lead_x``, ``lead_y``, ``lead_v``, ...). A block declares the names it reads and writes;
the scheduler resolves them to bus indices once and hands each block a float array of its
inputs in the declared order. Neither the scheduler nor these protocols know about Rerun or
about any one controller.

Your own controller is a class satisfying ``DiscreteBlock`` (``--ctrl file.py:Class``,
``--ctrl package.module:Class`` or an entry point of the group ``testbench.controllers``;
``testbench.core.controller.Controller`` is an optional base); your own plant a class
satisfying ``Plant`` (``testbench run file.py:Class``). Neither needs to subclass anything.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Plant(Protocol):
    """A continuous model the master steps from t to t + dt (an FMU, a twin, your class).

    Each tick the master reads ``get_outputs()`` at t, hands the plant its inputs with
    ``set_inputs`` and calls ``do_step(t, period)``; ``reset()`` comes once before the run.
    Your own class as ``PLANT`` gets the ``[plant]`` parameters (``v``, ``l``, ``y0``, ...)
    through ``from_parameters(parameters, period, name)`` if it has that classmethod, else
    as keyword arguments of its constructor (with ``period`` and ``name`` if it takes
    them); ``close`` is optional there. A plant whose outputs depend on its inputs within
    the step declares ``feedthrough`` (see README, *Several FMUs*).
    """

    name: str
    period: float
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]

    def reset(self) -> None:
        """Return to the initial state with the configured parameters."""

    def set_inputs(self, values: np.ndarray) -> None:
        """Apply input values, in the order of ``inputs``, for the next step."""

    def do_step(self, t: float, dt: float) -> None:
        """Advance the model from ``t`` to ``t + dt``; raise ``RunError`` if it cannot, and
        ``SimulationEnded`` if the model asks to end the run (see there)."""

    def get_outputs(self) -> np.ndarray:
        """Current output values, in the order of ``outputs``."""

    def close(self) -> None:
        """Release the model (free the FMU instance, unload the library)."""


class SimulationEnded(Exception):
    """Raised by a plant's ``do_step`` when its model asks to end the simulation: not a
    failure, the normal end of the run before its duration (an FMU's ``terminateSimulation``;
    FMI 2 Co-Simulation: ``fmi2Discard`` then ``fmi2Terminated``).

    ``time`` is where the model stopped: the step's end ``t + dt`` when it got there (its
    outputs are then those of that time), else earlier. The master needs no word of FMI
    for it: when ``time`` is the step's end it runs that tick as the last one (outputs read
    and recorded, no block called, nothing stepped), else the tick it stepped from is
    the last row;
    then it re-raises this exception from ``step`` and ``run`` ends normally, the trace's
    ``ended`` holding it (the summary says who ended the run and when). A plant that raised
    it refuses further steps until it is reset.
    """

    def __init__(self, plant: str, time: float, reason: str) -> None:
        super().__init__(f"{plant}: {reason} at t = {time:.6g} s")
        self.plant = plant
        """How messages name the plant (an FMU plant: its file)."""
        self.time = time
        self.reason = reason
        """What the model did, e.g. "the FMU asked to end the simulation"."""


@dataclass
class Diagnostics:
    """What a controller reports about its last call, for recording and metrics.

    ``scalars`` holds numbers (solve time in s, iterations, cost, largest slack, ...);
    ``status`` the solver's word for the call ("ok", "infeasible", "fallback", ...);
    ``arrays`` holds geometry such as the predicted trajectory ("prediction": rows of
    t, x, y, theta) or the keep-out region ("keep_out": rows of x, y, a closed polygon).
    """

    status: str = "ok"
    scalars: dict[str, float] = field(default_factory=dict)
    arrays: dict[str, np.ndarray] = field(default_factory=dict)


@runtime_checkable
class DiscreteBlock(Protocol):
    """A discrete-time block (controller, reference generator) called every ``period`` s.

    ``step`` gets the block's inputs at time ``t`` and returns its outputs, which the
    scheduler holds (zero-order hold) until the block's next call. ``diagnostics`` is the
    report of the last call, or ``None`` for blocks with nothing to report.

    As your own controller: ``inputs`` and ``outputs`` are bus signals (a lateral
    controller writes ``delta``; one that reads ``y_ref`` gets the reference block the PID
    gets: the lane, or the overtake reference with a lead car). Settings come from a
    scenario table of its own: declare ``settings_type`` (a dataclass subclassing
    ``testbench.core.settings.PeriodicSettings``) and ``settings_table`` (default: the
    class name in lower case); the class is then built as ``Class(settings)``, else as
    ``Class()``, and ``--set TABLE.key=value`` reaches the table. ``period`` defaults to
    ``settings.call_period``, ``name`` (its path in the recording, ``controllers/NAME/``)
    to the table, ``diagnostics`` to ``None``. Each call's wall time, its
    ``diagnostics.scalars`` and ``status`` are recorded; a call that raises is counted,
    its outputs stay held and its status is ``error``. A block whose ``diagnostics.arrays``
    cost time to make may have a ``diagnostic_arrays = True`` attribute: a run that nobody
    records, watches or observes sets it to ``False`` before the first call.
    """

    name: str
    """Unique among the run's blocks; the recording's ``controllers/<name>/``."""
    period: float
    """Seconds between calls, a whole multiple of the base step."""
    inputs: tuple[str, ...]
    """Bus signals ``step`` reads, in this order."""
    outputs: tuple[str, ...]
    """Bus signals ``step`` writes, in this order (no other block or plant may write them)."""
    diagnostics: Diagnostics | None
    """The last call's report (optional: ``None`` or absent for nothing to report)."""

    def reset(self) -> None:
        """Forget all state from an earlier run."""

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        """Compute the outputs for time ``t`` from the inputs (ordered as ``inputs``): one
        float per name of ``outputs`` (a sequence or a numpy array)."""


@runtime_checkable
class Manipulator(Protocol):
    """Changes what blocks see or what plants get, never the truth on the bus (faults).

    ``stage`` is ``"measure"`` (the copy of the bus the blocks read: sensor faults) or
    ``"actuate"`` (the copy of the bus the plants get their inputs from: actuator faults).
    ``signal`` is the one signal it changes; the changed value is recorded beside the true
    one as ``<signal>.measured`` or ``<signal>.applied``.
    """

    name: str
    stage: str
    signal: str

    def reset(self) -> None:
        """Back to the start of a run (re-seed random numbers: same seed, same run)."""

    def apply(self, tick: int, t: float, value: float) -> float:
        """The value blocks see (measure) or the plant gets (actuate) instead of ``value``."""
