"""The MPC's drawn trajectories are made only when something draws them: a run nobody
records predicts none, and runs the same, value for value, as a recorded one (the
predictions are the only arrays skipped; every signal and scalar stays)."""

from __future__ import annotations

import numpy as np
import pytest

import testbench
from controllers.mpc import ocp
from test_recording import rows

WALL = ("solve_time", "step_time", "wall_time")  # measured wall times differ run to run


@pytest.fixture
def predictions(monkeypatch) -> list[float]:
    """The times of the calls that predicted the nonlinear trajectory."""
    calls: list[float] = []
    real = ocp.predict_nonlinear

    def counting(t0, *args):
        calls.append(t0)
        return real(t0, *args)

    monkeypatch.setattr(ocp, "predict_nonlinear", counting)
    return calls


def _run(tmp_path, record: bool):
    return testbench.run(controller="mpc-sloped", record=record,
                         out=tmp_path / "r.rrd" if record else None,
                         overrides=["requirements=[]"])


def test_a_run_nobody_records_predicts_nothing_and_runs_as_a_recorded_one(tmp_path, predictions):
    plain = _run(tmp_path, record=False)
    assert predictions == []
    recorded = _run(tmp_path, record=True)
    assert len(predictions) == 40 and predictions[:2] == [0.0, 0.3]  # each 0.3 s call of 12 s
    assert plain.signals.keys() == recorded.signals.keys()
    for key, values in plain.signals.items():
        np.testing.assert_array_equal(values, recorded.signals[key], err_msg=key)
    a, b = plain.blocks["mpc-sloped"], recorded.blocks["mpc-sloped"]
    assert a.scalars.keys() == b.scalars.keys()
    for key in a.scalars:
        if key not in WALL:
            np.testing.assert_array_equal(a.scalars[key], b.scalars[key], err_msg=key)


def test_the_recording_still_draws_every_calls_predictions(tmp_path, predictions):
    _run(tmp_path, record=True)
    times, strips = rows(tmp_path / "r.rrd", "map/mpc-sloped/prediction", "LineStrips2D:strips")
    assert times == pytest.approx(np.arange(40) * 0.3)
    assert all(len(strip[0]) == 16 for strip in strips)  # N + 1 = 16 points each
