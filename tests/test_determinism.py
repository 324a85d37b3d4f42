"""The same scenario twice gives identical arrays, bit for bit: through FMI 2, FMI 3 and an
FMU file, closed loop (PID) and open loop, and read back from the recordings too.

A testbench that does not repeat itself exactly cannot tell a controller change from noise.
"""

from __future__ import annotations

import numpy as np
import pytest

import testbench
from testbench.fmi.build import build_fmu, find_c_compiler
from testbench.recording import read_recording

needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")

OPEN_LOOP = ["open_loop.amplitude=0.02", "open_loop.frequency=0.5"]  # steer, so y moves


def _same(a: testbench.RunResult, b: testbench.RunResult) -> None:
    assert a.ok and b.ok, (a.failure, b.failure)
    assert a.signals.keys() == b.signals.keys()
    for name in a.signals:
        assert np.array_equal(a.signals[name], b.signals[name]), name
    assert np.ptp(a.signals["y"]) > 0.01  # the run did something


@needs_cc
@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize(("controller", "scenario", "extra"), [
    ("pid", "overtake", []),
    ("pid", "lane-change", []),
    ("none", "lane-change", OPEN_LOOP),
])
def test_the_same_scenario_twice_gives_identical_arrays(controller, scenario, extra,
                                                        fmi_version):
    overrides = [f"plant.fmi_version={fmi_version}", *extra]
    runs = [testbench.run(None, controller, scenario, record=False, overrides=overrides)
            for _ in range(2)]
    _same(*runs)


@needs_cc
def test_fmi_2_and_3_and_the_twin_agree(tmp_path):
    """Both FMI layers wrap the same C core: identical; the Python twin to rounding."""
    fmi2, fmi3, twin = (testbench.run(None, "pid", "overtake", record=False, overrides=o)
                        for o in (["plant.fmi_version=2"], ["plant.fmi_version=3"],
                                  ['plant.implementation="python"']))
    _same(fmi2, fmi3)
    for name in ("x", "y", "theta", "delta"):
        np.testing.assert_allclose(twin.signals[name], fmi3.signals[name], rtol=0, atol=1e-9)


@needs_cc
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_an_fmu_file_twice_and_its_recordings(tmp_path, fmi_version):
    """A built .fmu given by path: identical runs, and identical recordings read back."""
    fmu = build_fmu("kinematic-bicycle", fmi_version, tmp_path)
    runs = [testbench.run(str(fmu), "pid", "overtake", out=tmp_path / f"run{i}.rrd")
            for i in range(2)]
    _same(*runs)
    first, second = (read_recording(tmp_path / f"run{i}.rrd") for i in range(2))
    signals = [k for k in first if k.startswith("signals/")]
    assert len(signals) >= 5
    for key in signals:
        assert np.array_equal(first[key][0], second[key][0]), key
        assert np.array_equal(first[key][1], second[key][1]), key
        # and the recording holds what the run returned
        name = key.removeprefix("signals/")
        assert np.array_equal(first[key][1], runs[0].signals[name]), key
