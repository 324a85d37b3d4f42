"""``RerunRecorder``: the observer that writes a run to a Rerun recording (.rrd).

Everything time-varying goes out in columns (``send_columns``) on the ``sim_time`` duration
timeline, in chunks of about one simulated second, controller calls with the chunk they
fall into. ``finish`` sends the rest and closes the file, also after a failure. Entities
(the viewer shows them with a leading ``/``): ``signals/<name>`` (a row per tick);
``controllers/<block>/<key>`` (its scalars and ``wall_time`` in s at each call) and
``.../status`` (TextLog, WARN unless "ok"); ``map/road`` (static, lengthened as cars go);
``map/ego``, ``map/lead`` (outlines every ``map_step``); ``map/<block>/prediction`` and
``keep_out`` (each call's, cleared by a call without); ``map/trajectory/ego``, ``lead``
(static: the paths driven); ``map_relative`` (a frame at the ego car's x, for the follow
view); ``run/status``, ``run/log`` (how the run ended); ``requirements/<name>`` (robustness
over time) and ``requirements/log`` (a row per verdict, ERROR at its violation).
"""

from __future__ import annotations

import logging
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr

from testbench.core.blocks import DiscreteBlock, Diagnostics
from testbench.core.observers import RunInfo
from testbench.recording import columns as col
from testbench.recording import scene
from testbench.recording.blueprint import send_blueprint

APP_ID = "testbench"
VIEWER_PORT = 9876
# The arrays of Diagnostics that are drawn on the map; others are not recorded.
PREDICTION, KEEP_OUT = "prediction", "keep_out"
# Which columns of those arrays are the (x, y) points: prediction rows are t, x, y, theta.
_SHAPE_COLUMNS = {PREDICTION: slice(1, 3), KEEP_OUT: slice(0, 2)}
# Seconds to wait for a live viewer to take the last data before closing anyway.
LIVE_FLUSH_TIMEOUT = 10.0

_log = logging.getLogger(__name__)

_STYLES: dict[str, tuple[tuple[int, ...], float]] = {  # (colour, line half-width in m)
    "edges": ((200, 200, 200), 0.08),
    "lanes": ((200, 200, 200), 0.06),
    "ego": ((60, 140, 255), 0.08),
    "lead": ((255, 90, 60), 0.08),
    "ego_path": ((60, 140, 255, 110), 0.04),
    "lead_path": ((255, 90, 60, 110), 0.04),
    PREDICTION: ((80, 220, 120), 0.06),
    KEEP_OUT: ((255, 170, 0), 0.06),
}


@dataclass
class _Series:
    """Buffered (tick, value) pairs of one entity, sent and cleared at each flush."""

    ticks: list[int] = field(default_factory=list)
    values: list = field(default_factory=list)

    def add(self, tick: int, value: object) -> None:
        self.ticks.append(tick)
        self.values.append(value)

    def take(self) -> tuple[np.ndarray, list]:
        ticks, values = np.asarray(self.ticks, dtype=np.intp), self.values
        self.ticks, self.values = [], []
        return ticks, values


@dataclass
class _BlockCalls:
    """What one block reported since the last flush: a call appends its tick, wall time,
    status and scalars (~1 us), sorted into series at the flush. A scalar named
    ``wall_time`` is shadowed by the measured one."""

    path: str
    ticks: list[int] = field(default_factory=list)
    walls: list[float] = field(default_factory=list)
    statuses: list[str | None] = field(default_factory=list)
    reports: list[dict[str, float] | None] = field(default_factory=list)
    shapes: dict[str, _Series] = field(default_factory=dict)

    def add(self, tick: int, wall_time: float, diagnostics: Diagnostics | None) -> None:
        self.ticks.append(tick)
        self.walls.append(wall_time)
        if diagnostics is None:
            self.statuses.append(None)
            self.reports.append(None)
            return
        self.statuses.append(diagnostics.status)
        self.reports.append(dict(diagnostics.scalars))
        arrays = diagnostics.arrays
        if arrays or self.shapes:
            self._add_shapes(tick, arrays)

    def _add_shapes(self, tick: int, arrays: dict[str, np.ndarray]) -> None:
        for key, cols in _SHAPE_COLUMNS.items():
            arr = arrays.get(key)
            series = self.shapes.get(key)
            if arr is not None:
                arr = np.asarray(arr)
                if arr.ndim != 2 or arr.shape[1] < cols.stop:
                    _log.warning("%s: ignoring array of shape %s (rows need >= %d columns)", key, arr.shape, cols.stop)
                    arr = None
            if arr is None:
                # Once a block has drawn a shape, a call without one clears it.
                if series is not None:
                    series.add(tick, _NO_POINTS)
                continue
            if series is None:
                series = self.shapes[key] = _Series()
            # Copy the (x, y) columns now: a controller may reuse its arrays at the next call.
            series.add(tick, np.array(arr[:, cols], dtype=np.float64))

    def take(self) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], tuple[np.ndarray, list[str]]]:
        """The calls since the last take: {key: (ticks, values)} of the scalars
        (``wall_time`` first, then in the order the keys first came), and (ticks, statuses)
        of the calls that had diagnostics."""
        ticks = np.asarray(self.ticks, dtype=np.intp)
        series = {"wall_time": (ticks, np.asarray(self.walls, dtype=np.float64))}
        reports, statuses = self.reports, self.statuses
        keys = dict.fromkeys(k for r in reports if r is not None for k in r)
        keys.pop("wall_time", None)
        for key in keys:
            values = [r.get(key) if r is not None else None for r in reports]
            have = np.fromiter((v is not None for v in values), dtype=bool, count=len(values))
            if have.all():
                series[key] = (ticks, np.asarray(values, dtype=np.float64))
            else:
                series[key] = (ticks[have], np.asarray([v for v in values if v is not None], dtype=np.float64))
        reported = np.fromiter((s is not None for s in statuses), dtype=bool, count=len(statuses))
        status = (ticks[reported], [s for s in statuses if s is not None])
        self.ticks, self.walls, self.statuses, self.reports = [], [], [], []
        return series, status


_NO_POINTS = np.zeros((0, 2))


def _shape_rows(key: str, shapes: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """All calls' (x, y) points of one shape: (points (n, 2), points per call).

    Keep-out polygons are closed. Vectorised over the calls: a run has hundreds of them.
    """
    lengths = np.fromiter((len(s) for s in shapes), dtype=np.int64, count=len(shapes))
    points = np.concatenate(shapes)
    if key == KEEP_OUT and len(points):
        ends = np.cumsum(lengths)
        starts = ends - lengths
        open_ = np.zeros(len(lengths), dtype=bool)
        drawn = lengths > 1
        open_[drawn] = np.any(points[starts[drawn]] != points[ends[drawn] - 1], axis=1)
        if open_.any():
            points = np.insert(points, ends[open_], points[starts[open_]], axis=0)
            lengths = lengths + open_
    return points, lengths.astype(np.int32)


class RerunRecorder:
    """Records every signal, controller call and a map of a run to a Rerun recording.

    ``path`` is the .rrd file to write (parent folders are created); ``live`` also streams to
    a Rerun viewer, spawned on port 9876 unless one already listens there, or the one at
    ``viewer_url`` (``rerun+http://host:port/proxy``).

    Rows go out every ``flush_interval`` simulated seconds, but at most every
    ``min_flush_wall`` s of wall-clock time (0: always): rerun costs ~0.1 ms a chunk, so a
    run much faster than real time goes out as one chunk per entity at ``finish``, a run slow
    enough to watch or to crash on about every simulated second. The default is 0.1 s live
    and 1 s for a file alone, which until its first chunk is held in memory: a run that ends
    within a second (every sweep point) is written in one go, without a file sink's thread.
    The car outlines and the follow frame are drawn every ``map_step`` s (0.05 s: smooth to
    scrub, a quarter of the rows) and at the last row; ``map_step=0`` draws every tick. One
    recorder records one run at a time; ``start`` again after ``finish`` records the next.
    """

    def __init__(
        self,
        path: Path | str | None,
        live: bool = False,
        *,
        viewer_url: str | None = None,
        flush_interval: float = 1.0,
        min_flush_wall: float | None = None,
        map_step: float = 0.05,
        verdicts: Callable[[], Sequence[Any]] = tuple,
    ) -> None:
        if path is None and not live:
            raise ValueError("RerunRecorder needs a file path, live=True, or both")
        if flush_interval <= 0:
            raise ValueError(f"flush_interval must be > 0 s, got {flush_interval}")
        self.path = Path(path) if path is not None else None
        self.live = live
        self.viewer_url = viewer_url
        self.flush_interval = flush_interval
        self.min_flush_wall = (0.1 if live else 1.0) if min_flush_wall is None else min_flush_wall
        self.map_step = map_step
        self.verdicts = verdicts
        """The requirements' verdicts to log when the run finishes (``Verdict``s: name,
        formula, t, rho, robustness, violated_at), asked for in ``finish``."""
        self._rec: rr.RecordingStream | None = None

    # --- Observer protocol -------------------------------------------------------------

    def start(self, info: RunInfo) -> None:
        """Open the stream and its sinks, send the layout and the static scene."""
        if self._rec is not None:
            raise RuntimeError("RerunRecorder.start called twice without finish")
        self._info = info
        self._geometry = info.geometry
        names = info.signal_names
        self._index = {n: i for i, n in enumerate(names)}
        self._signal_paths = [f"signals/{rr.escape_entity_path_part(n)}" for n in names]
        self._calls: dict[str, _BlockCalls] = {}
        self._road: tuple[float, float] | None = None
        self._flushed = 0
        self._rows_per_flush = max(1, round(self.flush_interval / info.base_step))
        self._map_stride = max(1, round(self.map_step / info.base_step))
        self._next_flush = self._rows_per_flush - 1
        self._last_flush_wall = time.perf_counter()

        # Every time-varying row goes out as a ready column chunk; the batcher would only
        # re-batch the few rr.log rows (recording name, properties) on its own thread.
        rec = rr.RecordingStream(APP_ID, recording_id=uuid.uuid4(),
                                 batcher_config=rr.ChunkBatcherConfig.NEVER())
        self._memory: rr.MemoryRecording | None = None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        if self.live:
            files = [] if self.path is None else [rr.FileSink(self.path)]
            rec.set_sinks(*files, self._viewer_sink(rec))
        else:
            self._memory = rec.memory_recording()
        self._rec = rec
        rec.send_recording_name(f"{info.scenario} / {info.controller}")
        block_names = [rr.escape_entity_path_part(b.name) for b in info.blocks]
        send_blueprint(rec, names, block_names, info.geometry)
        self._log_static_scene()

    def steps_complete(self, first: int, last: int) -> None:
        """Rows first..last are final (the compiled tick loop): as ``step_complete(last)``.
        Without it a recorded run would keep to the Python loop, ~3x the run's CPU."""
        self.step_complete(last)

    def step_complete(self, tick: int) -> None:
        """Send the rows gathered so far once ``flush_interval`` of them are final."""
        if tick >= self._next_flush:
            if time.perf_counter() - self._last_flush_wall >= self.min_flush_wall:
                self._to_file()
                self._flush(tick + 1)
            else:
                self._next_flush = tick + self._rows_per_flush

    def block_stepped(self, tick: int, block: DiscreteBlock, wall_time: float) -> None:
        """Buffer what the block reported; it is sent with the next chunk."""
        calls = self._calls.get(block.name)
        if calls is None:
            calls = self._calls[block.name] = _BlockCalls(rr.escape_entity_path_part(block.name))
        calls.add(tick, wall_time, block.diagnostics)

    def finish(self, last_tick: int, failure: str | None) -> None:
        """Send the remaining rows and the outcome, then close the file (also after errors)."""
        rec = self._rec
        if rec is None:
            return
        try:
            self._flush(last_tick + 1, final=True)
            self._log_trajectories(last_tick + 1)
            self._log_outcome(last_tick, failure)
            self._log_verdicts()
        finally:
            self._rec = None
            self._close(rec)

    # --- sinks ---------------------------------------------------------------------------

    def _viewer_sink(self, rec: rr.RecordingStream) -> rr.GrpcSink:
        """A sink to the live viewer; spawns one (or reuses one already on the port)."""
        if self.viewer_url is not None:
            return rr.GrpcSink(self.viewer_url)
        rr.spawn(port=VIEWER_PORT, connect=False, recording=rec)
        return rr.GrpcSink(f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy")

    def _to_file(self) -> None:
        """From memory to the file sink, which takes what memory holds: a run slow enough
        to send chunks while it runs gets them on disk as they come (a crash loses little)."""
        if self._memory is not None:
            self._rec.set_sinks(rr.FileSink(self.path))
            self._memory = None

    def _close(self, rec: rr.RecordingStream) -> None:
        """Flush every sink and close them; the file gets its footer here. A run that
        stayed in memory is written in one go: a file sink's encoder thread, its start and
        its join at close cost 3-4 ms a recording, a quarter of a short run."""
        memory, self._memory = self._memory, None
        try:
            if memory is not None:
                self.path.write_bytes(memory.drain_as_bytes())
            if self.live:
                try:
                    rec.flush(timeout_sec=LIVE_FLUSH_TIMEOUT)
                except RuntimeError as exc:  # rerun's "Flush timed out"; the file sink is flushed anyway
                    _log.warning("live viewer did not take all data within %.0f s: %s", LIVE_FLUSH_TIMEOUT, exc)
        finally:
            rec.disconnect()

    # --- sending ---------------------------------------------------------------------------

    def _send(self, path: str, times: col.TimeCol | None, *columns: col.Col) -> None:
        """One chunk: ``times`` None makes it static."""
        indexes = [] if times is None else [times]
        self._rec.send_columns(path, indexes=indexes, columns=columns, strict=True)

    def _flush(self, end: int, final: bool = False) -> None:
        """Send rows [flushed, end) of the trace and the buffered controller calls."""
        start = self._flushed
        if end > start:
            info = self._info
            times = col.TimeCol(info.times[start:end])
            signals = np.ascontiguousarray(info.trace[start:end].T)
            self._log_signals(times, signals)
            # The map every map_step (and the last row of the run), at the ticks' exact times.
            stride = self._map_stride
            ticks = np.arange(-(-start // stride) * stride, end, stride)
            if final and (len(ticks) == 0 or ticks[-1] != end - 1):
                ticks = np.append(ticks, end - 1)
            if len(ticks):
                self._log_cars(col.TimeCol(info.times[ticks]), signals[:, ticks - start])
            self._log_road(signals)
            self._flushed = end
        self._next_flush = max(end, start) + self._rows_per_flush - 1
        self._last_flush_wall = time.perf_counter()
        self._log_calls()

    def _signal(self, signals: np.ndarray, name: str) -> np.ndarray | None:
        i = self._index.get(name)
        return None if i is None else signals[i]

    def _log_signals(self, times: col.TimeCol, signals: np.ndarray) -> None:
        for path, values in zip(self._signal_paths, signals):
            self._send(path, times, col.scalars(values))

    def _log_outlines(self, path: str, times: col.TimeCol, outlines: np.ndarray, style: tuple) -> None:
        n = len(outlines)
        color, radius = style
        self._send(
            path,
            times,
            col.strips(outlines.reshape(-1, 2), np.full(n, outlines.shape[1], dtype=np.int32)),
            col.colors(color, n),
            col.radii(radius, n),
        )

    def _log_cars(self, times: col.TimeCol, signals: np.ndarray) -> None:
        n = signals.shape[1]
        x, y = self._signal(signals, "x"), self._signal(signals, "y")
        if x is not None and y is not None:
            ego = scene.car_outlines(x, y, self._signal(signals, "theta"), self._geometry)
            self._log_outlines("map/ego", times, ego, _STYLES["ego"])
            self._send("map_relative", times, col.translations(np.column_stack([x, np.zeros((n, 2))])))
        lead_x = self._signal(signals, "lead_x")
        if lead_x is not None:
            lead_y = self._signal(signals, "lead_y")
            if lead_y is None:
                lead_y = np.full(n, 0.5 * self._geometry.lane_width)
            lead = scene.car_outlines(lead_x, lead_y, None, self._geometry)
            self._log_outlines("map/lead", times, lead, _STYLES["lead"])

    def _log_strips(
        self, path: str, times: col.TimeCol | None, points: np.ndarray, lengths: np.ndarray, style: tuple
    ) -> None:
        """Rows of one strip each (static if ``times`` is None); an empty strip clears the row."""
        color, radius = style
        n = len(lengths)
        self._send(path, times, col.strips(points, lengths), col.colors(color, n), col.radii(radius, n))

    def _log_road(self, signals: np.ndarray) -> None:
        """Draw (or lengthen) the road so that it covers every car position seen so far."""
        xs = [v for v in (self._signal(signals, "x"), self._signal(signals, "lead_x")) if v is not None]
        if not xs:
            return
        xs_all = np.concatenate(xs)
        xs_all = xs_all[np.isfinite(xs_all)]
        if xs_all.size == 0:
            return
        lo, hi = scene.road_span(float(xs_all.min()), float(xs_all.max()))
        if self._road is not None:
            if lo >= self._road[0] and hi <= self._road[1]:
                return
            lo, hi = min(lo, self._road[0]), max(hi, self._road[1])
        self._road = (lo, hi)
        edges, edge_lengths = scene.road_edges(self._geometry, lo, hi)
        dashes, dash_lengths = scene.lane_dashes(self._geometry, lo, hi)
        lengths = np.concatenate([edge_lengths, dash_lengths])
        (edge_color, edge_radius), (_, lane_radius) = _STYLES["edges"], _STYLES["lanes"]
        widths = np.r_[np.full(len(edge_lengths), edge_radius), np.full(len(dash_lengths), lane_radius)]
        self._send(
            "map/road",
            None,
            col.strips(np.concatenate([edges, dashes]), lengths, [len(lengths)]),
            col.colors(edge_color, 1),
            col.radii_row(widths),
        )

    def _log_calls(self) -> None:
        times_of = self._info.times
        for calls in self._calls.values():
            if not calls.ticks and not any(s.ticks for s in calls.shapes.values()):
                continue
            # Scalars of one block are mostly reported at the same calls: share their times.
            time_cols: dict[bytes, col.TimeCol] = {}

            def times_for(ticks: np.ndarray) -> col.TimeCol:
                key = ticks.tobytes()
                if key not in time_cols:
                    time_cols[key] = col.TimeCol(times_of[ticks])
                return time_cols[key]

            series, (status_ticks, texts) = calls.take()
            for key, (ticks, values) in series.items():
                if len(ticks):
                    path = f"controllers/{calls.path}/{rr.escape_entity_path_part(key)}"
                    self._send(path, times_for(ticks), col.scalars(values))
            if texts:
                levels = ["INFO" if s == "ok" else "WARN" for s in texts]
                self._send(
                    f"controllers/{calls.path}/status",
                    times_for(status_ticks),
                    col.texts(col.TEXT, texts),
                    col.texts(col.LEVEL, levels),
                )
            for key, shape_series in calls.shapes.items():
                if shape_series.ticks:
                    ticks, shapes = shape_series.take()
                    points, lengths = _shape_rows(key, shapes)
                    self._log_strips(f"map/{calls.path}/{key}", times_for(ticks), points, lengths, _STYLES[key])

    # --- static and final entities ----------------------------------------------------------

    def _log_static_scene(self) -> None:
        """The y flip of the map: the 2-D view draws y downwards, the left lane belongs on top."""
        self._send("map", None, col.scales(np.array([[1.0, -1.0, 1.0]])))

    def _log_trajectories(self, rows: int) -> None:
        """The driven paths (every map step and the last row), static: the overview shows
        the whole manoeuvre at a glance."""
        if rows < 2:
            return
        ticks = np.arange(0, rows, self._map_stride)
        if ticks[-1] != rows - 1:
            ticks = np.append(ticks, rows - 1)
        trace = self._info.trace[ticks]
        for who, xs, ys in (("ego", "x", "y"), ("lead", "lead_x", "lead_y")):
            ix, iy = self._index.get(xs), self._index.get(ys)
            if ix is not None and iy is not None:
                style = _STYLES[f"{who}_path"]
                self._log_strips(f"map/trajectory/{who}", None, trace[:, [ix, iy]], np.array([len(ticks)]), style)

    def _log_outcome(self, last_tick: int, failure: str | None) -> None:
        """How the run ended: a static summary and a log line at the last valid time."""
        info = self._info
        t_last = float(info.times[last_tick]) if last_tick >= 0 else 0.0
        if failure is None:
            summary = f"completed: {last_tick + 1} ticks, t = 0 .. {t_last:.3f} s"
            level = "INFO"
        else:
            summary = f"failed at t = {t_last:.3f} s (tick {last_tick}): {failure}"
            level = "ERROR"
        doc = f"# {info.scenario} / {info.controller}\n\n**{summary}**\n"
        self._send("run/status", None, col.texts(col.DOC_TEXT, [doc]), col.texts(col.DOC_MEDIA, ["text/markdown"]))
        self._send(
            "run/log",
            col.TimeCol(np.array([t_last])),
            col.texts(col.TEXT, [summary]),
            col.texts(col.LEVEL, [level]),
        )

    def _log_verdicts(self) -> None:
        """Each requirement's robustness over time, and its verdict on the run log (one
        chunk for all verdicts: a chunk costs rerun ~0.1 ms whatever its size)."""
        texts, levels, whens = [], [], []
        for v in self.verdicts():
            path = f"requirements/{rr.escape_entity_path_part(v.name)}"
            if len(v.t):
                self._send(path, col.TimeCol(np.asarray(v.t, dtype=float)), col.scalars(v.rho))
            verdict = "holds" if v.violated_at is None else f"violated at t = {v.violated_at:.4g} s"
            texts.append(f"{v.name} {verdict}: {v.formula} (robustness {v.robustness:.4g})")
            when, level = (0.0, "INFO") if v.violated_at is None else (v.violated_at, "ERROR")
            whens.append(when)
            levels.append(level)
        if texts:
            self._send("requirements/log", col.TimeCol(np.array(whens)),
                       col.texts(col.TEXT, texts), col.texts(col.LEVEL, levels))
