"""The measures that separate the oscillation after the first peak from the first overshoot,
and the commencement of an overtake, on hand-made traces whose peaks are known."""

import numpy as np
import pytest

from testbench.studies.reproduce import claims, measures, studies, sweep
from testbench.studies.reproduce.evidence import overtake_metrics


def _ramp(*points: float, n: int = 50) -> np.ndarray:
    """A piecewise linear trace through ``points``, n samples per segment."""
    parts = [np.linspace(a, b, n, endpoint=False) for a, b in zip(points, points[1:])]
    return np.concatenate([*parts, [points[-1]]])


def test_first_peak_is_the_first_turn_above_the_level():
    y = _ramp(2.5, 8.3, 7.0, 7.4, 7.0, 2.5)
    peak = measures.first_peak(y, 5.0)
    assert y[peak] == pytest.approx(8.3) and peak == 50
    # a hesitation below the level is not the first peak
    early = _ramp(2.5, 2.6, 2.55, 8.0, 7.5)
    assert early[measures.first_peak(early, 5.0)] == pytest.approx(8.0)
    # a ripple smaller than the 1 cm dead band is not a turn
    ripple = _ramp(2.5, 7.5, 7.495, 7.6, 7.0)
    assert ripple[measures.first_peak(ripple, 5.0)] == pytest.approx(7.6)
    # no turn back, or never above the level: no peak
    assert measures.first_peak(_ramp(2.5, 7.5), 5.0) is None
    assert measures.first_peak(_ramp(2.5, 4.0, 2.5), 5.0) is None


def test_oscillation_after_the_first_peak_leaves_the_overshoot_out():
    once = _ramp(2.5, 8.3, 2.5)  # one high peak, straight back: no oscillation
    assert measures.after_peak_oscillation(once, measures.first_peak(once, 5.0)) == pytest.approx(0.0)
    # peak 8.3, then 7.0 -> 7.4 -> 7.0 before going back: 2 x 0.4 m of oscillation
    held = _ramp(2.5, 8.3, 7.0, 7.4, 7.0, 2.5)
    assert measures.after_peak_oscillation(held, measures.first_peak(held, 5.0)) == pytest.approx(0.8)
    # a higher first peak with the same hold afterwards: same oscillation, larger overshoot
    higher = _ramp(2.5, 9.0, 7.0, 7.4, 7.0, 2.5)
    assert measures.after_peak_oscillation(higher, measures.first_peak(higher, 5.0)) == pytest.approx(0.8)
    assert measures.excess_variation(higher, [7.0]) > measures.excess_variation(held, [7.0])
    assert measures.after_peak_oscillation(held, None) == 0.0


def test_commencement_is_the_first_move_by_a_hundredth_of_a_lane():
    y = np.array([2.5, 2.5, 2.52, 2.549, 2.56, 3.0])
    assert measures.commencement(y, 5.0) == 4
    assert measures.commencement(np.full(5, 2.5), 5.0) is None


def _run(y: np.ndarray) -> sweep.RunData:
    """A run record holding a hand-made trace (the measures read only these arrays)."""
    t = 0.01 * np.arange(len(y))
    signals = {"y": y, "x": 30.0 * t, "lead_x": 50.0 + 20.0 * t, "theta": np.zeros_like(y)}
    return sweep.RunData(sweep.RunSpec("hand-made", "mpc-straight", "overtake"), t, signals,
                         np.zeros(3), [], {"min_clearance": 1.0}, None)


def test_an_overtake_short_of_gamma2_is_measured_against_its_own_peak():
    low = overtake_metrics(_run(_ramp(2.5, 6.5, 2.5)))  # monotone up to 6.5 m and back
    assert low.excess == pytest.approx(0.0) and low.pass_time is None
    high = overtake_metrics(_run(_ramp(2.5, 8.0, 7.0, 2.5)))  # 1 m beyond gamma2 = 7 m and back
    assert high.excess == pytest.approx(2.0)
    assert high.peak_y == pytest.approx(8.0) and high.after_peak == pytest.approx(0.0)
    assert high.commence_gap == pytest.approx(50.0 - 10.0 * high.commence_time)


def test_halving_the_rate_limit_calms_the_hold_but_raises_the_first_overshoot():
    settings = studies.ReproduceSettings(sensitivity=False, progress=False)
    rate = next(c.spec for c in studies.fig10(settings).extra if "rate" in c.spec.key)
    runs = sweep.run_sweep([studies.overtake("mpc-sloped", 12.0), rate], None, workers=1,
                           progress=False)
    ev = claims.Evidence(runs, settings)
    [result] = claims.evaluate(ev, [c for c in claims.CLAIMS if c.id == "F10-rate-limit"])
    assert result.verdict == claims.HOLDS
    base, slow = ev.formulation("mpc-sloped"), ev.over(rate)
    assert (base.after_peak, slow.after_peak) == (pytest.approx(2.09, abs=0.01), pytest.approx(1.59, abs=0.01))
    assert (base.reversals, slow.reversals) == (17, 7)
    assert (base.peak_y, slow.peak_y) == (pytest.approx(8.27, abs=0.01), pytest.approx(8.55, abs=0.01))
    assert "first overshoot grows" in result.outcome.reason
