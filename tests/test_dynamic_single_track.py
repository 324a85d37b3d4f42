"""The dynamic single-track FMU: valid FMI 2/3, the physics it promises, FMU = twin, runs."""

from __future__ import annotations

import math
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

import testbench
from models.dynamic_single_track import DynamicSingleTrack, DynamicSingleTrackParameters
from testbench.core.blocks import Plant
from testbench.core.errors import RunError, ScenarioError
from testbench.fmi.build import build_fmu, find_c_compiler
from testbench.fmi.cs_plant import FmuPlant
from testbench.assembly.plants import load_plant

pytestmark = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")

DT = 0.01
P = DynamicSingleTrackParameters()
WHEELBASE = P.lf + P.lr


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    out = tmp_path_factory.mktemp("dst")
    return {v: build_fmu("dynamic-single-track", v, out) for v in (2, 3)}


def _steering(k: int) -> float:
    """Two hard swerves and a long sine: into the tyres' saturation at low mu."""
    t = k * DT
    return 0.04 * math.sin(1.3 * t) + 0.02 * math.cos(4.0 * t) * (t < 4.0)


def _run(plant: Plant, n: int, steering=_steering) -> np.ndarray:
    plant.reset()
    rows = [plant.get_outputs()]
    for k in range(n):
        plant.set_inputs(np.array([steering(k)]))
        plant.do_step(k * DT, DT)
        rows.append(plant.get_outputs())
    return np.array(rows)


def _constant(delta: float):
    return lambda k: delta


@pytest.mark.parametrize("version", [2, 3])
def test_built_fmu_validates_and_carries_sources_and_binary(fmus, version):
    path = fmus[version]
    assert validate_fmu(str(path)) == []
    names = set(zipfile.ZipFile(path).namelist())
    platform = fmpy.platform if version == 2 else fmpy.platform_tuple
    assert f"binaries/{platform}/dynamic_single_track{fmpy.sharedLibraryExtension}" in names
    assert {"modelDescription.xml", "sources/model.c", "sources/model.h",
            "sources/model_api.c", "sources/model_api.h", f"sources/fmi{version}_api.c"} <= names


@pytest.mark.parametrize("version", [2, 3])
def test_simulate_fmu_settles_to_the_linear_steady_state(fmus, version):
    """Constant small steer: the single-track steady state. The default car is neutral-steer
    (equal normalised axle stiffness, static loads), so r = v delta / l even where the tyre
    curve bends; the rear axle carries its share lf / l of m ay at its slip angle."""
    delta, v = 0.002, 30.0
    signal = np.array([(0.0, delta), (5.0, delta)], dtype=[("time", float), ("delta", float)])
    result = fmpy.simulate_fmu(str(fmus[version]), stop_time=5.0, output_interval=0.01,
                               input=signal, output=["theta", "beta", "r", "ay"])
    assert len(result) == 501
    end = result[-1]
    r = v * delta / WHEELBASE
    assert end["r"] == pytest.approx(r, rel=1e-9)
    assert end["ay"] == pytest.approx(v * r, rel=1e-9)
    fz_r = P.m * P.g * P.lf / WHEELBASE
    ba = P.B * (P.lr * end["r"] / v - end["beta"])
    f_r = P.mu * fz_r * math.sin(P.C * math.atan(ba - P.E * (ba - math.atan(ba))))
    assert f_r == pytest.approx(P.m * end["ay"] * P.lf / WHEELBASE, rel=1e-9)
    # ... and the linear theory with cornering stiffness B C mu Fz is within 0.3 %.
    linear_beta = P.lr * r / v - P.m * v * r * P.lf / WHEELBASE / (P.B * P.C * P.mu * fz_r)
    assert end["beta"] == pytest.approx(linear_beta, rel=3e-3)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("parameters", [{}, {"mu": 0.3}, {"v": 0.5}],
                         ids=["mu=1", "mu=0.3", "kinematic-branch"])
def test_fmu_and_twin_agree_over_12_s(fmus, version, parameters):
    fmu = _run(FmuPlant(fmus[version], parameters, outputs=DynamicSingleTrack.outputs), 1200)
    twin = _run(DynamicSingleTrack(parameters), 1200)
    assert np.max(np.abs(fmu - twin)) <= 1e-9
    assert np.max(np.abs(fmu[:, 3])) > (0.05 if parameters.get("mu") == 0.3 else 0.0)


@pytest.mark.parametrize("mu", [1.0, 0.3])
def test_lateral_acceleration_saturates_at_mu_g(mu):
    """A 0.1 rad steer at 30 m/s asks for 10 g: the tyres give at most mu g, and the car
    slides (large slip angle) rather than turning on the kinematic circle."""
    out = _run(load_plant("dynamic-single-track", {"mu": mu}), 150, _constant(0.1))
    ay, beta = np.abs(out[:, 5]), np.abs(out[:, 3])
    assert ay.max() <= mu * P.g * (1 + 1e-12)
    assert ay.max() >= 0.9 * mu * P.g
    assert beta.max() > 0.1


def test_lower_mu_means_more_slip_for_the_same_steering():
    gentle = _constant(0.01)
    high = _run(load_plant("dynamic-single-track", {"mu": 1.0}), 300, gentle)
    low = _run(load_plant("dynamic-single-track", {"mu": 0.3}), 300, gentle)
    assert np.abs(low[:, 3]).max() > 2 * np.abs(high[:, 3]).max()
    assert np.max(np.abs(low[:, 1] - high[:, 1])) > 0.5


def test_kinematic_branch_below_v_kinematic():
    delta, v = 0.1, 0.5
    out = _run(load_plant("dynamic-single-track", {"v": v}), 100, _constant(delta))
    beta = math.atan(P.lr / WHEELBASE * math.tan(delta))
    r = v * math.cos(beta) * math.tan(delta) / WHEELBASE
    np.testing.assert_allclose(out[1:, 3], beta, rtol=0, atol=1e-15)
    np.testing.assert_allclose(out[1:, 4], r, rtol=0, atol=1e-15)
    assert out[-1, 2] == pytest.approx(r * 1.0, rel=1e-12)
    # The centre of gravity runs on a circle of radius v / r about a fixed centre.
    radius = v / r
    cx, cy = -radius * math.sin(beta), 2.5 + radius * math.cos(beta)
    np.testing.assert_allclose(np.hypot(out[:, 0] - cx, out[:, 1] - cy), radius, atol=1e-9)


def test_the_two_branches_meet_at_v_kinematic():
    """Just above v_kinematic the tyres barely slip: the dynamic branch settles where the
    kinematic one is, so switching at 1 m/s does not jump. (What remains, < 1 %, is the
    small tyre slip and the small-angle slip angles: lr / l delta against
    atan(lr / l tan(delta)) at delta = 0.1.)"""
    delta, v = 0.1, 1.0
    dynamic = _run(load_plant("dynamic-single-track", {"v": v}), 300, _constant(delta))[-1]
    kinematic = _run(load_plant("dynamic-single-track", {"v": v, "v_kinematic": 1.5}), 300,
                     _constant(delta))[-1]
    assert dynamic[4] == pytest.approx(kinematic[4], rel=5e-3)  # yaw rate
    assert dynamic[3] == pytest.approx(kinematic[3], rel=1e-2)  # slip angle


def test_standing_still_is_kinematic_and_v0_without_kinematic_branch_is_refused(fmus):
    still = _run(load_plant("dynamic-single-track", {"v": 0.0}), 10, _constant(0.2))
    assert np.all(still[:, :3] == still[0, :3])
    for make in (lambda p: DynamicSingleTrack(p),
                 lambda p: FmuPlant(fmus[3], p, outputs=DynamicSingleTrack.outputs)):
        with pytest.raises(ScenarioError, match="v_kinematic"):
            make({"v": 0.0, "v_kinematic": 0.0})


@pytest.mark.parametrize("name, value", [("m", 0.0), ("Iz", -1.0), ("mu", -0.1),
                                         ("B", math.nan), ("lf", math.inf),
                                         ("integration_step", 0.0), ("v_kinematic", -1.0),
                                         ("v", math.nan), ("fail_at_time", math.nan)])
def test_twin_and_fmu_refuse_the_same_parameters(fmus, name, value):
    with pytest.raises(ScenarioError, match=name):
        DynamicSingleTrack({name: value})
    with pytest.raises(ScenarioError) as info:
        FmuPlant(fmus[2], {name: value}, outputs=DynamicSingleTrack.outputs)
    assert name in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("version", [2, 3])
def test_fail_at_time_and_reset(fmus, version):
    for plant in (FmuPlant(fmus[version], {"fail_at_time": 0.5},
                           outputs=DynamicSingleTrack.outputs),
                  DynamicSingleTrack({"fail_at_time": 0.5})):
        with pytest.raises(RunError, match=r"0\.5"):
            _run(plant, 100)
        plant.reset()
        first = _run(plant, 40)
        assert np.array_equal(first, _run(plant, 40))


def test_load_plant_leaves_the_scenario_length_to_the_controllers():
    """The scenarios carry l = 4.7 for the controllers' model and the car outline; this
    model has its own axle distances, so load_plant leaves l out instead of refusing it."""
    for prefer in ("fmu", "python"):
        plant = load_plant("dynamic-single-track", {"l": 4.7, "mu": 0.5}, prefer=prefer)
        assert plant.outputs == ("x", "y", "theta", "beta", "r", "ay")
    with pytest.raises(ScenarioError, match="did you mean 'mu'"):
        load_plant("dynamic-single-track", {"muu": 0.5})


# --- closed loop ------------------------------------------------------------------------

def _overtake(controller: str, *overrides: str) -> testbench.assembly.runner.RunResult:
    return testbench.run(plant="dynamic-single-track", controller=controller,
                         scenario="overtake", overrides=list(overrides), record=False)


def test_pid_overtake_runs_and_mu_changes_the_trajectory():
    high = _overtake("pid")
    low = _overtake("pid", "plant.mu=0.3")
    assert high.ok and low.ok
    assert "dynamic-single-track (FMU, FMI 3.0)" in low.plant
    assert not high.summary.collision
    # The study's PID asks for far more than the tyres give (it saturates at pi/8 = 8 g on
    # the kinematic model): the car is at its friction limit at both mu.
    for result, mu in ((high, 1.0), (low, 0.3)):
        ay = np.abs(result.signals["ay"])
        assert ay.max() <= mu * P.g * (1 + 1e-12) and ay.max() >= 0.95 * mu * P.g
    assert np.max(np.abs(high.signals["y"] - low.signals["y"])) > 1.0
    assert not np.allclose(np.abs(high.signals["beta"]).max(), np.abs(low.signals["beta"]).max())


def test_twin_agrees_with_the_fmu_in_closed_loop():
    fmu = _overtake("pid", "plant.mu=0.3")
    twin = _overtake("pid", "plant.mu=0.3", 'plant.implementation="python"')
    assert "Python twin" in twin.plant
    for name in ("x", "y", "theta", "beta", "r", "ay", "delta"):
        assert np.max(np.abs(fmu.signals[name] - twin.signals[name])) <= 1e-9, name


def test_cli_runs_mpc_sloped_on_the_dynamic_plant_at_low_mu():
    done = subprocess.run([sys.executable, "-m", "testbench", "run", "dynamic-single-track",
                           "--ctrl", "mpc-sloped", "--set", "plant.mu=0.3", "--no-record"],
                          capture_output=True, text=True, timeout=300)
    # 3: at mu = 0.3 it leaves the road (test_off_road): eq. (25b) and (25d) are broken
    assert done.returncode == 3, done.stderr
    assert "dynamic-single-track" in done.stdout and "collision" in done.stdout
