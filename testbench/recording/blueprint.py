"""The default viewer layout saved into every recording.

Two maps: the whole road (an overview: hundreds of metres long, 10 m wide, so the cars are
small) and a window that follows the ego car (the same entities seen from ``map_relative``,
whose transform moves with the ego car every tick), then the time series a reviewer of the
overtaking study looks at first.
"""

from __future__ import annotations

import functools
import logging
import tempfile
from collections.abc import Sequence
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb
import rerun_bindings
from rerun.blueprint.api import create_in_memory_blueprint
from rerun.chunk import Chunk, RrdReader

from testbench.observers import Geometry

# The follow view's window around the ego car (m): more road ahead than behind.
FOLLOW_BEHIND = 40.0
FOLLOW_AHEAD = 80.0
FOLLOW_MARGIN = 4.0

LATERAL = ("y", "y_ref", "lead_y")
STEERING = ("delta",)
HEADING = ("theta",)


def _series(name: str, signals: Sequence[str], wanted: Sequence[str]) -> rrb.TimeSeriesView | None:
    paths = [f"/signals/{s}" for s in wanted if s in signals]
    if not paths:
        return None
    return rrb.TimeSeriesView(name=name, origin="/signals", contents=paths)


def build_blueprint(
    signals: Sequence[str], blocks: Sequence[str], geometry: Geometry
) -> rrb.Blueprint:
    """The layout for a run with these signal and block names."""
    road_width = geometry.n_lanes * geometry.lane_width
    # The map is drawn with y flipped (the viewer's 2-D y axis points down), so the road
    # occupies y in [-road_width, 0] in the frames these views look from.
    overview = rrb.Spatial2DView(name="Road (whole run)", origin="/", contents="/map/**")
    follow = rrb.Spatial2DView(
        name="Road around ego (x relative to ego)",
        origin="/map_relative",
        contents="/map/**",
        visual_bounds=rrb.VisualBounds2D(
            x_range=[-FOLLOW_BEHIND, FOLLOW_AHEAD],
            y_range=[-road_width - FOLLOW_MARGIN, FOLLOW_MARGIN],
        ),
    )

    series = [
        v
        for v in (
            _series("Lateral position y (m)", signals, LATERAL),
            _series("Steering angle delta (rad)", signals, STEERING),
            _series("Heading theta (rad)", signals, HEADING),
        )
        if v is not None
    ]
    controllers: list[rrb.View] = []
    if blocks:
        timing = [f"/controllers/{b}/wall_time" for b in blocks]
        controllers.append(rrb.TimeSeriesView(name="Controller wall time (s)", origin="/controllers", contents=timing))
        controllers.append(
            rrb.TimeSeriesView(
                name="Controller diagnostics",
                origin="/controllers",
                contents=["$origin/**", *(f"- {p}" for p in timing)],
            )
        )
    controllers.append(
        rrb.TextLogView(name="Controller status, run log", origin="/", contents=["/controllers/**", "/run/**"])
    )
    lower = rrb.Horizontal(rrb.Vertical(*series), rrb.Vertical(*controllers)) if series else rrb.Vertical(*controllers)
    return rrb.Blueprint(rrb.Vertical(overview, follow, lower, row_shares=[1, 2, 5]))


# --- sending it cheaply ---------------------------------------------------------------------
#
# ``RecordingStream.send_blueprint`` logs the layout row by row through rerun's Python
# archetype layer into a new blueprint store every time: ~3.5 ms, a third of the recording
# budget. The layout only depends on the signal and block names and the road, so per
# process and configuration it is built once, read back as chunks with rerun's own reader,
# and kept with one blueprint stream (a new one costs ~1.3 ms of thread hand-over); each
# recording then gets those chunks as its default, active blueprint (~0.5 ms). Recordings of
# one configuration made by one process so share their blueprint store id, which is what a
# layout is: the same for all of them. This leans on rerun internals
# (``create_in_memory_blueprint``, ``rerun_bindings.new_blueprint``/``send_blueprint``) of the
# exactly pinned rerun-sdk; if they change, the public ``send_blueprint`` is used instead.

_log = logging.getLogger(__name__)


class _Layout:
    """One configuration's blueprint chunks and the blueprint stream that carries them."""

    def __init__(self, application_id: str, blueprint: rrb.Blueprint) -> None:
        memory = create_in_memory_blueprint(application_id=application_id, blueprint=blueprint)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "layout.rbl"
            path.write_bytes(memory.storage.drain_as_bytes())
            reader = RrdReader(path)
            (store,) = reader.blueprints()
            self.chunks: tuple[Chunk, ...] = tuple(reader.stream(store=store).to_chunks())
        self.stream = rr.RecordingStream._from_native(
            rerun_bindings.new_blueprint(
                application_id=application_id, make_default=False, make_thread_default=False, default_enabled=True
            )
        )
        self.memory = self.stream.memory_recording()

    def send_to(self, rec: rr.RecordingStream) -> None:
        self.stream.send_chunks(self.chunks)
        # Takes (flushes, then drains) what the blueprint stream holds: exactly these chunks.
        rerun_bindings.send_blueprint(self.memory.storage, True, True, recording=rec.to_native())


@functools.lru_cache(maxsize=8)
def _layout(application_id: str, signals: tuple[str, ...], blocks: tuple[str, ...], geometry: Geometry) -> _Layout:
    return _Layout(application_id, build_blueprint(signals, blocks, geometry))


def send_blueprint(
    rec: rr.RecordingStream, signals: Sequence[str], blocks: Sequence[str], geometry: Geometry
) -> None:
    """Send the layout for these names to ``rec`` as its default and active blueprint."""
    application_id = rec.get_application_id()
    try:
        _layout(application_id, tuple(signals), tuple(blocks), geometry).send_to(rec)
    except (AttributeError, TypeError, ValueError, RuntimeError) as exc:
        _log.debug("cached blueprint unavailable (%s); sending it the slow way", exc)
        rec.send_blueprint(build_blueprint(signals, blocks, geometry), make_active=True, make_default=True)
