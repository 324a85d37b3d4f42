"""Model Exchange: the bicycle's ME interface, FmuMePlant (RK4, CVODE) against Co-Simulation,
the interface chooser, and event handling on a bouncing-ball FMU (tests/fmus/bouncing_ball)
against analytic bounce times.

Stated tolerances (CS doStep vs ME over the recorded 12 s PID steering of the overtake):

- ME RK4 with the same 1 ms substeps: bit for bit equal (the same right-hand side in model.c,
  the same operations in the same order; asserted exactly);
- ME CVODE, BDF, rtol 1e-10: x, y within 1e-6 m (measured 2.0e-7, 1.6e-8 m);
- ME CVODE, Adams, rtol 1e-8: x, y within 1e-6 m (measured 3.8e-8, 3.3e-7 m);
- theta within 1e-12 rad for every solver (its right-hand side is constant over a step).

Bounce times against the analytic ones: RK4 + bisection within 1e-9 s (measured 2e-11 s),
CVODE root finding at rtol 1e-8 within 1e-6 s (measured 1.5e-7 s BDF, 1.2e-8 s Adams).
"""

from __future__ import annotations

import ctypes
import math
import subprocess
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

import testbench
from testbench.fmi import build as fmu_build
from testbench.fmi import integrators
from testbench.core.blocks import Plant
from testbench.core.errors import ModelError, RunError, ScenarioError
from testbench.fmi.build import build_fmu, find_c_compiler
from testbench.fmi.chooser import open_fmu_plant
from testbench.fmi.me_plant import FmuMePlant
from testbench.fmi.me_settings import MeSolverSettings
from testbench.fmi.cs_plant import FmuPlant

pytestmark = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")

DT = 0.01
N_STEPS = 1200
BALL_DIR = Path(__file__).parent / "fmus" / "bouncing_ball"
BALL_OUTPUTS = ("h", "v", "bounces", "step_events_requested", "step_events_served")
# g, e, v_min as in the ball's model description; a push of 3 m/s at 1.2345 s (a time event
# between communication points).
BALL = {"g": 9.81, "e": 0.7, "v_min": 0.5, "t_push": 1.2345, "push": 3.0}


@pytest.fixture(scope="module")
def bicycle(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    out = tmp_path_factory.mktemp("bicycle")
    return {v: build_fmu("kinematic-bicycle", v, out) for v in (2, 3)}


@pytest.fixture(scope="module")
def ball(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    """The ball FMU for FMI 2 and 3, compiled as fmu_build compiles (same flags)."""
    out = tmp_path_factory.mktemp("ball")
    fmus = {}
    for version in (2, 3):
        library = out / f"bouncing_ball{version}{fmpy.sharedLibraryExtension}"
        command = [find_c_compiler(), *fmu_build.CFLAGS, f"-DFMI_VERSION={version}",
                   f"-I{fmu_build.fmi_header_dir()}", "-o", str(library),
                   str(BALL_DIR / "bouncing_ball.c"), *fmu_build.LIBS]
        subprocess.run(command, check=True, capture_output=True, text=True)
        fmu = out / f"bouncing_ball-fmi{version}.fmu"
        platform = fmu_build.binary_dir_name(version)
        with zipfile.ZipFile(fmu, "w") as zf:
            zf.write(BALL_DIR / f"modelDescription.fmi{version}.xml", "modelDescription.xml")
            zf.write(BALL_DIR / "bouncing_ball.c", "sources/bouncing_ball.c")
            zf.write(library, f"binaries/{platform}/bouncing_ball{fmpy.sharedLibraryExtension}")
        fmus[version] = fmu
    return fmus


@pytest.fixture(scope="module")
def pid_delta() -> np.ndarray:
    """The wheel angle of the closed-loop PID overtake (12 s), recorded from a real run."""
    result = testbench.run("kinematic-bicycle", "pid", "overtake", record=False)
    delta = np.asarray(result.signals["delta"])[:N_STEPS]
    assert len(delta) == N_STEPS and np.count_nonzero(np.diff(delta)) > 50
    return delta


def _replay(plant: Plant, delta: np.ndarray) -> np.ndarray:
    plant.reset()
    rows = [plant.get_outputs()]
    u = np.zeros(1)
    for k, value in enumerate(delta):
        u[0] = value
        plant.set_inputs(u)
        plant.do_step(k * DT, DT)
        rows.append(plant.get_outputs())
    return np.array(rows)


def _sine(n: int = N_STEPS) -> np.ndarray:
    k = np.arange(n)
    return 0.05 * np.sin(0.8 * k * DT) + 0.01 * np.cos(3.0 * k * DT)


def _without_cosimulation(source: Path, target: Path) -> Path:
    """A copy of an FMU whose model description has no <CoSimulation> element."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                start = text.index("<CoSimulation")
                end = text.index("</CoSimulation>") + len("</CoSimulation>") \
                    if "</CoSimulation>" in text else text.index("/>", start) + 2
                data = (text[:start] + text[end:]).encode()
            dst.writestr(item, data)
    return target


# --- the bicycle's Model Exchange interface --------------------------------------------------

@pytest.mark.parametrize("version", [2, 3])
def test_bicycle_offers_both_interfaces_and_fmpy_simulates_its_model_exchange(bicycle, version):
    path = str(bicycle[version])
    assert validate_fmu(path) == []
    md = fmpy.read_model_description(path)
    assert md.coSimulation.modelIdentifier == md.modelExchange.modelIdentifier
    assert md.numberOfContinuousStates == 3 and md.numberOfEventIndicators == 0
    assert [d.variable.name for d in md.derivatives] == ["der(x)", "der(y)", "der(theta)"]
    delta, v, l, y0 = 0.02, 30.0, 4.7, 2.5
    signal = np.array([(0.0, delta), (12.0, delta)], dtype=[("time", float), ("delta", float)])
    result = fmpy.simulate_fmu(path, fmi_type="ModelExchange", stop_time=12.0,
                               output_interval=0.01, input=signal, relative_tolerance=1e-8,
                               output=["x", "y", "theta"])
    radius = l / math.tan(delta)
    theta = v * result["time"] / radius
    np.testing.assert_allclose(result["theta"], theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["x"], radius * np.sin(theta), rtol=0, atol=1e-5)
    np.testing.assert_allclose(result["y"], y0 + radius * (1 - np.cos(theta)), rtol=0, atol=1e-5)


# --- CS against ME ---------------------------------------------------------------------------

@pytest.mark.parametrize("version", [2, 3])
def test_me_rk4_equals_cs_bit_for_bit_on_the_recorded_pid_steering(bicycle, pid_delta, version):
    with FmuPlant(bicycle[version]) as cs:
        expected = _replay(cs, pid_delta)
    with FmuMePlant(bicycle[version]) as me:
        assert isinstance(me, Plant)
        got = _replay(me, pid_delta)
        assert me.events["input"] == np.count_nonzero(np.diff(pid_delta)) + 1
    np.testing.assert_array_equal(got, expected)
    assert abs(expected[-1, 0] - 360.0) < 5.0  # it drove 12 s at 30 m/s


@pytest.mark.parametrize("kernel", ["scalar", "numpy"])
@pytest.mark.parametrize("step", [{"solver_step": 0.003}, {"substeps": 4}])
def test_me_rk4_matches_cs_for_other_steps_and_both_kernels(bicycle, monkeypatch, kernel, step):
    """Any substep rule of doStep is matched; the numpy kernel (used above 8 states) too."""
    if kernel == "numpy":
        monkeypatch.setattr(integrators, "SCALAR_MAX_STATES", 0)
    h = step.get("solver_step", DT / step.get("substeps", 1))
    delta = _sine(300)
    with FmuPlant(bicycle[3], {"integration_step": h}) as cs:
        expected = _replay(cs, delta)
    with FmuMePlant(bicycle[3], **step) as me:
        np.testing.assert_array_equal(_replay(me, delta), expected)


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("method, rtol", [("bdf", 1e-10), ("adams", 1e-8)])
def test_me_cvode_agrees_with_cs_within_1e_6_m(bicycle, pid_delta, version, method, rtol):
    with FmuPlant(bicycle[version]) as cs:
        expected = _replay(cs, pid_delta)
    settings = MeSolverSettings(solver="cvode", method=method, rtol=rtol)
    with FmuMePlant(bicycle[version], settings=settings) as me:
        got = _replay(me, pid_delta)
        again = _replay(me, pid_delta)  # reset re-initializes CVODE: the same run again
    deviation = np.abs(got - expected).max(axis=0)
    assert deviation[0] <= 1e-6 and deviation[1] <= 1e-6, deviation
    assert deviation[2] <= 1e-12
    np.testing.assert_array_equal(again, got)


def test_cvode_at_the_default_tolerance(bicycle, pid_delta):
    """The default (BDF, rtol 1e-8): within 1e-4 m (measured 1.7e-5 m)."""
    with FmuPlant(bicycle[3]) as cs:
        expected = _replay(cs, pid_delta)
    with FmuMePlant(bicycle[3], solver="cvode") as me:
        assert me.settings == MeSolverSettings(solver="cvode", method="bdf", rtol=1e-8)
        deviation = np.abs(_replay(me, pid_delta) - expected).max()
    assert deviation < 1e-4


# --- choosing the interface ------------------------------------------------------------------

def test_auto_picks_co_simulation_and_me_forces_model_exchange(bicycle):
    with open_fmu_plant(bicycle[3]) as plant:
        assert type(plant) is FmuPlant
    with open_fmu_plant(bicycle[3], interface="cs") as plant:
        assert type(plant) is FmuPlant
    with open_fmu_plant(bicycle[3], interface="me", solver="cvode", rtol=1e-9) as plant:
        assert type(plant) is FmuMePlant
        assert plant.settings.solver == "cvode" and plant.settings.rtol == 1e-9


def test_a_model_exchange_only_fmu_runs_through_auto(bicycle, tmp_path):
    path = _without_cosimulation(bicycle[2], tmp_path / "me-only.fmu")
    md = fmpy.read_model_description(str(path))
    assert md.coSimulation is None and md.modelExchange is not None
    with pytest.raises(ModelError, match="no Co-Simulation interface"):
        FmuPlant(path)
    with pytest.raises(ModelError) as info:
        open_fmu_plant(path, interface="cs")
    assert "only Model Exchange" in str(info.value) and "'me'" in str(info.value)
    delta = _sine(200)
    with open_fmu_plant(path, interface="auto") as plant:
        assert type(plant) is FmuMePlant
        got = _replay(plant, delta)
    with FmuPlant(bicycle[2]) as cs:
        np.testing.assert_array_equal(got, _replay(cs, delta))


@pytest.mark.parametrize("kwargs, words", [
    ({"interface": "model-exchange"}, ["interface 'model-exchange'", "'auto'", "'me'"]),
    ({"interface": "me", "solver": "cvodes"}, ["solver 'cvodes'", "did you mean 'cvode'"]),
    ({"interface": "me", "solver_step": -1.0}, ["step must be", "> 0"]),
    ({"interface": "me", "rtol": 2.0}, ["rtol", "(0, 1)"]),
    ({"interface": "me", "solver_step": 1e-3, "substeps": 3}, ["not both"]),
    ({"solver": "cvode"}, ["interface 'auto' runs the FMU's Co-Simulation", "interface = 'me'"]),
    ({"interface": "me", "parameters": {"vv": 3.0}}, ["unknown parameter 'vv'",
                                                      "did you mean 'v'"]),
])
def test_bad_settings_are_one_line_scenario_errors(bicycle, kwargs, words):
    with pytest.raises(ScenarioError) as info:
        open_fmu_plant(bicycle[3], **kwargs)
    message = str(info.value)
    assert "\n" not in message and str(bicycle[3]) in message
    for word in words:
        assert word in message


def test_an_fmu_without_model_exchange_is_refused_by_the_me_plant(tmp_path, bicycle):
    with zipfile.ZipFile(bicycle[3]) as src, zipfile.ZipFile(tmp_path / "cs.fmu", "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                text = data.decode()
                start = text.index("<ModelExchange")
                data = (text[:start] + text[text.index("/>", start) + 2:]).encode()
            dst.writestr(item, data)
    with pytest.raises(ModelError, match="no Model Exchange interface .Co-Simulation only."):
        FmuMePlant(tmp_path / "cs.fmu")
    with open_fmu_plant(tmp_path / "cs.fmu") as plant:
        assert type(plant) is FmuPlant


# --- run-time errors -------------------------------------------------------------------------

@pytest.mark.parametrize("solver", ["rk4", "cvode"])
def test_a_failing_fmu_gives_a_one_line_run_error_and_needs_a_reset(bicycle, solver):
    # ME fails once time passes fail_at_time: in the interval [0.50, 0.51] here.
    with FmuMePlant(bicycle[3], {"fail_at_time": 0.505}, solver=solver) as plant:
        plant.reset()
        u = np.array([0.01])
        with pytest.raises(RunError) as info:
            for k in range(100):
                plant.set_inputs(u)
                plant.do_step(k * DT, DT)
        message = str(info.value)
        assert "\n" not in message and str(bicycle[3]) in message
        assert "fmi3GetContinuousStateDerivatives" in message and "injected failure" in message
        assert k == 50
        with pytest.raises(RunError, match="failed earlier .*reset it"):
            plant.do_step(k * DT, DT)
        plant.reset()
        plant.do_step(0.0, DT)
        assert np.all(np.isfinite(plant.get_outputs()))


def test_stepping_with_a_gap_is_refused(bicycle):
    with FmuMePlant(bicycle[2]) as plant:
        plant.do_step(0.0, DT)
        with pytest.raises(RunError, match="the plant is at t = 0.01"):
            plant.do_step(0.5, DT)


# --- events: the bouncing ball ---------------------------------------------------------------

def _bounce_times(h0: float, g: float, e: float, v_min: float, t_push: float, push: float,
                  t_stop: float) -> list[float]:
    """Analytic impact times: parabolic flights, v := -e v at h = 0 (rest below v_min), and
    v := v + push at t_push (from rest, a new flight from the ground)."""
    t, h, v, resting, pushed, impacts = 0.0, h0, 0.0, False, t_push < 0, []
    while t < t_stop:
        if resting:
            if pushed:
                break
            t, h, v, resting, pushed = t_push, 0.0, push, False, True
            continue
        tau = (v + math.sqrt(v * v + 2.0 * g * h)) / g
        if not pushed and t + tau > t_push:
            d = t_push - t
            h, v, t, pushed = h + v * d - 0.5 * g * d * d, v - g * d + push, t_push, True
            continue
        t += tau
        impacts.append(t)
        h, v = 0.0, -e * (v - g * tau)
        if v < v_min:
            resting, v = True, 0.0
    return [x for x in impacts if x <= t_stop]


def _drop(path: Path, settings: MeSolverSettings, seconds: float = 4.0,
          **parameters: float) -> FmuMePlant:
    plant = FmuMePlant(path, {**BALL, **parameters}, inputs=(), outputs=BALL_OUTPUTS,
                       settings=settings)
    plant.reset()
    for k in range(round(seconds / DT)):
        plant.do_step(k * DT, DT)
    return plant


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("settings, tolerance", [
    (MeSolverSettings(), 1e-9),
    (MeSolverSettings(solver="cvode", rtol=1e-8), 1e-6),
    (MeSolverSettings(solver="cvode", rtol=1e-8, method="adams"), 1e-6),
])
def test_state_and_time_events_at_the_analytic_times(ball, version, settings, tolerance):
    expected = _bounce_times(1.0, **BALL, t_stop=4.0)
    assert len(expected) >= 8 and any(t > BALL["t_push"] for t in expected)
    with _drop(ball[version], settings) as plant:
        bounces = [t for t, kind in plant.event_log if kind == "state"]
        assert [t for t, kind in plant.event_log if kind == "time"] == [BALL["t_push"]]
        h, v, count, _, _ = plant.get_outputs()
    assert len(bounces) == len(expected) == count
    np.testing.assert_allclose(bounces, expected, rtol=0, atol=tolerance)
    assert h == 0.0 and v == 0.0  # at rest again after the push


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("solver, every, tolerance", [("rk4", 7, 1e-9), ("cvode", 20, 1e-5)])
def test_step_events_are_served(ball, version, solver, every, tolerance):
    """Each step event is an event iteration and a restart: RK4 is unaffected (exact for the
    ball), CVODE restarts at order 1 and loses some accuracy (measured 3.5e-6 s at every 20th
    step with BDF; 3.6e-4 s at every 7th)."""
    settings = MeSolverSettings(solver=solver, rtol=1e-8)
    with _drop(ball[version], settings, step_event_every=every) as plant:
        _, _, count, requested, served = plant.get_outputs()
        bounces = [t for t, kind in plant.event_log if kind == "state"]
        assert plant.events["step"] <= requested  # some coincide with a bounce's event
    assert requested > 10 and served == requested
    expected = _bounce_times(1.0, **BALL, t_stop=4.0)
    assert count == len(expected)
    np.testing.assert_allclose(bounces, expected, rtol=0, atol=tolerance)


def test_the_ball_really_checks_the_calling_sequence(ball, tmp_path):
    """What makes the ball tests meaningful: it refuses calls out of sequence."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Model

    md = fmpy.read_model_description(str(ball[2]))
    model = FMU2Model(guid=md.guid, unzipDirectory=extract(str(ball[2]), str(tmp_path / "x")),
                      modelIdentifier="bouncing_ball")
    model.instantiate()
    try:
        model.setupExperiment(startTime=0.0)
        model.enterInitializationMode()
        model.exitInitializationMode()  # now in event mode
        states = (ctypes.c_double * 2)(1.0, 0.0)
        set_states = model._functions["fmi2SetContinuousStates"]
        assert set_states(model.component, states, 2) == 3  # not allowed in event mode
        model.newDiscreteStates()
        model.enterContinuousTimeMode()
        model.setTime(0.5)
        model.completedIntegratorStep()
        assert model._functions["fmi2SetTime"](model.component, 0.25) == 3  # back in time
    finally:
        model.freeInstance()
