"""The fast summary gives the numbers of the straightforward one, bit for bit.

``summarize`` computes the cars' clearance exactly only at the rows that can hold the
minimum (``testbench.assembly.clearance.min_car_clearance``), the 32 corner-to-edge
distances in one broadcast call.
The oracle here is the formula as it was before, written out in the test: corners of every
row, one point-to-segment distance per corner and edge, the separating-axis test, the
minimum over all rows. It is compared with ``==`` on the golden traces (the 29 runs of
tests/test_golden.py, fed as the strided columns a run's trace gives) and on traces built to
break a pruning: ties, near-ties at large coordinates, overlaps, NaN rows, huge distances.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from testbench.assembly.clearance import min_car_clearance
from testbench.assembly.metrics import summarize
from testbench.assembly.runner import scene_geometry
from testbench.config.scenario import load_scenario
from testbench.core.observers import Geometry

GOLDEN = Path(__file__).resolve().parent / "golden"
sys.path.insert(0, str(GOLDEN))

from cases import CASES  # noqa: E402

L, W = 4.7, 1.8


# --- the oracle: the straightforward formulas -------------------------------------------

def _corners(x, y, heading, length, width):
    local = 0.5 * np.array([[length, width], [-length, width], [-length, -width], [length, -width]])
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    return np.stack([x[:, None] + c * local[:, 0] - s * local[:, 1],
                     y[:, None] + s * local[:, 0] + c * local[:, 1]], axis=-1)


@np.errstate(invalid="ignore", over="ignore")
def _point_segment(p, a, b):
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.sum(ab * ab, axis=-1), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def _overlapping(a, b):
    overlapping = np.ones(a.shape[0], dtype=bool)
    for poly in (a, b):
        for i in range(2):
            edge = poly[:, i + 1] - poly[:, i]
            axis = np.stack([-edge[:, 1], edge[:, 0]], axis=-1)
            pa, pb = np.einsum("nkd,nd->nk", a, axis), np.einsum("nkd,nd->nk", b, axis)
            overlapping &= ~((pa.max(1) < pb.min(1)) | (pb.max(1) < pa.min(1)))
    return overlapping


def oracle_clearance(x, y, theta, lead_x, lead_y, length=L, width=W) -> float:
    a = _corners(x, y, theta, length, width)
    b = _corners(lead_x, lead_y, np.zeros_like(x), length, width)
    dists = [_point_segment(p[:, j], q[:, k], q[:, (k + 1) % 4])
             for p, q in ((a, b), (b, a)) for k in range(4) for j in range(4)]
    return float(np.min(np.where(_overlapping(a, b), 0.0, np.min(np.stack(dists), axis=0))))


def oracle_lateral(t, x, y, theta) -> float:
    h1, h2 = np.diff(t)[:-1], np.diff(t)[1:]
    second = [2.0 * ((v[2:] - v[1:-1]) / h2 - (v[1:-1] - v[:-2]) / h1) / (h1 + h2)
              for v in (x, y)]
    return float(np.nanmax(np.abs(-second[0] * np.sin(theta[1:-1])
                                  + second[1] * np.cos(theta[1:-1]))))


def _same(got: float, expected: float) -> bool:
    return got == expected or (np.isnan(got) and np.isnan(expected))


def _bits(value: float | None) -> bytes | None:
    """The float's bytes: == takes -0.0 for 0.0, the JSON summary does not."""
    return None if value is None else np.float64(value).tobytes()


# --- the golden runs --------------------------------------------------------------------

@pytest.fixture(scope="module")
def golden() -> dict[str, dict[str, np.ndarray]]:
    """Each case's signals as the columns of one 2-D array, strided as a run's trace."""
    with np.load(GOLDEN / "traces.npz") as data:
        cases: dict[str, dict[str, np.ndarray]] = {}
        for key in data.files:
            case, what = key.split("|", 1)
            if what.startswith("signal/"):
                cases.setdefault(case, {})[what.removeprefix("signal/")] = data[key]
    signals = {}
    for case, columns in cases.items():
        table = np.stack(list(columns.values()), axis=1)
        signals[case] = {name: table[:, i] for i, name in enumerate(columns)}
    return signals


@pytest.mark.parametrize("name", list(CASES))
def test_golden_summary_equals_the_straightforward_formulas(name, golden):
    plant, _ctrl, scenario, sets = CASES[name]
    spec = load_scenario(scenario, sets, values={"plant.model": plant})
    geometry = scene_geometry(spec)
    signals = golden[name]
    wall = list(np.linspace(1e-4, 3e-3, 7))
    summary = summarize(signals, scenario=spec.name, controller="c", plant=plant,
                        passing_y=spec.reference.passing_y, lane_width=spec.road.lane_width,
                        geometry=geometry, wall_times=wall, overruns=0,
                        statuses=["ok", "fallback-x", "ok", "error"], fallbacks=1,
                        failure=None)
    t, x, y, theta = (signals[k] for k in ("time", "x", "y", "theta"))
    if "lead_x" in signals:
        expected = oracle_clearance(x, y, theta, signals["lead_x"], signals["lead_y"],
                                    geometry.car_length, geometry.car_width)
        assert _bits(summary.min_clearance) == _bits(expected)
        assert summary.collision is (expected <= 0.0)
    else:
        assert summary.min_clearance is None and summary.collision is None
    if "ay" in signals:
        expected = float(np.nanmax(np.abs(signals["ay"])))
    else:
        expected = oracle_lateral(t, x, y, theta)
    assert _bits(summary.max_lateral_acceleration) == _bits(expected)
    reached = np.flatnonzero(np.abs(y - spec.reference.passing_y)
                             <= 0.05 * spec.road.lane_width)
    assert summary.lane_change_time == (float(t[reached[0]]) if len(reached) else None)
    assert summary.overshoot == max(0.0, float(y.max()) - spec.reference.passing_y)
    assert summary.time_in_left_lane == float(
        np.sum(np.diff(t)[y[:-1] > spec.road.lane_width]))
    assert summary.max_abs_delta == float(np.abs(signals["delta"]).max())
    assert summary.max_abs_theta == float(np.abs(theta).max())
    assert summary.final_y == float(y[-1])
    assert summary.statuses == {"ok": 2, "fallback-x": 1, "error": 1}
    assert summary.failed_solves == 2
    ms = np.asarray(wall) * 1e3
    assert summary.controller_timing.calls == len(wall)
    assert summary.controller_timing.total_ms == float(ms.sum())


def test_a_runs_summary_is_the_formula_on_its_own_signals():
    """Through ``testbench.run``: the runner's signals (contiguous copies of the trace's
    columns) are the golden trace, and the summary's clearance is the oracle's on them."""
    import testbench

    result = testbench.run(None, "pid", "overtake", overrides=["requirements=[]"],
                           record=False)
    with np.load(GOLDEN / "traces.npz") as data:
        for name, values in result.signals.items():
            np.testing.assert_array_equal(values, data[f"overtake/pid/fmi3|signal/{name}"])
    s = result.signals
    assert _bits(result.summary.min_clearance) == _bits(
        oracle_clearance(s["x"], s["y"], s["theta"], s["lead_x"], s["lead_y"]))


# --- traces built to break a pruning ----------------------------------------------------

def test_side_by_side_far_down_the_road_ties_and_near_ties():
    """The box bound is exact for straight cars side by side; far down the road (x up to
    1e7 m) every row's clearance differs from 3.5 - 1.8 in its last bits only, so a bound
    without a rounding margin prunes the row that holds the computed minimum."""
    x = np.linspace(0.0, 1e7, 4001)
    lead_x = x + np.linspace(-1e-3, 1e-3, 4001)
    y, lead_y, theta = np.full_like(x, 5.25), np.full_like(x, 1.75), np.zeros_like(x)
    assert min_car_clearance(x, y, theta, lead_x, lead_y, L, W) == oracle_clearance(
        x, y, theta, lead_x, lead_y)


def test_near_ties_of_straight_and_slightly_turned_cars():
    """Thousands of rows whose clearances lie within 1e-7 m of 1.7 m, half of them turned a
    little (their box bound is loose), half straight (tight): a bound that overestimates
    by 1e-7 m prunes the row of the minimum."""
    for seed in range(8):
        rng = np.random.default_rng(seed)
        n = 2000
        theta = np.where(rng.random(n) < 0.5, 0.0, rng.uniform(-0.02, 0.02, n))
        x, lead_x, lead_y = rng.uniform(-8, 8, n), np.zeros(n), np.full(n, 1.75)
        reach = 0.5 * L * np.abs(np.sin(theta)) + 0.5 * W * np.cos(theta)
        y = 1.75 + 3.5 + reach - 0.5 * W + rng.uniform(-5e-8, 5e-8, n)
        assert min_car_clearance(x, y, theta, lead_x, lead_y, L, W) == oracle_clearance(
            x, y, theta, lead_x, lead_y)


def test_random_passes_overlaps_and_turned_cars():
    rng = np.random.default_rng(7)
    for _ in range(60):
        n = int(rng.integers(1, 300))
        x = rng.uniform(-40, 40, n) * rng.choice([1.0, 1e4])
        y, theta = rng.uniform(-1, 9, n), rng.uniform(-3.2, 3.2, n)
        lead_x, lead_y = np.full(n, rng.uniform(-5, 5)), np.full(n, 1.75)
        assert min_car_clearance(x, y, theta, lead_x, lead_y, L, W) == oracle_clearance(
            x, y, theta, lead_x, lead_y)


def test_a_nan_row_counts_as_the_straightforward_formula_counts_it():
    """A failed plant's NaN row passes the separating-axis test (no comparison holds): a
    clearance of 0 at that row, as before; the pruning must keep it."""
    x = np.linspace(-100.0, 100.0, 201)
    y, theta = np.full_like(x, 5.25), np.zeros_like(x)
    lead_x, lead_y = np.zeros_like(x), np.full_like(x, 1.75)
    for column in (x, theta):
        column[150] = np.nan
        got = min_car_clearance(x, y, theta, lead_x, lead_y, L, W)
        assert _same(got, oracle_clearance(x, y, theta, lead_x, lead_y))
        column[150] = 0.0 if column is theta else 50.0
    assert min_car_clearance(*(np.full(3, np.nan),) * 5, L, W) == oracle_clearance(
        *(np.full(3, np.nan),) * 5)


def test_cars_beyond_overflow_take_every_row():
    x = np.array([0.0, 1e200, -3e199])
    y, theta, lead_x, lead_y = np.full(3, 5.25), np.zeros(3), np.zeros(3), np.full(3, 1.75)
    got = min_car_clearance(x, y, theta, lead_x, lead_y, L, W)
    assert _same(got, oracle_clearance(x, y, theta, lead_x, lead_y))


def test_no_rows_no_clearance():
    empty = np.empty(0)
    assert np.isnan(min_car_clearance(empty, empty, empty, empty, empty, L, W))
    summary = summarize({k: empty for k in ("time", "x", "y", "theta", "delta", "lead_x",
                                            "lead_y")},
                        scenario="s", controller="c", plant="p", passing_y=5.25,
                        lane_width=3.5, geometry=Geometry(), wall_times=[], overruns=0,
                        statuses=[], fallbacks=0, failure="x")
    assert summary.min_clearance is None and summary.simulated_time == 0.0


def test_largest_lateral_acceleration_of_zeros_and_nans():
    """|a| of -0.0 is 0.0, and NaN rows (a failed plant) are skipped, as np.nanmax of
    np.abs does; only NaN gives none."""
    t = np.arange(5) * 0.01
    base = {"time": t, "x": 30.0 * t, "y": np.full(5, 1.75), "theta": np.zeros(5),
            "delta": np.zeros(5)}

    def largest(ay):
        return summarize({**base, "ay": ay}, scenario="s", controller="c", plant="p",
                         passing_y=5.25, lane_width=3.5, geometry=Geometry(), wall_times=[],
                         overruns=0, statuses=[], fallbacks=0,
                         failure=None).max_lateral_acceleration

    assert _bits(largest(np.full(5, -0.0))) == _bits(0.0)
    assert largest(np.array([np.nan, -3.0, 2.0, np.nan, -0.5])) == 3.0
    assert largest(np.full(5, np.nan)) is None
