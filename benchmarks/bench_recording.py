"""How much recording to Rerun adds to a run.

A synthetic 12 s run at 0.01 s (1201 ticks x 10 signals, a fake MPC called every 0.1 s
with prediction and keep-out, a second block every 0.5 s) is driven N times without and
with a ``RerunRecorder`` writing a real .rrd file. Printed: the recording overhead
(recorded run minus the median unrecorded run) as median / p95 / max, the ratio against the
unrecorded synthetic run and against the ~35 ms real run the budget is set for, and where
the recorder spends its time (start: stream, sinks, blueprint, static scene; run: buffering
rows and calls, and any chunk sent while running; finish: the last chunk, the outcome, and
flushing and closing the file).

The first recorded run in a process also pays one-time initialisation inside rerun and
pyarrow; it is printed separately and left out of the statistics. On a machine shared with
other work the spread is wide: the minimum is the best estimate of the uncontended cost,
the CPU time (all threads) the steadiest figure of the work done.

``--per-second`` records with a chunk every simulated second whatever the wall clock
(``min_flush_wall=0``), to show what the wall-clock gate saves.

``--real`` (issue 15, goal 3) times the real 12 s PID overtake through ``testbench.run``
without and with recording, interleaved, beside Rerun's own floor: an empty recording with
the same sink and blueprint (a memory sink written at the end, as a fast run is now; and the
file sink every run used before). Every file is new, as ``testbench run`` writes them by
default; one variant rewrites last round's files instead, which ext4 charges in wall time.
``--vs OTHER_CHECKOUT`` adds that checkout's recorder as an observer of the same runs (its
module loaded from the file), for a same-run baseline. The CPU figures (all threads, pair by
pair) are the ones to read on a shared machine.

``--sweep`` (issue 15, goal 3) times what a sweep worker runs per point (``run_point``) for
12 s overtake points under mpc-sloped, alternating without and with a kept recording
(``--keep-rrd``), in one process: the cost of a recording in a sweep. It runs the
``testbench`` that is imported, so ``PYTHONPATH=OTHER_CHECKOUT`` gives another checkout's.

``--bound`` (issue 15, goal 3: can it be met with Rerun 0.41 at all?) takes every scalar
series, map row and text today's recorder wrote for the real 12 s PID run (read back from
its .rrd) and writes the same rows and values again in the cheapest forms Rerun offers,
each a whole recording (stream, memory sink, name, its own layout, the data, the file),
in the same interleaved rounds as Rerun's floor and today's recorder: (a) today's entities,
(b) one entity per panel of the default layout (a multi-series ``Scalars`` batch per row,
the names in a static ``SeriesLines``), (c) one entity per time grid (every tick; every
controller call), its panels chosen by ``visible_series`` overrides in the layout, (d) one
entity and one chunk for every scalar, each series a custom component (float64, then
float32) that the layout's ``SeriesLines`` visualizers read by component mapping. (a)-(c)
once building their Arrow columns from numpy in the timed part (what a recorder must do),
once from ready columns; (d) from ready columns only: Rerun's cost alone. Every file is
read back (``testbench.recording.reader`` and Rerun's ``RrdReader``) and checked value for
value against the run.

    python benchmarks/bench_recording.py [-n 50] [--per-second] [--real [--vs /tmp/main]]
    python benchmarks/bench_recording.py --sweep [-n 60]
    python benchmarks/bench_recording.py --bound [-n 30]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import statistics
import sys
import tempfile
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import rerun as rr
import rerun.blueprint as rrb
from rerun.blueprint.encodings import ComponentSourceKind, VisualizerComponentMapping
from rerun.chunk import RrdReader

sys.path.insert(0, str(Path(__file__).parent))

from _stats import machine  # noqa: E402

import testbench  # noqa: E402
from testbench.assembly.runner import RunResult, summary_path_for  # noqa: E402
from testbench.core.observers import Geometry  # noqa: E402
from testbench.recording import APP_ID, RerunRecorder  # noqa: E402
from testbench.recording import columns as col  # noqa: E402
from testbench.recording.blueprint import _Layout, build_blueprint, send_blueprint  # noqa: E402
from testbench.recording.demo import drive, make_run, overtaking_trace  # noqa: E402
from testbench.recording.reader import read_recording  # noqa: E402

REAL_RUN_MS = 35.0
TODAY_FLOOR = "floor: today's layout, no data"
_RECORDER_OPTIONS: dict = {}


class _PhaseTimer:
    """Wraps a recorder and adds up the time spent in each of its observer calls."""

    def __init__(self, inner: RerunRecorder) -> None:
        self.inner = inner
        self.start_s = self.run_s = self.finish_s = 0.0

    def start(self, info):
        t0 = time.perf_counter()
        self.inner.start(info)
        self.start_s += time.perf_counter() - t0

    def step_complete(self, tick):
        t0 = time.perf_counter()
        self.inner.step_complete(tick)
        self.run_s += time.perf_counter() - t0

    def block_stepped(self, tick, block, wall_time):
        t0 = time.perf_counter()
        self.inner.block_stepped(tick, block, wall_time)
        self.run_s += time.perf_counter() - t0

    def finish(self, last_tick, failure):
        t0 = time.perf_counter()
        self.inner.finish(last_tick, failure)
        self.finish_s += time.perf_counter() - t0


def _timed_run(path: Path | None, phases: bool = True) -> tuple[float, float, _PhaseTimer | None]:
    """(wall s, CPU s of the whole process incl. rerun's threads, phase times) of one run."""
    info = make_run()
    observers = []
    if path is not None:
        recorder = RerunRecorder(path, **_RECORDER_OPTIONS)
        observers = [_PhaseTimer(recorder) if phases else recorder]
    c0, t0 = time.process_time(), time.perf_counter()
    drive(info, observers)
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    return wall, cpu, (observers[0] if phases and observers else None)


def _stats(ms: list[float]) -> str:
    a = np.asarray(ms)
    return (f"median {np.median(a):6.2f}  p95 {np.percentile(a, 95):6.2f}  max {a.max():6.2f}"
            f"  (min {a.min():6.2f}) ms")


def _recorder_of(checkout: Path) -> type:
    """The ``RerunRecorder`` class of another checkout, loaded from its file."""
    file = checkout / "testbench" / "recording" / "recorder.py"
    spec = importlib.util.spec_from_file_location("baseline_recorder", file)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up here
    spec.loader.exec_module(module)
    return module.RerunRecorder


def _empty_recording(path: Path, memory: bool, names: list[str], blocks: list[str]) -> None:
    """Rerun's floor: a stream, its sink, the recording name and the blueprint, closed."""
    rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4(),
                             batcher_config=rr.ChunkBatcherConfig.NEVER())
    stored = rec.memory_recording() if memory else None
    if not memory:
        rec.set_sinks(rr.FileSink(path))
    rec.send_recording_name("overtake / pid")
    send_blueprint(rec, names, blocks, Geometry())
    if stored is not None:
        path.write_bytes(stored.drain_as_bytes())
    rec.disconnect()


def real_runs(n: int, vs: Path | None) -> None:
    """The 12 s PID overtake without and with recording, and the floor, interleaved."""
    folder = Path(tempfile.mkdtemp())
    result = testbench.run(controller="pid", scenario="overtake", out=folder / "w.rrd")
    names, blocks = list(result.signals)[1:], list(result.blocks)

    def plain() -> None:
        testbench.run(controller="pid", scenario="overtake", record=False)

    def recorded() -> None:
        testbench.run(controller="pid", scenario="overtake", out=folder / "r.rrd")

    def rewritten() -> None:
        testbench.run(controller="pid", scenario="overtake", out=folder / "o.rrd")

    variants = {"without recording": plain, "with recording": recorded,
                "with recording, rewriting last round's files": rewritten,
                "floor: empty recording, memory sink":
                    lambda: _empty_recording(folder / "m.rrd", True, names, blocks),
                "floor: empty recording, file sink":
                    lambda: _empty_recording(folder / "f.rrd", False, names, blocks)}
    if vs is not None:
        baseline = _recorder_of(vs)
        variants[f"with {vs}'s recorder"] = lambda: testbench.run(
            controller="pid", scenario="overtake", record=False,
            observers=[baseline(folder / "b.rrd")])
    for fn in variants.values():  # warm-up: rerun's one-time start, the reused blueprint
        fn(), fn()
    # Every file new, as `testbench run` and a sweep write them (the last one removed before
    # the clock starts): rewriting a file in place costs ~4 ms of wall on ext4, which pushes a
    # truncated-and-rewritten file out at close; one variant shows it.
    fresh = [folder / name for name in ("r.rrd", "m.rrd", "f.rrd", "b.rrd")]
    fresh.append(summary_path_for(folder / "r.rrd"))
    times: dict[str, list[float]] = {name: [] for name in variants}
    cpu: dict[str, list[float]] = {name: [] for name in variants}
    for _ in range(n):
        for name, fn in variants.items():
            for path in fresh:
                path.unlink(missing_ok=True)
            c0, start = time.process_time(), time.perf_counter()
            fn()
            times[name].append((time.perf_counter() - start) * 1e3)
            cpu[name].append((time.process_time() - c0) * 1e3)
    print(f"real 12 s PID overtake, testbench.run in-process, {n} rounds interleaved")
    for name, ms in times.items():
        print(f"  {name:<40} {_stats(ms)}; CPU (all threads) median {np.median(cpu[name]):.2f}")
    for label, table in (("wall", times), ("CPU", cpu)):
        plain_ms = table["without recording"]
        added = [r - p for r, p in zip(table["with recording"], plain_ms)]
        ratios = [r / p for r, p in zip(table["with recording"], plain_ms)]
        floor = float(np.median(table["floor: empty recording, memory sink"]))
        print(f"  {label}: recording adds {_stats(added)} (pair by pair); ratio with / without "
              f"median {np.median(ratios):.2f} (goal 1.30); floor + 2 ms = {floor + 2:.2f} ms "
              f"against {np.median(added):.2f} ms added")
        if vs is not None:
            old = [r - p for r, p in zip(table[f"with {vs}'s recorder"], plain_ms)]
            print(f"  {label}: {vs}'s recorder adds median {np.median(old):.2f} ms; this one / "
                  f"that one, pair by pair: {np.median([a / b for a, b in zip(added, old)]):.2f}")


def sweep_points(n: int) -> None:
    """CPU per sweep point (``run_point``) without and with a kept recording, alternating."""
    from testbench.studies.sweep.study import Point
    from testbench.studies.sweep.worker import run_point

    folder = Path(tempfile.mkdtemp())
    speeds = [14.0 + 10.0 * (i % 8) / 7 for i in range(max(n, 3))]  # the warm-up takes 3

    def point(i: int, out: Path | None) -> Point:
        sets = (f"lead.v={speeds[i]}",)
        return Point(f"p{i}", i, "overtake", "mpc-sloped", sets, {}, "", None if out is None else str(out))

    for i in range(3):  # warm-up: rerun's one-time start, the blueprint, the MPC build
        run_point(point(i, None)), run_point(point(i, folder / f"w{i}.rrd"))
    cpu: dict[str, list[float]] = {"without recording": [], "with recording": []}
    for i in range(n):
        for name, out in (("without recording", None), ("with recording", folder / f"p{i}.rrd")):
            c0 = time.process_time()
            row = run_point(point(i, out))
            cpu[name].append((time.process_time() - c0) * 1e3)
            if not row.get("completed", True) or "failure_kind" in row:
                raise SystemExit(f"point {i} failed: {row.get('failure')}")
    print(f"run_point, 12 s overtake under mpc-sloped, {n} points alternating, CPU (all threads)")
    for name, ms in cpu.items():
        print(f"  {name:<20} {_stats(ms)}")
    added = [r - p for r, p in zip(cpu["with recording"], cpu["without recording"])]
    print(f"  a recording costs   {_stats(added)} (pair by pair)")


# --- --bound: the cheapest forms Rerun offers for the same data (issue 15, goal 3) ----------


class _Ns:
    """A ``sim_time`` column from ready int64 nanoseconds (the ``TimeColumnLike`` protocol)."""

    __slots__ = ("array",)

    def __init__(self, ns: np.ndarray) -> None:
        self.array = pa.array(np.asarray(ns, dtype=np.int64)).view(pa.duration("ns"))

    def timeline_name(self) -> str:
        return col.TIMELINE

    def as_arrow_array(self) -> pa.Array:
        return self.array


@dataclass
class _Scalar:
    """One scalar series as today's recorder wrote it: entity path (no leading slash),
    times in ns, float64 values."""

    path: str
    ns: np.ndarray
    values: np.ndarray


@dataclass
class _Captured:
    """Everything today's recorder wrote for one run: its scalar series, and the rest (map,
    texts) as ready columns ``(path, times or None, columns)``, sent alike by every form."""

    scalars: list[_Scalar]
    rest: list[tuple[str, _Ns | None, list[col.Col]]]

    def send_rest(self, rec: rr.RecordingStream) -> None:
        for path, times, columns in self.rest:
            indexes = [] if times is None else [times]
            rec.send_columns(path, indexes=indexes, columns=columns, strict=True)


@dataclass
class _Group:
    """One entity of a form: the series it holds as one ``Scalars`` batch per row, and
    their names (a static ``SeriesLines``) if more than one."""

    entity: str
    members: list[_Scalar]
    names: list[str] | None = None

    def columns(self) -> tuple[col.TimeCol, col.Col]:
        first = self.members[0]
        if len(self.members) == 1:
            return col.TimeCol(first.ns / 1e9), col.scalars(first.values)
        for m in self.members[1:]:
            if not np.array_equal(m.ns, first.ns):
                raise SystemExit(f"{m.path}: not on the times of {first.path}")
        values = np.column_stack([m.values for m in self.members])
        rows, k = values.shape
        offsets = pa.array(np.arange(0, rows * k + 1, k, dtype=np.int32))
        batches = pa.ListArray.from_arrays(offsets, pa.array(values.reshape(-1)))
        return col.TimeCol(first.ns / 1e9), col.Col(col.SCALARS, batches)

    def names_column(self) -> col.Col | None:
        if self.names is None:
            return None
        names = pa.array([self.names], type=pa.list_(pa.utf8()))
        return col.Col(rr.SeriesLines.descriptor_names(), names)


@dataclass
class _Form:
    """One way of writing the captured data: its layout, what it sends (None: only the
    stream, the name and the layout: that layout's floor), and its read-back check."""

    label: str
    layout: _Layout
    send: Callable[[rr.RecordingStream], None] | None = None
    check: Callable[[Path], None] | None = None
    floor: str = ""
    """The label of the floor of its layout, if not today's."""


def _descriptor(field: pa.Field) -> rr.ComponentDescriptor:
    meta = {k.decode(): v.decode() for k, v in (field.metadata or {}).items()}
    return rr.ComponentDescriptor(meta["rerun:component"], archetype=meta.get("rerun:archetype"),
                                  component_type=meta.get("rerun:component_type"))


def _capture(path: Path, result: RunResult) -> _Captured:
    """Read back today's recording (the stream's own properties are each form's floor, not
    data), checked against the run's own trace and robustness: what every form must hold."""
    scalars, rest = [], []
    for chunk in RrdReader(path).stream():
        if chunk.entity_path == "/__properties":
            continue
        batch = chunk.to_record_batch()
        times = None if chunk.is_static else batch.column(col.TIMELINE).cast(pa.int64()).to_numpy()
        fields = [f for f in batch.schema if (f.metadata or {}).get(b"rerun:kind") == b"data"]
        if [f.name for f in fields] == ["Scalars:scalars"] and times is not None:
            values = pc.list_flatten(batch.column("Scalars:scalars")).to_numpy()
            if len(values) != len(times):
                raise SystemExit(f"{chunk.entity_path}: not one scalar per row")
            scalars.append(_Scalar(chunk.entity_path.lstrip("/"), times, values.astype(np.float64)))
        else:
            columns = [col.Col(_descriptor(f), batch.column(f.name)) for f in fields]
            rest.append((chunk.entity_path, None if times is None else _Ns(times), columns))
    by_path = {s.path: s for s in scalars}
    truth = {f"signals/{rr.escape_entity_path_part(n)}": (result.times, v)
             for n, v in result.signals.items() if n != "time"}
    truth.update({f"requirements/{rr.escape_entity_path_part(v.name)}": (v.t, v.rho)
                  for v in result.verdicts})
    for path, (t, v) in truth.items():
        s = by_path.get(path)
        if s is None or not (np.array_equal(s.ns, np.rint(np.asarray(t) * 1e9).astype(np.int64))
                             and np.array_equal(s.values, v)):
            raise SystemExit(f"{path}: today's recording does not hold the run's values")
    return _Captured(scalars, rest)


def _views(container: rrb.Container) -> list[rrb.View]:
    views = []
    for part in container.contents:
        views.extend([part] if isinstance(part, rrb.View) else _views(part))
    return views


def _time_series_views(blueprint: rrb.Blueprint) -> list[rrb.View]:
    return [v for v in _views(blueprint.root_container) if v.class_identifier == "TimeSeries"]


def _shows(view: rrb.View, path: str) -> bool:
    """Whether a view's entity query holds ``/path``, for the rules the default layout uses
    (exact paths, ``prefix/**``, ``- `` exclusions, ``$origin``)."""
    rules = [view.contents] if isinstance(view.contents, str) else list(view.contents)
    full, shown = "/" + path, False
    for rule in rules:
        exclude = rule.startswith("- ")
        rule = (rule[2:] if exclude else rule).replace("$origin", str(view.origin).rstrip("/"))
        hit = full == rule or (rule.endswith("/**") and (full + "/").startswith(rule[:-2]))
        if hit and exclude:
            return False
        shown = shown or hit
    return shown


def _relayout(blueprint: rrb.Blueprint,
              contents: Callable[[rrb.View], tuple[list[str], dict]]) -> _Layout:
    """The layout with each time-series view's contents and overrides replaced."""
    for view in _time_series_views(blueprint):
        view.contents, view.visualizer_overrides = contents(view)
    return _Layout(APP_ID, blueprint)


def _grouped(data: _Captured, groups: list[_Group], ready: bool,
             rest: bool = True) -> Callable[[rr.RecordingStream], None]:
    """Send the rest and the groups, their columns built from numpy in the call or ready
    beforehand."""
    def columns() -> list[tuple]:
        return [(g.entity, *g.columns(), g.names_column()) for g in groups]

    prepared = columns() if ready else None

    def send(rec: rr.RecordingStream) -> None:
        if rest:
            data.send_rest(rec)
        for entity, times, values, names in prepared or columns():
            rec.send_columns(entity, indexes=[times], columns=[values], strict=True)
            if names is not None:
                rec.send_columns(entity, indexes=[], columns=[names], strict=True)

    return send


def _check_groups(groups: list[_Group]) -> Callable[[Path], None]:
    """Read the file back with ``testbench.recording.reader``: each entity's rows hold its
    series' times and values, bit for bit, and the names in their order."""

    def check(path: Path) -> None:
        series = {k: v for k, v in read_recording(path).items() if k in {g.entity for g in groups}}
        names = {}
        for chunk in RrdReader(path).stream():
            batch = chunk.to_record_batch()
            if chunk.is_static and "SeriesLines:names" in batch.schema.names:
                names[chunk.entity_path.lstrip("/")] = batch.column("SeriesLines:names").to_pylist()[0]
        if len(series) != len(groups):
            raise SystemExit(f"{path.name}: entities {sorted(series)}")
        for g in groups:
            t, v = series[g.entity]
            v = v.reshape(len(t), -1)
            if names.get(g.entity) != g.names:
                raise SystemExit(f"{path.name}: {g.entity} names {names.get(g.entity)}")
            ns = np.rint(t * 1e9).astype(np.int64)
            for i, m in enumerate(g.members):
                if not (np.array_equal(ns, m.ns) and np.array_equal(v[:, i], m.values)):
                    raise SystemExit(f"{path.name}: {g.entity} series {i} ({m.path}) differs")

    return check


def _check_components(data: _Captured, component: dict[str, str],
                      dtype: type) -> Callable[[Path], None]:
    """Read the file back with Rerun's ``RrdReader``: each custom component's non-null rows
    are its series' times and values, cast to ``dtype`` exactly."""

    def check(path: Path) -> None:
        (chunk,) = [c for c in RrdReader(path).stream() if c.entity_path == "/signals"]
        batch = chunk.to_record_batch()
        ns = batch.column(col.TIMELINE).cast(pa.int64()).to_numpy()
        for s in data.scalars:
            column = batch.column(component[s.path])
            have = column.is_valid().to_numpy(zero_copy_only=False)
            values = pc.list_flatten(column).to_numpy()
            if not (np.array_equal(ns[have], s.ns) and values.dtype == dtype
                    and np.array_equal(values, s.values.astype(dtype))):
                raise SystemExit(f"{path.name}: {component[s.path]} differs")

    return check


def _forms(data: _Captured, signals: list[str], blocks: list[str]) -> list[_Form]:
    """The layouts' floors and the forms of ``--bound``, each with its own layout."""

    def fresh() -> rrb.Blueprint:
        return build_blueprint(signals, blocks, Geometry())

    # (a) today's entities: one chunk per series.
    today = _Form(TODAY_FLOOR, _Layout(APP_ID, fresh()))
    a = [_Group(s.path, [s]) for s in data.scalars]
    first = data.scalars[0]
    one = _Group(first.path, [_Scalar(first.path, first.ns[:1], first.values[:1])])
    forms = [today,
             _Form("one row of one scalar (ready)", today.layout, _grouped(data, [one], True, rest=False)),
             _Form("rest alone: map, texts (ready)", today.layout, data.send_rest),
             *_variants("(a)", "today's entities", today, data, a)]

    # (b) one entity per panel: the series each time-series view shows.
    b: list[_Group] = []
    panel = {}
    for view in _time_series_views(fresh()):
        members = [s for s in data.scalars if _shows(view, s.path)]
        if len(members) == 1:
            b.append(_Group(members[0].path, members))
        elif members:
            parent = os.path.commonpath([m.path for m in members])
            slug = "_".join("".join(c if c.isalnum() else " " for c in view.name.lower()).split())
            b.append(_Group(f"{parent}/{slug}", members, [m.path[len(parent) + 1:] for m in members]))
        if members:
            panel[view.name] = b[-1].entity
    if sorted(m.path for g in b for m in g.members) != sorted(s.path for s in data.scalars):
        raise SystemExit("a series is in no panel, or in two")
    layout_b = _relayout(fresh(), lambda v: ([f"/{panel[v.name]}"] if v.name in panel else [], {}))
    floor_b = _Form("floor: (b)'s layout", layout_b)
    forms += [floor_b, *_variants("(b)", "an entity per panel", floor_b, data, b)]

    # (c) one entity per time grid (every tick; the controllers' calls); each view picks its
    # series of an entity by a visible_series override.
    grids: dict[bytes, list[_Scalar]] = {}
    for s in data.scalars:
        grids.setdefault(s.ns.tobytes(), []).append(s)
    c = [_Group("signals" if i == 0 else f"calls/{i}", ms, [m.path for m in ms])
         for i, ms in enumerate(sorted(grids.values(), key=lambda ms: -len(ms[0].ns)))]

    def c_view(view: rrb.View) -> tuple[list[str], dict]:
        shown = {f"/{g.entity}": [_shows(view, m.path) for m in g.members] for g in c}
        shown = {entity: mask for entity, mask in shown.items() if any(mask)}
        return list(shown), {entity: rr.SeriesLines(visible_series=mask) for entity, mask in shown.items()}

    layout_c = _relayout(fresh(), c_view)
    floor_c = _Form("floor: (c)'s layout", layout_c)
    forms += [floor_c, *_variants("(c)", "an entity per time grid", floor_c, data, c)]

    # (d) one entity, one chunk: each series a custom component, null between its rows; each
    # view's SeriesLines visualizers read their components by component mapping.
    grid = np.unique(np.concatenate([s.ns for s in data.scalars]))
    component = {s.path: f"signals:{s.path}" for s in data.scalars}

    def d_view(view: rrb.View) -> tuple[list[str], dict]:
        lines = [rr.SeriesLines(names=s.path).visualizer(mappings=[VisualizerComponentMapping(
                     target="Scalars:scalars", source_kind=ComponentSourceKind.SourceComponent,
                     source_component=component[s.path])])
                 for s in data.scalars if _shows(view, s.path)]
        return (["/signals"], {"/signals": lines}) if lines else ([], {})

    def d_send(dtype: type, rest: bool = True) -> Callable[[rr.RecordingStream], None]:
        columns = []
        for s in data.scalars:
            have = np.zeros(len(grid), dtype=bool)
            have[np.searchsorted(grid, s.ns)] = True
            offsets = np.zeros(len(grid) + 1, dtype=np.int32)
            np.cumsum(have, out=offsets[1:])
            lists = pa.ListArray.from_arrays(pa.array(offsets), pa.array(s.values.astype(dtype)),
                                             mask=None if have.all() else pa.array(~have))
            columns.append(col.Col(rr.ComponentDescriptor(component[s.path], archetype="signals"), lists))
        times = _Ns(grid)

        def send(rec: rr.RecordingStream) -> None:
            if rest:
                data.send_rest(rec)
            rec.send_columns("signals", indexes=[times], columns=columns, strict=True)

        return send

    layout_d, floor_d = _relayout(fresh(), d_view), "floor: (d)'s layout"
    forms.append(_Form(floor_d, layout_d))
    for dtype in (np.float64, np.float32):
        check = _check_components(data, component, dtype)
        label = f"(d) one chunk, {np.dtype(dtype).name}, ready"
        forms.append(_Form(label, layout_d, d_send(dtype), check, floor_d))
    scalars_only = d_send(np.float32, rest=False)
    forms.append(_Form("(d) scalars only, float32, ready", layout_d, scalars_only, check, floor_d))
    return forms


def _variants(key: str, what: str, floor: _Form, data: _Captured, groups: list[_Group]) -> list[_Form]:
    """A form with its columns built in the call, ready, and ready without the rest."""
    check, layout, floor = _check_groups(groups), floor.layout, floor.label
    return [_Form(f"{key} {what}, built", layout, _grouped(data, groups, False), check, floor),
            _Form(f"{key} {what}, ready", layout, _grouped(data, groups, True), check, floor),
            _Form(f"{key} scalars only, ready", layout, _grouped(data, groups, True, rest=False), check, floor)]


def _write(form: _Form, path: Path) -> None:
    """One whole recording of the form, as the recorder makes a run that stays in memory."""
    rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4(),
                             batcher_config=rr.ChunkBatcherConfig.NEVER())
    stored = rec.memory_recording()
    rec.send_recording_name("overtake / pid")
    form.layout.send_to(rec)
    if form.send is not None:
        form.send(rec)
    path.write_bytes(stored.drain_as_bytes())
    rec.disconnect()


def _chunk_counts(path: Path) -> tuple[int, int]:
    """(data chunks of the recording, chunks of its layout) in a file."""
    reader = RrdReader(path)
    (layout,) = reader.blueprints()
    data = sum(1 for c in reader.stream() if c.entity_path != "/__properties")
    return data, sum(1 for _ in reader.stream(store=layout).to_chunks())


def bound_runs(n: int) -> None:
    """Today's recorder, Rerun's floor and the cheapest forms of the same data, interleaved."""
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        result = testbench.run(controller="pid", scenario="overtake", out=folder / "today.rrd")
        data = _capture(folder / "today.rrd", result)
        forms = _forms(data, list(result.signals)[1:], list(result.blocks))
        files = {f.label: folder / f"form{i}.rrd" for i, f in enumerate(forms)}
        for form in forms:  # once, to check what the file holds
            _write(form, files[form.label])
            if form.check is not None:
                form.check(files[form.label])
        plain, recorded = "run without recording", "run with today's recorder"
        overwrite = "floor, overwriting last round's file"
        files[recorded] = folder / "recorded.rrd"
        files[overwrite] = folder / "overwritten.rrd"
        variants: dict[str, Callable[[], object]] = {
            plain: lambda: testbench.run(controller="pid", scenario="overtake", record=False),
            recorded: lambda: testbench.run(controller="pid", scenario="overtake", out=files[recorded])}
        variants.update({f.label: (lambda f=f: _write(f, files[f.label])) for f in forms})
        variants[overwrite] = lambda: _write(forms[0], files[overwrite])
        # Every file is new (the last one removed before the clock starts), as the default
        # `testbench run` and a sweep write them, but for the one variant that shows the cost
        # of rewriting a file in place (ext4 pushes a truncated-and-rewritten file out at close).
        fresh = {name: [path] for name, path in files.items() if name != overwrite}
        fresh[recorded].append(summary_path_for(files[recorded]))
        for fn in variants.values():  # warm-up
            fn(), fn()
        wall: dict[str, list[float]] = {name: [] for name in variants}
        cpu: dict[str, list[float]] = {name: [] for name in variants}
        for _ in range(n):
            for name, fn in variants.items():
                for path in fresh.get(name, ()):
                    path.unlink(missing_ok=True)
                c0, w0 = time.process_time(), time.perf_counter()
                fn()
                wall[name].append((time.perf_counter() - w0) * 1e3)
                cpu[name].append((time.process_time() - c0) * 1e3)
        sizes = {name: (path.stat().st_size, *_chunk_counts(path)) for name, path in files.items()}
    _print_bound(n, data, forms, sizes, cpu, wall, plain, recorded, overwrite)


def _print_bound(n: int, data: _Captured, forms: list[_Form], sizes: dict, cpu: dict, wall: dict,
                 plain: str, recorded: str, overwrite: str) -> None:
    own_floor = {f.label: f.floor for f in forms}
    floor = TODAY_FLOOR
    print(f"--bound: the 12 s PID overtake's recording, {n} rounds interleaved; {machine()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    print(f"  {len(data.scalars)} scalar series ({sum(len(s.ns) for s in data.scalars)} values), "
          f"{len(data.rest)} other entities; every form's file read back, equal to the run's values")
    print(f"  {'':<38} {'bytes':>7} {'chunks':>8}  {'CPU ms: median / p95 / max':>24}  "
          f"{'wall ms: median / p95 / max':>24}  over today's floor: CPU / wall")
    over: dict[str, float] = {}
    for name in cpu:
        size = chunks = extra = ""
        if name in sizes:
            size, chunks = f"{sizes[name][0]:d}", "{} + {}".format(*sizes[name][1:])
        if name == recorded:
            extra = f"adds {_paired(cpu[name], cpu[plain]):5.2f} / {_paired(wall[name], wall[plain]):5.2f}"
        elif name == overwrite:
            extra = f"{_paired(cpu[name], cpu[floor]):5.2f} / {_paired(wall[name], wall[floor]):5.2f}"
        elif name not in (plain, floor):
            over[name] = _paired(cpu[name], cpu[floor])
            extra = f"{over[name]:5.2f} / {_paired(wall[name], wall[floor]):5.2f}"
            if own_floor.get(name) not in (None, "", TODAY_FLOOR):
                extra += f"; own floor {_paired(cpu[name], cpu[own_floor[name]]):5.2f}"
        figures = f"{_triple(cpu[name]):>24}  {_triple(wall[name]):>24}"
        print(f"  {name:<38} {size:>7} {chunks:>8}  {figures}  {extra}")
    print("  chunks: the recording's + its layout's. 'over': minus today's floor (an empty recording, the"
          " same sink and layout), median of the pairs; 'own floor': minus the empty recording with the"
          " form's own layout; today's recorder 'adds' its run minus the run without recording.")
    # Rerun's cost per chunk and per byte: a least-squares fit over the ready forms, each
    # against the floor of its own layout (chunks and bytes beyond that floor).
    fit = [name for name in over if name.startswith("rest") or "ready" in name]
    base = {name: own_floor.get(name) or TODAY_FLOOR for name in fit}
    x = np.array([[1.0, sizes[m][1] - sizes[base[m]][1], (sizes[m][0] - sizes[base[m]][0]) / 1e5] for m in fit])
    y = np.array([_paired(cpu[m], cpu[base[m]]) for m in fit])
    (c0, per_chunk, per_100k), *_ = np.linalg.lstsq(x, y, rcond=None)
    print(f"  fit over the {len(fit)} ready forms: {per_chunk:.3f} ms a chunk + {per_100k:.3f} ms per 100 kB"
          f" + {c0:.2f} ms (CPU, against each form's own floor)")
    built, ready = cpu["(a) today's entities, built"], cpu["(a) today's entities, ready"]
    print(f"  today's recorder adds {_paired(cpu[recorded], cpu[plain]):.2f} ms: the floor "
          f"{np.median(cpu[TODAY_FLOOR]):.2f} + Rerun's data {_paired(ready, cpu[TODAY_FLOOR]):.2f} + building "
          f"the columns {_paired(built, ready):.2f} + what is left: the recorder's own work, the summary file")
    whole = {name: v for name, v in over.items() if name.startswith("(") and "scalars only" not in name}
    best = min(whole, key=whole.get)
    ratio = [r / p for r, p in zip(cpu[recorded], cpu[plain])]
    print(f"  goal 3 (at most floor + 2 ms, or 1.30 x the run): today's recorder adds "
          f"{_paired(cpu[recorded], cpu[plain]):.2f} ms CPU ({np.median(ratio):.2f} x); the cheapest whole "
          f"form, {best}, {whole[best]:.2f} ms over the floor: {'met' if whole[best] <= 2.0 else 'not met'}")


def _paired(values: list[float], baseline: list[float]) -> float:
    """The median of the pair-by-pair differences."""
    return float(np.median([v - b for v, b in zip(values, baseline)]))


def _triple(ms: list[float]) -> str:
    a = np.asarray(ms)
    return f"{np.median(a):6.2f} / {np.percentile(a, 95):6.2f} / {a.max():6.2f}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("-n", type=int, default=50, help="repeats (default 50)")
    parser.add_argument("--per-second", action="store_true", help="a chunk every simulated second")
    parser.add_argument("--real", action="store_true", help="the real 12 s PID run and the floor")
    parser.add_argument("--vs", type=Path, help="with --real: another checkout's recorder too")
    parser.add_argument("--sweep", action="store_true", help="per sweep point, with --keep-rrd")
    parser.add_argument("--bound", action="store_true",
                        help="the same data in Rerun's cheapest forms, beside the floor and today's recorder")
    args = parser.parse_args()
    if args.bound:
        return bound_runs(args.n)
    if args.sweep:
        return sweep_points(args.n)
    if args.real:
        return real_runs(args.n, args.vs)
    global _RECORDER_OPTIONS
    _RECORDER_OPTIONS = {"min_flush_wall": 0.0} if args.per_second else {}
    overtaking_trace(make_run().times)  # warm numpy

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        cold, _, cold_phases = _timed_run(folder / "cold.rrd")
        base, rec, base_cpu, rec_cpu, phases = [], [], [], [], []
        for i in range(args.n):
            wall, cpu, _ = _timed_run(None)
            base.append(wall * 1e3)
            base_cpu.append(cpu * 1e3)
            # Plain recorder for the totals; a second, wrapped one for the phase split.
            wall, cpu, _ = _timed_run(folder / f"run{i}.rrd", phases=False)
            rec.append(wall * 1e3)
            rec_cpu.append(cpu * 1e3)
            phases.append(_timed_run(folder / f"phases{i}.rrd")[2])
        size = (folder / "run0.rrd").stat().st_size

    base_ms = statistics.median(base)
    over = [r - base_ms for r in rec]
    mode = "a chunk every simulated second" if args.per_second else "default chunking"
    print(f"synthetic 12 s run, {args.n} repeats, {mode}, .rrd of {size / 1024:.0f} KiB")
    print(f"  without recording   {_stats(base)}")
    print(f"  with recording      {_stats(rec)}")
    print(f"  recording overhead  {_stats(over)}")
    cpu_over = np.median(rec_cpu) - np.median(base_cpu)
    print(f"  recording CPU time (all threads; steadier on a busy machine): median {cpu_over:.2f} ms")
    med = float(np.median(over))
    print(f"  ratio recorded / unrecorded synthetic run: {np.median(rec) / base_ms:.2f}")
    print(f"  ratio against a {REAL_RUN_MS:.0f} ms real run: {(REAL_RUN_MS + med) / REAL_RUN_MS:.2f}"
          f" (budget 1.30)")
    print("  phases (a separate, instrumented run each):")
    for name in ("start", "run", "finish"):
        vals = [getattr(p, f"{name}_s") * 1e3 for p in phases]
        print(f"    {name:<7} {_stats(vals)}")
    print(f"  first run in the process (one-time init): {(cold * 1e3) - base_ms:.1f} ms overhead "
          f"(start {cold_phases.start_s * 1e3:.1f}, run {cold_phases.run_s * 1e3:.1f}, "
          f"finish {cold_phases.finish_s * 1e3:.1f})")


if __name__ == "__main__":
    main()
