"""STL requirements judged by rtamt on synthetic traces, against hand-computed robustness."""

from __future__ import annotations

import numpy as np
import pytest

from testbench.core.errors import ScenarioError
from testbench.requirements import Requirement, check, evaluate, from_command_line

T = np.round(np.arange(1201) * 0.01, 10)  # 12 s at the plant step


def verdict(formula: str, **signals: np.ndarray):
    (v,) = evaluate([Requirement("r", formula, "test")], {"t": T, **signals})
    return v


def test_always_robustness_is_the_smallest_margin_and_violation_its_first_crossing() -> None:
    x = 1.0 + np.sin(T)
    v = verdict("always (x > 0.5)", x=x)
    assert v.robustness == pytest.approx(x.min() - 0.5, abs=1e-12)
    assert not v.holds
    # sin t = -0.5 first at t = 7 pi / 6; the first sample beyond it
    assert v.violated_at == pytest.approx(T[T > 7 * np.pi / 6][0], abs=1e-9)
    np.testing.assert_allclose(v.rho, x - 0.5, atol=1e-12)  # the margin at every instant


def test_a_bounded_always_looks_only_inside_its_window_both_ends_included() -> None:
    for t_bad, holds in ((1.0, False), (1.01, True), (0.0, False)):
        x = np.where(np.isclose(T, t_bad), -1.0, 2.0)
        v = verdict("always[0:1] (x > 0)", x=x)
        assert v.holds is holds, t_bad
        assert v.robustness == (-1.0 if not holds else 2.0)
        assert v.violated_at == (t_bad if not holds else None)


def test_eventually_bounded_by_hand() -> None:
    # x = t: eventually[0:2] (x > 5) at time s is max over [s, s+2] of t - 5 = min(s + 2, 12) - 5
    v = verdict("eventually[0:2] (x > 5)", x=T.copy())
    assert v.robustness == pytest.approx(-3.0)
    assert not v.holds
    assert v.violated_at == pytest.approx(2.0)  # its chance ran out at the window's end
    np.testing.assert_allclose(v.rho, np.minimum(T + 2, 12) - 5, atol=1e-9)
    assert verdict("eventually[0:6] (x > 5)", x=T.copy()).robustness == pytest.approx(1.0)


def test_return_to_the_lane_after_the_pass() -> None:
    # left lane until 5 s, back by a ramp over 2 s, then settled 0.2 m off the lane centre
    y = np.where(T < 5, 7.5, np.where(T < 7, 7.5 - 2.6 * (T - 5), 2.3))
    v = verdict("eventually[0:12] (always[0:1] (abs(y - 2.5) < 0.5))", y=y)
    assert v.holds and v.robustness == pytest.approx(0.5 - 0.2)
    late = np.where(T < 11.5, 7.5, 2.5)  # back too late to stay there for a whole second
    w = verdict("eventually[0:10] (always[0:1] (abs(y - 2.5) < 0.5))", y=late)
    assert not w.holds and w.violated_at == pytest.approx(10.0)


def test_lane_bounds_and_lateral_acceleration() -> None:
    y = 5.0 + 3.2 * np.sin(T)
    v = verdict("always (y >= 1.5 and y <= 8.5)", y=y)
    assert v.robustness == pytest.approx(min(y.min() - 1.5, 8.5 - y.max()), abs=1e-12)
    ay = 3.0 * np.cos(2 * T)
    assert verdict("always (abs(ay) < 4.0)", ay=ay).robustness == pytest.approx(1.0)


def test_robustness_zero_is_on_the_limit_and_holds() -> None:
    x = np.full_like(T, 2.0)
    x[500] = 0.5
    v = verdict("always (x >= 0.5)", x=x)
    assert v.robustness == 0.0 and v.holds and v.violated_at is None


@pytest.mark.parametrize("formula, message", [
    ("always (clearence > 0.5)", "unknown signal 'clearence' (did you mean 'clearance'?)"),
    ("alwayz (x > 0)", "unknown signal 'alwayz' (did you mean 'always'?)"),
    ("always (x >", "syntax error at column 12: mismatched input '<EOF>'"),
    ("always[0:0.005] (x > 0)", "not a whole number of samples"),
])
def test_bad_formulas_are_one_line_naming_the_option(formula: str, message: str) -> None:
    with pytest.raises(ScenarioError) as error:
        check(from_command_line([formula]), {"t", "x", "clearance"}, 0.01)
    text = str(error.value)
    assert text.startswith(f"--require {formula!r}: ") and message in text
    assert "\n" not in text


def test_command_line_requirements_are_numbered() -> None:
    names = [r.name for r in from_command_line(["always (x > 0)", "always (x < 9)"])]
    assert names == ["require-1", "require-2"]


def test_a_fault_column_with_a_dot_is_a_signal_too() -> None:
    seen = np.where(T > 6, 0.4, 1.0)
    v = verdict("always (y.measured > 0.5 and y > 0)", **{"y.measured": seen, "y": seen + 1})
    assert v.robustness == pytest.approx(-0.1) and v.violated_at == pytest.approx(6.01)


def test_round_off_at_a_limit_is_no_violation_but_a_micro_step_beyond_is() -> None:
    at_limit = np.full_like(T, 0.05 + 7e-14)
    assert verdict("always (x <= 0.05)", x=at_limit).holds
    assert not verdict("always (x <= 0.05)", x=np.full_like(T, 0.05 + 1e-6)).holds


# -- the numpy kernels against rtamt's own interpreter -------------------------------------

ATOMS = ("x > 0.2", "y <= -0.1", "abs(x - y) < 0.5", "x + 2 * y >= 0", "x == y", "not (y < x)")
UNARY = ("always ({})", "eventually ({})", "always[0:0.5] ({})", "eventually[0.1:0.3] ({})",
         "always[0:20] ({})", "not ({})", "rise ({})", "once[0:0.2] ({})")
BINARY = ("({}) and ({})", "({}) or ({})", "({}) implies ({})", "({}) until[0:0.3] ({})")


def _formula(draw, depth: int) -> str:
    from hypothesis import strategies as st

    if depth == 0 or draw(st.booleans()):
        return draw(st.sampled_from(ATOMS))
    if draw(st.booleans()):
        return draw(st.sampled_from(UNARY)).format(_formula(draw, depth - 1))
    return draw(st.sampled_from(BINARY)).format(_formula(draw, depth - 1),
                                                 _formula(draw, depth - 1))


def test_the_numpy_kernels_give_rtamts_robustness_on_random_formulas() -> None:
    """Every operator the kernels compute, nested, against rtamt's interpreter on the same
    parsed formula; rise, once and until are rtamt's own inside the kernels' tree."""
    from hypothesis import given, settings
    from hypothesis import strategies as st

    from testbench.requirements.kernels import NumpyVisitor
    from testbench.requirements.stl import _compile

    @settings(max_examples=150, deadline=None, derandomize=True)
    @given(st.data(), st.integers(3, 80))
    def check_one(data, n):
        formula = _formula(data.draw, 3)
        t = np.round(np.arange(n) * 0.1, 10)
        x = np.asarray(data.draw(st.lists(st.floats(-1, 1), min_size=n, max_size=n)))
        y = np.round(x[::-1] * 0.7, 1)  # ties with x happen
        compiled = _compile(Requirement("r", formula, "test"), {"x", "y"}, 0.1)
        ours = NumpyVisitor(compiled.spec, 100_000_000).evaluate(
            compiled.tree, {alias: {"x": x, "y": y}[name] for name, alias in compiled.aliases.items()})
        stock = _stock_rtamt(formula, t, x, y)
        np.testing.assert_allclose(ours, stock, atol=1e-12, err_msg=formula)

    check_one()


def _stock_rtamt(formula: str, t: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    import rtamt

    spec = rtamt.StlDiscreteTimeSpecification()
    spec.declare_var("x", "float")
    spec.declare_var("y", "float")
    spec.spec = formula
    spec.parse()
    spec.set_sampling_period(100, "ms", 0.1)
    out = spec.evaluate({"time": t.tolist(), "x": x.tolist(), "y": y.tolist()})
    return np.array([value for _, value in out], dtype=float)


def test_window_of_samples_by_doubling_matches_a_loop() -> None:
    from testbench.requirements.kernels import window

    rng = np.random.default_rng(3)
    x = rng.normal(size=57)
    for begin, end in ((0, 0), (0, 1), (2, 9), (0, 56), (5, 70), (60, 80)):
        want = [min(x[i + begin:i + end + 1], default=np.inf) for i in range(len(x))]
        np.testing.assert_array_equal(window(x, begin, end, np.minimum, np.inf), want)


@pytest.mark.parametrize("entries, message", [
    ([{"name": "a", "formula": "always (y > 0)", "when": 1}],
     "overtake: requirements[0]: unknown key 'when': a requirement has name and formula"),
    ([{"name": "a"}], "overtake: requirements[0]: 'formula' must be a non-empty text"),
    ([{"name": "a b", "formula": "always (y > 0)"}], "requirements[0] 'a b': name 'a b': use"),
    ([{"name": "a", "formula": "y > 0"}, {"name": "a", "formula": "y < 9"}],
     "requirements[1] 'a': a second requirement named 'a'"),
    ("always (y > 0)", "'requirements' must be a list of tables"),
])
def test_bad_requirement_tables_are_refused_naming_the_entry(entries, message) -> None:
    from testbench.config.scenario import load_scenario

    with pytest.raises(ScenarioError) as error:
        load_scenario("overtake", values={"requirements": entries})
    assert message in str(error.value)


def test_the_scenario_file_keeps_its_requirements_in_order() -> None:
    from testbench.config.scenario import load_scenario

    names = [r.name for r in load_scenario("overtake").requirements]
    assert names == ["no-collision", "eq25a-steering", "eq25b-lateral-position",
                     "eq25c-steering-rate", "eq25d-heading"]


def test_a_trace_judged_must_be_sampled_uniformly_up_to_rounding() -> None:
    # times summed step by step drift by rounding (1e-13 s here): still one period
    summed = np.cumsum(np.full(1201, 0.01)) - 0.01
    assert not np.array_equal(np.diff(summed), np.full(1200, 0.01))
    assert verdict("always (x > 0)", x=np.ones(1201)).holds
    (v,) = evaluate([Requirement("r", "always (x > 0)", "test")], {"t": summed, "x": np.ones(1201)})
    assert v.holds
    # one step of 0.011 s among 0.01 s (10 % off: far beyond 1e-6 of the period)
    uneven = T.copy()
    uneven[600:] += 0.001
    with pytest.raises(ScenarioError, match=r"^requirements: the trace is not sampled uniformly "
                                            r"\(steps from 0\.01 to 0\.011 s\)$"):
        evaluate([Requirement("r", "always (x > 0)", "test")], {"t": uneven, "x": np.ones(1201)})
    # 2e-6 of the period off, beyond the tolerance of 1e-6 of it
    slightly = T.copy()
    slightly[600:] += 2e-8
    with pytest.raises(ScenarioError, match="not sampled uniformly"):
        evaluate([Requirement("r", "always (x > 0)", "test")], {"t": slightly, "x": np.ones(1201)})
