"""The parse cache of the requirements (issue 15): a formula parsed by rtamt in one process
is read back in the next without rtamt, and judges every trace exactly as the fresh parse
does; a damaged entry costs only the parse again."""

from __future__ import annotations

import json

import numpy as np
import pytest

from testbench.core.errors import ScenarioError
from testbench.requirements import Requirement, check, evaluate, stl

FORMULAS = ("always (x > 0.2)", "eventually[0.1:0.3] (abs(x - y) < 0.5)",
            "always[0:0.5] ((y <= -0.1) implies eventually (x + 2 * y >= 0))",
            "not (always (x == y)) or (x >= 0.1 and y !== 2)",
            "always[0:2] (sqrt(abs(x)) * exp(y) - x / 2 <= pow(x, 2) + 1)")
"""Every kernel-only operator: comparisons, arithmetic, logic, plain and bounded windows."""


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache directory and a process that has parsed nothing yet."""
    monkeypatch.setenv("TESTBENCH_CACHE_DIR", str(tmp_path))
    new_process()
    yield tmp_path / "stl"
    monkeypatch.undo()  # rtamt back first (``no_rtamt``), then forget this test's parses
    new_process()


def new_process() -> None:
    for cached in (stl._kept, stl._parse, stl._aliased):
        cached.cache_clear()


def no_rtamt(monkeypatch) -> None:
    """Any parse or lexing by rtamt from here on fails the test."""
    def refuse(*_):
        raise AssertionError("rtamt was asked to parse a formula the cache holds")
    monkeypatch.setattr(stl, "_parse", refuse)
    monkeypatch.setattr(stl, "_identifier_tokens", refuse)


def trace(n: int = 400) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(15)
    x = rng.uniform(-1, 1, n)
    x[37] = np.nan  # a failed sample: no evidence either way
    return {"t": np.round(np.arange(n) * 0.01, 10), "x": x, "y": np.round(x[::-1] * 0.7, 1)}


def requirements(*formulas: str) -> list[Requirement]:
    return [Requirement(f"r{i}", f, "test") for i, f in enumerate(formulas)]


def test_a_warm_parse_judges_exactly_as_rtamts_own_parse(cache, monkeypatch) -> None:
    signals = trace()
    cold = evaluate(requirements(*FORMULAS), signals)
    assert len(list(cache.glob("*.json"))) == len(FORMULAS)
    new_process()
    no_rtamt(monkeypatch)
    warm = evaluate(requirements(*FORMULAS), signals)
    for c, w in zip(cold, warm):
        assert (w.robustness, w.holds, w.violated_at) == (c.robustness, c.holds, c.violated_at)
        np.testing.assert_array_equal(w.rho, c.rho)
    assert {v.holds for v in cold} == {True, False}  # both sides are exercised


def test_the_scenarios_requirements_are_read_back_warm(cache, monkeypatch) -> None:
    from testbench.config.scenario import load_scenario

    spec = load_scenario("overtake")
    names = {n for r in spec.requirements for n in stl.signals_of(r)}
    check(spec.requirements, names | {"t"}, 0.01)
    new_process()
    no_rtamt(monkeypatch)
    assert {n for r in spec.requirements for n in stl.signals_of(r)} == names
    check(spec.requirements, names | {"t"}, 0.01)


def test_a_warm_parse_gives_the_cold_parses_errors(cache, monkeypatch) -> None:
    """Signals and time bounds are checked at every use, not once when the entry is made."""
    def errors() -> list[str]:
        found = []
        for known, period in (({"x"}, 0.01), ({"x", "y"}, 0.02)):
            with pytest.raises(ScenarioError) as error:
                check(requirements("eventually[0.1:0.35] (abs(x - y) < 0.5)"), known, period)
            found.append(str(error.value))
        return found

    cold = errors()
    assert "unknown signal 'y'" in cold[0] and "time bound 0.35 s" in cold[1]
    new_process()
    no_rtamt(monkeypatch)
    assert errors() == cold


@pytest.mark.parametrize("damage", [b"", b"{not json", b'{"key": KEY}',
                                    b'{"key": KEY, "aliased": "x", '
                                    b'"aliases": [], "tree": ["Until", [], "", 0, "", "0", "0"],'
                                    b' "time_bounds": []}',
                                    b'{"key": KEY, "aliased": "x", '
                                    b'"aliases": [], "tree": ["Always", [], "", 0, "", "0", "0"],'
                                    b' "time_bounds": []}'])
def test_a_damaged_entry_is_parsed_again_and_rewritten(cache, damage) -> None:
    signals = trace()
    cold = evaluate(requirements("always (x > 0.2)"), signals)
    (entry,) = cache.glob("*.json")
    key = json.dumps(stl.parse_cache._key("always (x > 0.2)")).encode()
    entry.write_bytes(damage.replace(b"KEY", key))
    new_process()
    again = evaluate(requirements("always (x > 0.2)"), signals)
    np.testing.assert_array_equal(again[0].rho, cold[0].rho)
    new_process()
    assert stl._kept("always (x > 0.2)") is not None  # the parse was kept again


def test_a_formula_with_an_operator_left_to_rtamt_is_not_kept(cache) -> None:
    """until's subtree is rtamt's own node: the entry would need rtamt anyway."""
    signals = trace()
    first = evaluate(requirements("(x > 0) until[0:0.3] (y > 0)"), signals)
    assert not cache.exists() or not list(cache.glob("*.json"))
    new_process()
    again = evaluate(requirements("(x > 0) until[0:0.3] (y > 0)"), signals)
    np.testing.assert_array_equal(again[0].rho, first[0].rho)


def test_another_rtamt_version_does_not_read_the_entry(cache, monkeypatch) -> None:
    evaluate(requirements("always (x > 0.2)"), trace())
    new_process()
    monkeypatch.setattr(stl.parse_cache, "_rtamt_version", lambda: "rtamt-9.9.dist-info")
    assert stl._kept("always (x > 0.2)") is None


def test_two_formulas_whose_entries_share_a_name_each_get_their_own_parse(cache, monkeypatch) -> None:
    """The entry's name is a checksum, not a cryptographic hash: a collision (here every key
    gets one name) must cost a parse, never hand one formula another's tree."""
    monkeypatch.setattr(stl.parse_cache, "_path", lambda formula: cache / "same.json")
    signals = trace()
    first, second = "always (x > 0.2)", "always (x < 0.9)"
    cold = [evaluate(requirements(f), signals)[0] for f in (first, second)]
    assert cold[0].robustness != cold[1].robustness
    new_process()
    assert stl._kept(second) is not None and stl._kept(first) is None  # the last one written
    new_process()
    warm = [evaluate(requirements(f), signals)[0] for f in (first, second)]
    for was, now in zip(cold, warm):
        np.testing.assert_array_equal(now.rho, was.rho)
