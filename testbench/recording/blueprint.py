"""The default viewer layout saved into every recording.

The road first, as a window that follows the ego car (the ``map`` entities seen from
``map_relative``, whose transform moves with the ego car: 120 m of road around it, so the
cars, the prediction and the keep-out region are large enough to read), with the whole
road (hundreds of metres long and 10 m wide, an overview of the driven paths) in a tab
behind it. Then the time series a reviewer of the overtaking study looks at first: lateral
position, steering, heading; the controllers' times; their diagnostics, one panel per
scale (a cost of ~5e6 beside iteration counts and a slack in metres would flatten all but
the cost); the other signals; and the controller status / run log.
"""

from __future__ import annotations

import logging
import tempfile
from collections.abc import Sequence
from pathlib import Path

import rerun as rr
import rerun.blueprint as rrb
import rerun_bindings
from rerun.blueprint.api import create_in_memory_blueprint
from rerun.chunk import Chunk, RrdReader

from testbench.core.observers import Geometry

# The follow view's window around the ego car (m): more road ahead than behind.
FOLLOW_BEHIND = 40.0
FOLLOW_AHEAD = 80.0
FOLLOW_MARGIN = 4.0

LATERAL = ("y", "y_ref", "lead_y")
STEERING = ("delta",)
HEADING = ("theta",)

# Controller diagnostics by scale: (panel name, the scalar keys it shows). A key not listed
# goes to its block's own "diagnostics" panel, so one block's scales stay apart from another's.
TIMES = ("Controller time (s)", ("wall_time", "solve_time", "step_time", "build_time"))
DIAGNOSTIC_SCALES = (
    ("Cost", ("cost", "qp_fval")),
    ("Iterations, QP solves, fallbacks", ("iterations", "solver_iterations", "qp_solves", "fallbacks")),
    ("Max slack (m)", ("max_slack",)),
)


def _series(name: str, signals: Sequence[str], wanted: Sequence[str]) -> rrb.TimeSeriesView | None:
    paths = [f"/signals/{rr.escape_entity_path_part(s)}" for s in wanted if s in signals]
    if not paths:
        return None
    return rrb.TimeSeriesView(name=name, origin="/signals", contents=paths)


def _controller_views(blocks: Sequence[str]) -> tuple[rrb.View, list[rrb.View]]:
    """The time panel and the diagnostics tabs (one per scale, then one per block for the rest)."""

    def paths(keys: Sequence[str]) -> list[str]:
        return [f"/controllers/{b}/{k}" for b in blocks for k in keys]

    name, keys = TIMES
    timing = rrb.TimeSeriesView(name=name, origin="/controllers", contents=paths(keys))
    tabs = [rrb.TimeSeriesView(name=n, origin="/controllers", contents=paths(k)) for n, k in DIAGNOSTIC_SCALES]
    known = keys + tuple(k for _, ks in DIAGNOSTIC_SCALES for k in ks)
    for b in blocks:
        rest = [f"/controllers/{b}/**", *(f"- /controllers/{b}/{k}" for k in known)]
        tabs.append(rrb.TimeSeriesView(name=f"{b} diagnostics", origin="/controllers", contents=rest))
    return timing, tabs


def build_blueprint(
    signals: Sequence[str], blocks: Sequence[str], geometry: Geometry
) -> rrb.Blueprint:
    """The layout for a run with these signal names (as on the bus) and block names (already
    escaped as entity path parts)."""
    road_width = geometry.n_lanes * geometry.lane_width
    # The map is drawn with y flipped (the viewer's 2-D y axis points down), so the road
    # occupies y in [-road_width, 0] in the frames these views look from.
    follow = rrb.Spatial2DView(
        name="Road around ego (x relative to ego)",
        origin="/map_relative",
        contents="/map/**",
        visual_bounds=rrb.VisualBounds2D(
            x_range=[-FOLLOW_BEHIND, FOLLOW_AHEAD],
            y_range=[-road_width - FOLLOW_MARGIN, FOLLOW_MARGIN],
        ),
    )
    overview = rrb.Spatial2DView(name="Road (whole run)", origin="/", contents="/map/**")
    road = rrb.Tabs(follow, overview, active_tab=0)

    series = [
        v
        for v in (
            _series("Lateral position y (m)", signals, LATERAL),
            _series("Steering angle delta (rad)", signals, STEERING),
            _series("Heading theta (rad)", signals, HEADING),
        )
        if v is not None
    ]
    shown = set(LATERAL + STEERING + HEADING)
    rest = [f"/signals/{rr.escape_entity_path_part(s)}" for s in signals if s not in shown]
    controllers: list[rrb.View | rrb.Container] = []
    tabs: list[rrb.View] = []
    if blocks:
        timing, tabs = _controller_views(blocks)
        controllers.append(timing)
    if rest:
        tabs.append(rrb.TimeSeriesView(name="Other signals", origin="/signals", contents=rest))
    # Robustness over time of each requirement (none logged: the tab stays empty).
    tabs.append(rrb.TimeSeriesView(name="Requirements (robustness)", origin="/requirements",
                                   contents=["$origin/**", "- /requirements/log"]))
    if tabs:
        controllers.append(rrb.Tabs(*tabs))
    controllers.append(
        rrb.TextLogView(name="Controller status, run log", origin="/", contents=["/controllers/**", "/run/**", "/requirements/log"])
    )
    lower = rrb.Horizontal(rrb.Vertical(*series), rrb.Vertical(*controllers)) if series else rrb.Vertical(*controllers)
    # Panels collapsed: the views get the screen; the simplified time panel still scrubs.
    return rrb.Blueprint(rrb.Vertical(road, lower, row_shares=[2, 5]), collapse_panels=True)


# --- sending it cheaply ---------------------------------------------------------------------
#
# ``RecordingStream.send_blueprint`` logs the layout row by row through rerun's Python
# archetype layer into a new blueprint store every time: ~3.5 ms warm, a third of the
# recording budget (~15 ms the first time in a process, while rerun warms up). The layout only
# depends on the signal and block names and the road, so when a process records a second
# run of the same configuration, the layout is built once more and read back as chunks with
# rerun's own reader; from then on each recording gets a new blueprint store with those
# chunks as its default, active blueprint in ~1.5 ms (most of it rerun's thread hand-over
# for the new store). The first run of a configuration uses the public call, which is the
# cheaper one for a process that records only once (the CLI). This leans on
# rerun internals (``create_in_memory_blueprint``, ``rerun_bindings.new_blueprint`` /
# ``send_blueprint``) of the exactly pinned rerun-sdk; if they change, every run falls back
# to the public call.

_log = logging.getLogger(__name__)
_MAX_LAYOUTS = 8


class _Layout:
    """One configuration's blueprint chunks, ready to be sent to any number of recordings."""

    def __init__(self, application_id: str, blueprint: rrb.Blueprint) -> None:
        self.application_id = application_id
        memory = create_in_memory_blueprint(application_id=application_id, blueprint=blueprint)
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "layout.rbl"
            path.write_bytes(memory.storage.drain_as_bytes())
            reader = RrdReader(path)
            (store,) = reader.blueprints()
            self.chunks: tuple[Chunk, ...] = tuple(reader.stream(store=store).to_chunks())

    def send_to(self, rec: rr.RecordingStream) -> None:
        # A new blueprint store per recording: its first message is the store's info, which
        # readers of files without a footer (and viewers) need to know the store exists.
        stream = rr.RecordingStream._from_native(
            rerun_bindings.new_blueprint(
                application_id=self.application_id, make_default=False, make_thread_default=False, default_enabled=True
            )
        )
        memory = stream.memory_recording()
        stream.send_chunks(self.chunks)
        # Takes (flushes, then drains) what the blueprint stream holds: its info and these chunks.
        rerun_bindings.send_blueprint(memory.storage, True, True, recording=rec.to_native())


# Per configuration: _SENT_ONCE after a first, public send; then a reusable _Layout, or
# _UNAVAILABLE if building one failed (the public way is then used for good).
_SENT_ONCE = object()
_UNAVAILABLE = object()
_layouts: dict[tuple, object] = {}


def send_blueprint(
    rec: rr.RecordingStream, signals: Sequence[str], blocks: Sequence[str], geometry: Geometry
) -> None:
    """Send the layout for these names to ``rec`` as its default and active blueprint."""
    key = (rec.get_application_id(), tuple(signals), tuple(blocks), geometry)
    state = _layouts.get(key)
    if state is _SENT_ONCE:
        try:
            state = _Layout(key[0], build_blueprint(signals, blocks, geometry))
        except (AttributeError, TypeError, ValueError, RuntimeError, OSError) as exc:
            _log.debug("reusable blueprint unavailable (%s); sending it the public way", exc)
            state = _UNAVAILABLE
        _layouts[key] = state
    if isinstance(state, _Layout):
        try:
            state.send_to(rec)
            return
        except (AttributeError, TypeError, ValueError, RuntimeError) as exc:
            _log.debug("reusable blueprint failed (%s); sending it the public way", exc)
            _layouts[key] = _UNAVAILABLE
    if state is None:
        while len(_layouts) >= _MAX_LAYOUTS:
            del _layouts[next(iter(_layouts))]
        _layouts[key] = _SENT_ONCE
    rec.send_blueprint(build_blueprint(signals, blocks, geometry), make_active=True, make_default=True)
