"""The master: steps plants and calls discrete blocks on one integer-tick clock.

``FixedStepAlgorithm`` runs in three phases, as libcosim's ``fixed_step_algorithm``:
``setup`` resolves the bus, the connections, the rates, the feedthrough order and the fault
stages, and refuses what cannot run (nothing is reset or stepped yet); ``initialize``
allocates the trace, resets every plant, block and fault and starts the observers; ``step``
advances one tick. ``run`` steps every tick and ends the run; ``simulate`` does all four.

Order within tick k (time t_k = k * base_step), fixed for every run:

1. read the outputs of every plant onto the bus (their values at t_k);
2. apply block outputs whose latency has elapsed;
   sensor faults (manipulators, stage "measure") change a copy of the bus the blocks read;
3. call the blocks due at k (``k % period_ticks == 0``, k < last), in the order given; each reads
   the bus as it stands, so a reference block listed before a controller feeds it in the
   same tick. Outputs stay on the bus until the block's next call (zero-order hold);
4. actuator faults (stage "actuate") change a copy of the bus the plants take inputs from;
   then the direct-feedthrough plants (a plant whose ``feedthrough`` attribute, or the
   wiring, says an output depends on an input at the same instant, e.g. a saturation between
   controller and vehicle) get their inputs and have their outputs read again, in
   topological order of those dependencies, so a controller output passes through them
   within the tick (actuator faults on their outputs act right after). A cycle among them is
   an algebraic loop, refused before the run. Blocks saw these plants' outputs of step 1;
   the bus, and each changed signal, is now row k of the trace; observers are told;
5. hand every plant its inputs and step it from t_k to t_k + its period.

The last tick (t = duration) is read and recorded (after the feedthrough pass of step 4),
but no block is called and nothing is stepped, so a 12 s run at 0.01 s
makes exactly 1200 plant steps and calls a 0.1 s controller 120 times (t = 0 ... 11.9).

A plant whose model asks to end the simulation raises ``SimulationEnded`` from its step
(``testbench.core.blocks``): the tick at the end of that step becomes the last one (or, if
the model stopped short of it, the tick the step started from), ``step`` raises the
exception once that row is complete, and ``run`` ends there normally (``Trace.ended``).
A plant input reads the bus signal of its own name, or the one its ``PlantConnection`` names.
The scheduler knows nothing of Rerun or of any one controller.

``run`` steps the ticks between block calls in C when the run allows it (one FMU, no faults,
no feedthrough: ``testbench.master.fast_loop``, chosen in ``initialize``), with the same
values as ``step``; ``step`` itself is always the Python path.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from testbench.core.blocks import Diagnostics, DiscreteBlock, Manipulator, Plant, SimulationEnded
from testbench.core.errors import RunError, TestbenchError
from testbench.core.latency import Latency
from testbench.core.observers import Geometry, Observer, RunInfo
from testbench.core.timebase import TimeBase
from testbench.master.connections import NO_WIRING, Wiring, bus_layout, input_signals
from testbench.master.fast_loop import CompiledLoop, compiled_loop
from testbench.master.fault_stages import FaultStages, stage_faults
from testbench.master.feedthrough import feedthrough_order
from testbench.master.trace import BlockCalls, Trace


@dataclass
class _BlockPort:
    """Bus indices of one block, resolved once before the run."""

    block: DiscreteBlock
    period_ticks: int
    input_idx: np.ndarray
    output_idx: np.ndarray
    delayed: bool


_isfinite = math.isfinite


def _indices(index: dict[str, int], names: Sequence[str]) -> np.ndarray:
    return np.array([index[n] for n in names], dtype=np.intp)


class FixedStepAlgorithm:
    """One run of plants and blocks on a fixed base step; see the module for the phases."""

    def __init__(self, plants: Sequence[Plant], blocks: Sequence[DiscreteBlock],
                 base_step: float, *, wiring: Wiring = NO_WIRING, latency: Latency = Latency(),
                 manipulators: Sequence[Manipulator] = (),
                 observers: Sequence[Observer] = ()) -> None:
        self.plants = list(plants)
        self.blocks = list(blocks)
        self.wiring = wiring
        self.latency = latency
        self.manipulators = list(manipulators)
        self.observers = list(observers)
        self.clock = TimeBase.from_seconds(base_step)
        self.last_tick = -1
        """The last tick whose row is complete."""

    @staticmethod
    def not_finite(plant: Plant, out: np.ndarray, t: float) -> None:
        """Raise the RunError for a plant output that is not finite."""
        _not_finite(plant, out, t)

    # --- setup: everything that can be refused before the run ---------------------------

    def setup(self, duration: float) -> None:
        """Resolve the bus and every index, rate and order; raise ScenarioError if the run
        cannot be made (nothing is reset or stepped)."""
        clock = self.clock
        self.n_ticks = clock.ticks(duration, "duration")
        reads = input_signals(self.plants, self.wiring.connections)
        names = bus_layout(self.plants, self.blocks, reads)
        index = {name: i for i, name in enumerate(names)}
        self.names = names
        in_idx = {id(p): _indices(index, r) for p, r in zip(self.plants, reads)}
        periods = {id(p): clock.ticks(p.period, f"{p.name}.period") for p in self.plants}
        self._block_ports = self._resolve_blocks(index, reads)
        feed_plants = feedthrough_order(self.plants, self.wiring)
        self.faults: FaultStages = stage_faults(self.manipulators, names, index, feed_plants)
        self.signal_names = names + self.faults.columns
        fed = {id(p) for p in feed_plants}
        # Step 1 reads every plant, step 4 passes through the feedthrough plants, step 5 sets
        # the inputs of the others and steps every plant.
        self._reads = [(p, periods[id(p)], _indices(index, p.outputs)) for p in self.plants]
        self._feeds = [(p, periods[id(p)], _indices(index, p.outputs), in_idx[id(p)],
                        self.faults.after_plant[id(p)]) for p in feed_plants]
        self._steps = [(p, periods[id(p)], in_idx[id(p)], id(p) not in fed)
                       for p in self.plants]
        self._fixed_delay = self.latency.fixed_ticks(clock.base_step)

    def _resolve_blocks(self, index: dict[str, int], reads: Sequence[tuple[str, ...]]
                        ) -> list[_BlockPort]:
        plant_inputs = {name for r in reads for name in r}
        delays = self.latency.mode != "zero"
        return [_BlockPort(block, self.clock.ticks(block.period, f"{block.name}.period"),
                           _indices(index, block.inputs), _indices(index, block.outputs),
                           delayed=delays and bool(plant_inputs.intersection(block.outputs)))
                for block in self.blocks]

    # --- initialize: the trace, every part reset, observers started ----------------------

    def initialize(self, scenario: str = "", controller: str = "",
                   geometry: Geometry = Geometry()) -> RunInfo:
        """Allocate the trace and the bus copies, reset every part, start the observers."""
        n_ticks, n_bus = self.n_ticks, len(self.names)
        self.times = np.arange(n_ticks + 1) * self.clock.base_ns / 1e9
        self.values = np.full((n_ticks + 1, len(self.signal_names)), np.nan)
        self.bus = np.zeros(n_bus)
        self.seen = np.zeros(n_bus) if self.faults.sensors else self.bus  # what blocks read
        self.applied = np.zeros(n_bus) if self.faults.actuators else self.bus  # plants get
        self.pending: list[tuple[int, np.ndarray, np.ndarray]] = []
        self.calls = {block.name: BlockCalls() for block in self.blocks}
        self.last_tick = -1
        self.ended: SimulationEnded | None = None
        self.final_tick = n_ticks
        """The last tick: the duration's, or earlier when a plant ends the run."""
        self._loop = (self._reads, self._block_ports, self._feeds, self._steps, self.observers,
                      self.times, self.values, self.bus, self.seen, self.applied, n_bus,
                      bool(self.faults.sensors), bool(self.faults.actuators))
        info = RunInfo(scenario, controller, self.clock.base_step,
                       n_ticks, self.signal_names, self.times, self.values, list(self.blocks),
                       geometry)
        for part in (*self.plants, *self.blocks, *self.manipulators):
            part.reset()
        self.compiled: CompiledLoop | None = compiled_loop(self)
        """The C loop ``run`` steps the quiet ticks with, None for the Python path."""
        for observer in self.observers:
            observer.start(info)
        return info

    # --- step: one tick in the documented order ---------------------------------------

    def step(self, tick: int) -> None:
        """Tick ``tick``: steps 1 to 5 of the module's order (no blocks, no stepping at the
        last tick). Raises RunError when a plant fails or an output is not finite."""
        (reads, ports, feeds, steps, observers, times, values, bus, seen, applied, n_bus,
         sensed, actuated) = self._loop  # locals: the tick is the hot path
        t = times[tick]
        row = values[tick]
        for plant, period_ticks, out_idx in reads:  # 1. plant outputs at t_k
            if tick % period_ticks == 0:
                out = plant.get_outputs()
                if not _isfinite(sum(out.tolist())):  # NaN and inf survive a sum
                    _not_finite(plant, out, t)
                bus[out_idx] = out
        if self.pending:  # 2. delayed block outputs, then sensor faults
            self._deliver(tick)
        if sensed:
            seen[:] = bus
            for m, i, col in self.faults.sensors:
                seen[i] = row[col] = m.apply(tick, t, seen[i])
        last = tick == self.final_tick
        for port in ports:  # 3. the blocks due now, in order
            if tick % port.period_ticks or last:
                continue
            self._call(port, tick, t, seen, sensed)
        if actuated:  # 4. actuator faults, the feedthrough pass, the row
            applied[:] = bus
            for m, i, col in self.faults.actuators_now:
                applied[i] = row[col] = m.apply(tick, t, applied[i])
        if feeds:
            self._feed_through(tick, t, row)
        row[:n_bus] = bus
        self.last_tick = tick
        for observer in observers:
            observer.step_complete(tick)
        if last:
            if self.ended is not None:  # a plant ended the run: this was its last row
                raise self.ended
            return
        for plant, period_ticks, in_idx, set_here in steps:  # 5. inputs, step
            if tick % period_ticks == 0:
                if set_here:  # feedthrough plants got theirs in step 4
                    plant.set_inputs(applied[in_idx])
                try:
                    plant.do_step(t, plant.period)
                except SimulationEnded as ended:
                    self._end_at(tick, period_ticks, ended)

    def _end_at(self, tick: int, period_ticks: int, ended: SimulationEnded) -> None:
        """Step 5 when a plant asks to end the run: the tick at the end of its step becomes
        the last one if the model got there, else this tick is (then it raises now)."""
        n_ticks = self.n_ticks
        final = min(tick + period_ticks, n_ticks)
        t_final = self.times[final]
        if ended.time < t_final - 1e-9 * max(1.0, abs(t_final)):
            final = tick
        if self.ended is None or final < n_ticks:
            self.ended = ended
        if final == tick:
            raise ended
        self.final_tick = min(self.final_tick, final)

    def _deliver(self, tick: int) -> None:
        """Step 2: put the delayed outputs that are due on the bus."""
        still = []
        for due, idx, out in self.pending:
            if due <= tick:
                self.bus[idx] = out
            else:
                still.append((due, idx, out))
        self.pending = still

    def _call(self, port: _BlockPort, tick: int, t: float, seen: np.ndarray,
              sensed: bool) -> None:
        """Step 3 for one block: call it, log the call, put its outputs on the bus (now or
        after its latency)."""
        block = port.block
        log = self.calls[block.name]
        start = time.perf_counter()
        out = _call_block(block, t, seen[port.input_idx], log)
        wall = time.perf_counter() - start
        log.ticks.append(tick)
        log.wall_times.append(wall)
        if wall > block.period:
            log.overruns += 1
        delay = 0
        if port.delayed and out is not None:
            latency = self.latency
            delay = (latency.measured_ticks(wall, self.clock.base_step) if latency.measured
                     else self._fixed_delay)
        log.delay_ticks.append(delay)
        if out is None:
            pass  # the block failed: its outputs stay as they were
        elif delay:
            self.pending.append((tick + delay, port.output_idx, out))
        else:
            self.bus[port.output_idx] = out
            if sensed:
                seen[port.output_idx] = out
        for observer in self.observers:
            observer.block_stepped(tick, block, wall)

    def _feed_through(self, tick: int, t: float, row: np.ndarray) -> None:
        """Step 4: the direct-feedthrough plants in dependency order, their outputs read
        again, actuator faults on those outputs right after."""
        bus, applied, faulted = self.bus, self.applied, bool(self.faults.actuators)
        for plant, period_ticks, out_idx, in_idx, faults in self._feeds:
            if tick % period_ticks == 0:
                plant.set_inputs(applied[in_idx])
                out = plant.get_outputs()
                if not _isfinite(sum(out.tolist())):
                    _not_finite(plant, out, t)
                bus[out_idx] = out
                if faulted:
                    applied[out_idx] = out
                    for m, i, col in faults:
                        applied[i] = row[col] = m.apply(tick, t, applied[i])

    # --- run: every tick, and the end of the run --------------------------------------

    def run(self) -> Trace:
        """Step every tick; a RunError or Ctrl-C ends the run at that tick (see simulate).
        The observers are finished in any case."""
        failure: str | None = None
        error: BaseException | None = None
        try:
            if self.compiled is not None:
                self.compiled.run()
            else:
                step = self.step
                for tick in range(self.n_ticks + 1):
                    step(tick)
        except SimulationEnded:  # the normal end, before the duration (step set self.ended)
            pass
        except TestbenchError as caught:
            failure, error = str(caught), caught
        except KeyboardInterrupt as caught:
            shown = self.times[max(self.last_tick, 0)]
            failure = f"interrupted by the user after t = {shown:.6g} s"
            error = caught
        finally:
            for observer in self.observers:
                observer.finish(self.last_tick, failure)
        return Trace(self.times, self.signal_names, self.values, self.calls, self.last_tick,
                     failure, error, self.ended)


def simulate(
    plants: Sequence[Plant],
    blocks: Sequence[DiscreteBlock],
    duration: float,
    base_step: float,
    observers: Sequence[Observer] = (),
    latency: Latency = Latency(),
    scenario: str = "",
    controller: str = "",
    geometry: Geometry = Geometry(),
    manipulators: Sequence[Manipulator] = (),
    wiring: Wiring = NO_WIRING,
) -> Trace:
    """Run plants and blocks together for ``duration`` seconds and return the trace.

    A ``RunError`` (a plant step fails, a plant output is not finite) or Ctrl-C stops the
    run at that tick and is not raised: the trace comes back with the rows completed so
    far, ``failure`` saying why and ``error`` holding the exception, and every observer has
    been finished with those rows. A plant that ends the run (``SimulationEnded``) ends it
    normally at that time: ``failure`` None, ``ended`` saying who and when. A block that
    raises does not stop the run: its outputs stay as they were (held), the call is counted
    in ``BlockCalls.errors`` and its diagnostics say so. Errors in the setup are raised.
    ``wiring`` connects plant inputs to other bus signals than their own names and declares
    feedthrough for plants.
    """
    algorithm = FixedStepAlgorithm(plants, blocks, base_step, wiring=wiring, latency=latency,
                                   manipulators=manipulators, observers=observers)
    algorithm.setup(duration)
    algorithm.initialize(scenario, controller, geometry)
    return algorithm.run()


def _not_finite(plant: Plant, out: np.ndarray, t: float) -> None:
    bad = [n for n, v in zip(plant.outputs, out) if not math.isfinite(v)]
    raise RunError(f"t = {t:.6g} s: output {', '.join(bad)} of '{plant.name}' "
                   "is not finite (NaN or infinite)")


def _call_block(block: DiscreteBlock, t: float, inputs: np.ndarray,
                log: BlockCalls) -> np.ndarray | None:
    """Call a block; if it raises, count it, say so in its diagnostics and return None."""
    try:
        out = np.asarray(block.step(t, inputs), dtype=float)
        if out.shape != (len(block.outputs),):
            raise ValueError(f"returned {out.shape[0] if out.ndim else 'a scalar'} values "
                             f"for outputs {', '.join(block.outputs)}")
        return out
    except Exception as caught:  # noqa: BLE001 - a failing controller must not stop the run
        message = f"t = {t:.6g} s: {type(caught).__name__}: {caught}"
        log.errors += 1
        log.last_error = message
        block.diagnostics = Diagnostics("error", {"errors": float(log.errors)})
        return None


__all__ = ["FixedStepAlgorithm", "simulate"]
