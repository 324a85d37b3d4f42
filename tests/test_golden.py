"""The restructured code runs exactly as before: every signal and diagnostic of the golden
cases (the 12 s overtake under every controller, FMU of FMI 2 and 3 and the twin, Model
Exchange, the dynamic plant, an actuator, latency, the lane change) equals, bit for bit, the
traces recorded before the redesign (``tests/golden/record.py``)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

GOLDEN = Path(__file__).resolve().parent / "golden"
sys.path.insert(0, str(GOLDEN))

from cases import CASES, run_case  # noqa: E402


@pytest.fixture(scope="module")
def traces() -> dict[str, np.ndarray]:
    with np.load(GOLDEN / "traces.npz") as data:
        return {k: data[k] for k in data.files}


@pytest.mark.parametrize("name", list(CASES))
def test_trace_is_bit_identical(name: str, traces: dict[str, np.ndarray]) -> None:
    expected = {k.split("|", 1)[1]: v for k, v in traces.items() if k.startswith(name + "|")}
    assert expected, f"no golden trace for {name}: run tests/golden/record.py"
    got = run_case(name)
    assert sorted(got) == sorted(expected)
    for key, values in expected.items():
        np.testing.assert_array_equal(got[key], values, err_msg=f"{name}: {key}")
