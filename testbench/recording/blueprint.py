"""The default viewer layout saved into every recording.

Two maps: the whole road (an overview: hundreds of metres long, 10 m wide, so the cars are
small) and a window that follows the ego car (the same entities seen from ``map_relative``,
whose transform moves with the ego car every tick), then the time series a reviewer of the
overtaking study looks at first.
"""

from __future__ import annotations

from collections.abc import Sequence

import rerun.blueprint as rrb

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
