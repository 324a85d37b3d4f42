"""The master: steps plants and calls discrete blocks on one integer-tick clock.

Order within tick k (time t_k = k * base_step), fixed for every run:

1. read the outputs of every plant onto the bus (their values at t_k);
2. apply block outputs whose latency has elapsed;
   sensor faults (manipulators, stage "measure") change a copy of the bus the blocks read;
3. call the blocks due at k (``k % period_ticks == 0``, k < last), in the order given; each reads
   the bus as it stands, so a reference block listed before a controller feeds it in the
   same tick. Outputs stay on the bus until the block's next call (zero-order hold);
4. actuator faults (stage "actuate") change a copy of the bus the plants take inputs from;
   then the direct-feedthrough plants (a plant whose ``feedthrough`` attribute says an
   output depends on an input at the same instant, e.g. a saturation between controller
   and vehicle) get their inputs and have their outputs read again, in topological order
   of those dependencies, so a controller output passes through them within the tick
   (actuator faults on their outputs act right after). A cycle among them is an algebraic
   loop, refused before the run. Blocks saw these plants' outputs of step 1;
   the bus, and each changed signal, is now row k of the trace; observers are told;
5. hand every plant its inputs and step it from t_k to t_k + its period.

The last tick (t = duration) is read and recorded (after the feedthrough pass of step 4),
but no block is called and nothing is stepped, so a 12 s run at 0.01 s
makes exactly 1200 plant steps and calls a 0.1 s controller 120 times (t = 0 ... 11.9).
The scheduler knows nothing of Rerun or of any one controller.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from testbench.core.blocks import Diagnostics, DiscreteBlock, Manipulator, Plant
from testbench.core.errors import RunError, ScenarioError, TestbenchError
from testbench.core.observers import Geometry, Observer, RunInfo
from testbench.master.feedthrough import feedthrough_order
from testbench.core.timebase import TimeBase


@dataclass(frozen=True)
class Latency:
    """When a controller's output reaches the plant.

    ``zero``: at once, in the tick it was computed (the paper's assumption). ``measured``:
    after the call's measured wall time, rounded up to whole base steps. ``fixed``: after
    ``seconds``, rounded up to whole base steps. Applies to blocks that drive a plant input.
    """

    mode: str = "zero"
    seconds: float = 0.0

    @classmethod
    def parse(cls, text: str | float) -> Latency:
        if isinstance(text, (int, float)) and not isinstance(text, bool):
            value = float(text)
        elif text in ("zero", "measured"):
            return cls(str(text))
        else:
            try:
                value = float(text)
            except (TypeError, ValueError):
                raise ScenarioError(
                    f"latency = {text!r}: use 'zero', 'measured' or a delay in seconds"
                ) from None
        if not (value >= 0 and math.isfinite(value)):
            raise ScenarioError(f"latency = {text!r}: a fixed delay must be >= 0 seconds")
        return cls("fixed", value)


@dataclass
class BlockCalls:
    """The scheduler's own account of one block's calls."""

    ticks: list[int] = field(default_factory=list)
    wall_times: list[float] = field(default_factory=list)
    delay_ticks: list[int] = field(default_factory=list)
    overruns: int = 0
    errors: int = 0
    """Calls that raised; the block's outputs were held instead."""
    last_error: str | None = None


@dataclass
class Trace:
    """What a run produced: the bus at every tick and every block call."""

    times: np.ndarray
    signal_names: tuple[str, ...]
    values: np.ndarray
    calls: dict[str, BlockCalls]
    last_tick: int
    failure: str | None = None
    error: BaseException | None = None

    def signal(self, name: str) -> np.ndarray:
        """One signal over the ticks that ran."""
        return self.values[: self.last_tick + 1, self.signal_names.index(name)]


@dataclass
class _Wiring:
    """Bus indices of one block, resolved once before the run."""

    block: DiscreteBlock
    period_ticks: int
    input_idx: np.ndarray
    output_idx: np.ndarray
    delayed: bool


def _bus_layout(plants: Sequence[Plant], blocks: Sequence[DiscreteBlock]) -> tuple[str, ...]:
    """Every signal once: plant outputs, then block outputs; one writer per signal."""
    names: list[str] = []
    writer: dict[str, str] = {}
    for part in [*plants, *blocks]:
        for name in part.outputs:
            if name in writer:
                raise ScenarioError(
                    f"signal '{name}' is written by both '{writer[name]}' and '{part.name}': "
                    "map one of them to another name"
                )
            writer[name] = part.name
            names.append(name)
    for part in [*plants, *blocks]:
        for name in part.inputs:
            if name not in writer:
                raise ScenarioError(
                    f"'{part.name}' reads signal '{name}' but no block provides it "
                    f"(signals: {', '.join(names)})"
                )
    return tuple(names)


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
) -> Trace:
    """Run plants and blocks together for ``duration`` seconds and return the trace.

    A ``RunError`` (a plant step fails, a plant output is not finite) or Ctrl-C stops the
    run at that tick and is not raised: the trace comes back with the rows completed so
    far, ``failure`` saying why and ``error`` holding the exception, and every observer has
    been finished with those rows. A block that raises does not stop the run: its outputs
    stay as they were (held), the call is counted in ``BlockCalls.errors`` and its
    diagnostics say so. Errors in the setup are raised.
    """
    clock = TimeBase.from_seconds(base_step)
    n_ticks = clock.ticks(duration, "duration")
    names = _bus_layout(plants, blocks)
    index = {name: i for i, name in enumerate(names)}
    plant_inputs = {name for plant in plants for name in plant.inputs}

    plant_wiring = []
    for plant in plants:
        plant_wiring.append(
            (
                plant,
                clock.ticks(plant.period, f"{plant.name}.period"),
                np.array([index[n] for n in plant.outputs], dtype=np.intp),
                np.array([index[n] for n in plant.inputs], dtype=np.intp),
            )
        )
    wiring = [
        _Wiring(
            block,
            clock.ticks(block.period, f"{block.name}.period"),
            np.array([index[n] for n in block.inputs], dtype=np.intp),
            np.array([index[n] for n in block.outputs], dtype=np.intp),
            delayed=latency.mode != "zero" and bool(plant_inputs.intersection(block.outputs)),
        )
        for block in blocks
    ]
    # Direct-feedthrough plants, in dependency order: re-read after the blocks (step 4).
    feed_plants = feedthrough_order(plants)
    feed_ids = {id(p) for p in feed_plants}
    calls = {block.name: BlockCalls() for block in blocks}
    measured = latency.mode == "measured"
    fixed_delay = math.ceil(round(latency.seconds / clock.base_step, 9))

    # Faults act on copies of the bus; each changed signal gets a column of its own.
    sensors, actuators, extra = [], [], []
    for m in manipulators:
        if m.signal not in index:
            raise ScenarioError(
                f"fault '{m.name}' acts on signal '{m.signal}', which no block provides "
                f"(signals: {', '.join(names)})"
            )
        if m.stage not in ("measure", "actuate"):
            raise ScenarioError(f"fault '{m.name}': stage {m.stage!r} is not 'measure' or 'actuate'")
        column = f"{m.signal}.{'measured' if m.stage == 'measure' else 'applied'}"
        if column not in extra:
            extra.append(column)
        stage = sensors if m.stage == "measure" else actuators
        stage.append((m, index[m.signal], len(names) + extra.index(column)))
    all_names = names + tuple(extra)
    # Actuator faults on a feedthrough plant's outputs act once those are read (step 4).
    feed_outputs = {n for p in feed_plants for n in p.outputs}
    late = {id(p): [a for a in actuators if names[a[1]] in p.outputs] for p in feed_plants}
    actuators_now = [a for a in actuators if names[a[1]] not in feed_outputs]
    feed_wiring = [
        (p, clock.ticks(p.period, f"{p.name}.period"),
         np.array([index[n] for n in p.outputs], dtype=np.intp),
         np.array([index[n] for n in p.inputs], dtype=np.intp), late[id(p)])
        for p in feed_plants
    ]

    times = np.arange(n_ticks + 1) * clock.base_ns / 1e9
    values = np.full((n_ticks + 1, len(all_names)), np.nan)
    n_bus = len(names)
    bus = np.zeros(n_bus)
    seen = np.zeros(n_bus) if sensors else bus  # what the blocks read
    applied = np.zeros(n_bus) if actuators else bus  # what the plants get
    pending: list[tuple[int, np.ndarray, np.ndarray]] = []
    info = RunInfo(scenario, controller, clock.base_step, n_ticks, all_names, times, values,
                   list(blocks), geometry)

    for part in (*plants, *blocks, *manipulators):
        part.reset()
    for observer in observers:
        observer.start(info)

    completed = -1
    failure: str | None = None
    error: BaseException | None = None
    perf = time.perf_counter
    isfinite = math.isfinite
    try:
        for tick in range(n_ticks + 1):
            t = times[tick]
            row = values[tick]
            for plant, period_ticks, out_idx, _ in plant_wiring:
                if tick % period_ticks == 0:
                    out = plant.get_outputs()
                    if not isfinite(sum(out.tolist())):  # NaN and inf survive a sum
                        _not_finite(plant, out, t)
                    bus[out_idx] = out
            if pending:
                still = []
                for due, idx, out in pending:
                    if due <= tick:
                        bus[idx] = out
                    else:
                        still.append((due, idx, out))
                pending = still
            if sensors:
                seen[:] = bus
                for m, i, col in sensors:
                    seen[i] = row[col] = m.apply(tick, t, seen[i])
            for w in wiring:
                if tick % w.period_ticks or tick == n_ticks:
                    continue
                block = w.block
                log = calls[block.name]
                start = perf()
                out = _call_block(block, t, seen[w.input_idx], log)
                wall = perf() - start
                log.ticks.append(tick)
                log.wall_times.append(wall)
                if wall > block.period:
                    log.overruns += 1
                delay = 0
                if w.delayed and out is not None:
                    delay = math.ceil(wall / clock.base_step) if measured else fixed_delay
                log.delay_ticks.append(delay)
                if out is None:
                    pass  # the block failed: its outputs stay as they were
                elif delay:
                    pending.append((tick + delay, w.output_idx, out))
                else:
                    bus[w.output_idx] = out
                    if sensors:
                        seen[w.output_idx] = out
                for observer in observers:
                    observer.block_stepped(tick, block, wall)
            if actuators:
                applied[:] = bus
                for m, i, col in actuators_now:
                    applied[i] = row[col] = m.apply(tick, t, applied[i])
            for plant, period_ticks, out_idx, in_idx, faults in feed_wiring:
                if tick % period_ticks == 0:
                    plant.set_inputs(applied[in_idx])
                    out = plant.get_outputs()
                    if not isfinite(sum(out.tolist())):
                        _not_finite(plant, out, t)
                    bus[out_idx] = out
                    if actuators:
                        applied[out_idx] = out
                        for m, i, col in faults:
                            applied[i] = row[col] = m.apply(tick, t, applied[i])
            row[:n_bus] = bus
            completed = tick
            for observer in observers:
                observer.step_complete(tick)
            if tick == n_ticks:
                break
            for plant, period_ticks, _, in_idx in plant_wiring:
                if tick % period_ticks == 0:
                    if id(plant) not in feed_ids:  # those got theirs in step 4
                        plant.set_inputs(applied[in_idx])
                    plant.do_step(t, plant.period)
    except TestbenchError as caught:
        failure, error = str(caught), caught
    except KeyboardInterrupt as caught:
        failure = f"interrupted by the user after t = {times[max(completed, 0)]:.6g} s"
        error = caught
    finally:
        for observer in observers:
            observer.finish(completed, failure)
    return Trace(times, all_names, values, calls, completed, failure, error)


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
