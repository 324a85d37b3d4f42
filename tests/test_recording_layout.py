"""The default layout as the viewer gets it: read back from the blueprint store of real
recordings (the views, their origins and contents), against the data in the same file."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

import testbench
from testbench.recording import read_recording


MEASURED_TIMES = ("wall_time", "solve_time", "step_time", "build_time")
"""The scalars a block's call measures on the clock (seconds), not computes."""


@dataclass
class View:
    name: str
    kind: str                   # "2D", "TimeSeries", "TextLog"
    origin: str
    query: list[str]
    bounds: dict | None = None  # VisualBounds2D of a 2-D view


def read_layout(path: Path) -> tuple[dict[str, View], list[dict]]:
    """The views (by display name) and the containers of the file's blueprint."""
    reader = RrdReader(path)
    (store,) = reader.blueprints()
    parts: dict[str, dict[str, object]] = {}
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        for i, field in enumerate(batch.schema):
            component = (field.metadata or {}).get(b"rerun:component", b"").decode()
            if component:
                value = batch.column(i).to_pylist()[-1]
                parts.setdefault(chunk.entity_path, {})[component] = value
    views, containers = {}, []
    for entity, fields in parts.items():
        if entity.startswith("/view/") and "ViewBlueprint:display_name" in fields:
            extra = parts.get(f"{entity}/ViewContents", {})
            bounds = parts.get(f"{entity}/VisualBounds2D", {}).get("VisualBounds2D:range")
            (name,) = fields["ViewBlueprint:display_name"]
            (kind,) = fields["ViewBlueprint:class_identifier"]
            (origin,) = fields["ViewBlueprint:space_origin"]
            views[name] = View(name, kind, origin, list(extra.get("ViewContents:query", [])),
                               bounds[0] if bounds else None)
        elif entity.startswith("/container/"):
            containers.append({"id": entity.removeprefix("/"), **fields})
    return views, containers


def shown(view: View, entities: list[str]) -> list[str]:
    """The entities a view's query selects, by Rerun's rules: ``/**`` matches a subtree, the
    most specific matching rule wins, ``-`` excludes."""
    rules = []
    for rule in view.query:
        rule = rule.replace("$origin", view.origin).strip()
        include = not rule.startswith("-")
        path = rule.lstrip("+-").strip()
        subtree = path.endswith("/**")
        rules.append((path.removesuffix("/**"), subtree, include))

    def selected(entity: str) -> bool:
        best = None
        for path, subtree, include in rules:
            if entity == path or (subtree and entity.startswith(path.rstrip("/") + "/")):
                rank = (len(path), not subtree)
                if best is None or rank >= best[0]:
                    best = (rank, include)
        return best is not None and best[1]

    return [e for e in entities if selected(e)]


@pytest.fixture(scope="module")
def mpc_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("layout") / "mpc.rrd"
    result = testbench.run("kinematic-bicycle", "mpc-sloped", "overtake", out=path)
    assert result.ok
    return path


@pytest.fixture(scope="module")
def pid_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("layout") / "pid.rrd"
    result = testbench.run("kinematic-bicycle", "pid", "overtake", out=path)
    assert result.ok
    return path


def test_the_road_view_follows_the_ego_car_and_shows_the_cars_large(mpc_run):
    views, containers = read_layout(mpc_run)
    follow = next(v for v in views.values() if v.kind == "2D" and v.origin == "/map_relative")
    assert follow.query == ["/map/**"]
    x_lo, x_hi = follow.bounds["x_range"]
    y_lo, y_hi = follow.bounds["y_range"]
    # a window around the ego car (x relative to it), short enough that a 4.7 m car is large,
    # and the whole 10 m road across (drawn with y flipped: y in [-10, 0])
    assert x_lo < 0 < x_hi and x_hi - x_lo <= 150
    assert y_lo <= -10 and y_hi >= 0 and y_hi - y_lo <= 30
    # the frame it looks from moves with the ego car: its translation is the ego x, at every
    # map step of the run and at its last row
    t_x, x = read_recording(mpc_run)["signals/x"]
    reader = RrdReader(mpc_run)
    (recording,) = reader.recordings()
    times, shift = [], []
    for chunk in reader.stream(store=recording).to_chunks():
        if chunk.entity_path == "/map_relative":
            batch = chunk.to_record_batch()
            times += list(batch.column("sim_time").cast(pa.int64()).to_numpy() / 1e9)
            shift += [row[0] for row in batch.column("Transform3D:translation").to_pylist()]
    assert len(times) >= 12 / 0.05 and math.isclose(max(times), 12.0)
    np.testing.assert_allclose([s[0] for s in shift], np.interp(times, t_x, x), rtol=0, atol=1e-3)
    # it is shown first: the active tab of the road's tab container, the overview behind it
    ids = {name: _view_id(mpc_run, name) for name in views}
    road = next(c for c in containers if ids[follow.name] in c.get("ContainerBlueprint:contents", []))
    assert road["ContainerBlueprint:active_tab"] == [ids[follow.name]]
    overview = [n for n in views if ids[n] in road["ContainerBlueprint:contents"] and n != follow.name]
    assert [views[n].origin for n in overview] == ["/"]


def _view_id(path: Path, name: str) -> str:
    reader = RrdReader(path)
    (store,) = reader.blueprints()
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        for i, field in enumerate(batch.schema):
            if (field.metadata or {}).get(b"rerun:component", b"") == b"ViewBlueprint:display_name":
                if batch.column(i).to_pylist()[-1] == [name]:
                    return chunk.entity_path.removeprefix("/")
    raise KeyError(name)


@pytest.mark.parametrize("run", ["mpc_run", "pid_run"])
def test_every_controller_scalar_is_in_a_panel_of_one_scale(run, request):
    """No diagnostic is left out, and no panel puts a cost of ~5e6 beside an iteration count
    or a slack in metres (the larger would flatten the others to a line at zero). Measured
    times are left out of the scale check: they share a panel by their unit (seconds, as the
    next test asserts), and their size is the machine's (a call preempted on a loaded
    machine took 20 ms beside the PID's 18 us)."""
    path = request.getfixturevalue(run)
    views, _ = read_layout(path)
    data = read_recording(path)
    scalars = sorted(f"/{k}" for k in data if k.startswith("controllers/"))
    series = [v for v in views.values() if v.kind == "TimeSeries" and v.origin == "/controllers"]
    seen = set()
    for view in series:
        paths = shown(view, scalars)
        seen.update(paths)
        peaks = {p: np.nanmax(np.abs(data[p[1:]][1])) for p in paths
                 if p.rsplit("/", 1)[1] not in MEASURED_TIMES}
        sizes = [v for v in peaks.values() if v > 0 and np.isfinite(v)]
        if len(sizes) > 1:
            assert max(sizes) / min(sizes) < 1e3, (view.name, peaks)
    assert seen == set(scalars)


def test_the_mpc_cost_iterations_and_slack_are_apart(mpc_run):
    views, _ = read_layout(mpc_run)
    scalars = [f"/{k}" for k in read_recording(mpc_run) if k.startswith("controllers/")]
    where = {}
    for view in views.values():
        if view.kind == "TimeSeries":
            for p in shown(view, scalars):
                where.setdefault(p.rsplit("/", 1)[1], set()).add(view.name)
    cost, iterations, slack = where["cost"], where["iterations"], where["max_slack"]
    assert cost.isdisjoint(iterations) and cost.isdisjoint(slack) and iterations.isdisjoint(slack)
    assert where["wall_time"] == where["solve_time"]  # seconds beside seconds
