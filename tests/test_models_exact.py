"""The Python twins against closed-form motion, not against a copy of their C code.

A kinematic bicycle at constant speed v and wheel angle delta turns at omega = v / l tan
delta on a circle of radius v / omega: from (x0, y0, theta0) its state at t is
theta0 + omega t, x0 + R (sin theta - sin theta0), y0 - R (cos theta - cos theta0). RK4 at
1 ms is exact to ~1e-13 here. The lead car's braking and lane change are closed forms too.
"""

import math

import numpy as np
import pytest

from models.dynamic_single_track import DynamicSingleTrack, DynamicSingleTrackParameters
from models.kinematic_bicycle import BicycleParameters, KinematicBicycle
from models.lead_vehicle import LeadVehicle
from models.steering_actuator import SteeringActuatorParameters, SteeringActuatorTwin
from models.stepping import MAX_SUBSTEPS, check_step, substeps
from testbench.assembly.plants import load_plant
from testbench.core.blocks import Plant
from testbench.core.errors import RunError, ScenarioError
from testbench.fmi.build import find_c_compiler


def _drive(plant, delta, steps, dt=0.01):
    plant.reset()
    plant.set_inputs(np.array([delta]))
    for k in range(steps):
        plant.do_step(k * dt, dt)
    return plant.get_outputs()


@pytest.mark.parametrize("x0, y0, theta0, delta", [
    (0.0, 2.5, 0.0, 0.05), (-3.0, 2.5, 0.1, 0.05), (10.0, -1.0, -0.4, -0.2), (0.0, 0.0, 3.0, 0.3),
])
def test_the_bicycle_drives_the_circle_from_its_initial_pose(x0, y0, theta0, delta):
    v, l = 30.0, 4.7
    plant = KinematicBicycle({"v": v, "l": l, "x0": x0, "y0": y0, "theta0": theta0})
    x, y, theta = _drive(plant, delta, 200)  # 2 s
    omega = v / l * math.tan(delta)
    R, th = v / omega, theta0 + omega * 2.0
    assert theta == pytest.approx(th, abs=1e-12)
    assert x == pytest.approx(x0 + R * (math.sin(th) - math.sin(theta0)), abs=1e-9)
    assert y == pytest.approx(y0 - R * (math.cos(th) - math.cos(theta0)), abs=1e-9)
    assert plant.time == pytest.approx(2.0)


def test_straight_ahead_along_the_initial_heading_and_back_to_the_start_on_reset():
    plant = KinematicBicycle({"v": 20.0, "x0": 1.0, "y0": 2.0, "theta0": 0.3})
    x, y, theta = _drive(plant, 0.0, 50)
    assert (x, y, theta) == pytest.approx((1.0 + 10 * math.cos(0.3), 2.0 + 10 * math.sin(0.3), 0.3),
                                          abs=1e-12)
    plant.reset()
    assert plant.get_outputs().tolist() == [1.0, 2.0, 0.3] and plant.delta == 0.0
    assert plant.parameters["theta0"] == 0.3


def test_a_coarse_integration_step_is_less_exact_and_a_fine_one_is_not_worse():
    def error(h):
        plant = KinematicBicycle({"integration_step": h, "theta0": 0.2})
        x, y, _ = _drive(plant, 0.3, 10, dt=0.1)
        omega = 30.0 / 4.7 * math.tan(0.3)
        R = 30.0 / omega
        return abs(x - R * (math.sin(0.2 + omega) - math.sin(0.2)))
    assert error(0.1) > 1e-6 > 1e-9 > error(0.001)


def test_substeps_split_a_step_into_equal_pieces_no_longer_than_h():
    assert substeps("p", 0.0, 0.01, 0.001) == 10
    assert substeps("p", 0.0, 0.0105, 0.001) == 11
    assert substeps("p", 0.0, 0.001, 0.01) == 1
    assert substeps("p", 0.0, 0.03, 0.01) == 3  # 0.03 / 0.01 = 2.9999999999999996
    with pytest.raises(RunError) as caught:
        substeps("p", 1.5, 1.0, 1e-8)
    assert str(caught.value) == (f"p: step at t = 1.5 s: step 1 needs more than {MAX_SUBSTEPS} "
                                 "substeps of integration_step=1e-08")
    assert substeps("p", 0.0, MAX_SUBSTEPS * 1e-3, 1e-3) == MAX_SUBSTEPS


@pytest.mark.parametrize("t, dt", [(0.0, 0.0), (0.0, -0.01), (0.0, math.nan), (math.inf, 0.01),
                                   (0.0, math.inf)])
def test_a_step_that_is_not_finite_and_positive_is_refused(t, dt):
    with pytest.raises(RunError, match=rf"^p: step at t = .* s: communication step {dt} must be "
                                       "finite and > 0$"):
        check_step("p", t, dt, -1.0)


def test_an_injected_failure_starts_at_its_time():
    check_step("p", 0.99, 0.01, 1.0)
    check_step("p", 5.0, 0.01, -1.0)
    with pytest.raises(RunError) as caught:
        check_step("p", 1.0, 0.01, 1.0)
    assert str(caught.value) == "p: step failed at t = 1 s: injected failure (fail_at_time=1)"
    check_step("p", 0.0, 0.01, -0.5)  # negative: never
    with pytest.raises(RunError, match="injected failure"):
        check_step("p", 0.0, 0.01, 0.0)
    plant = KinematicBicycle({"fail_at_time": 0.02})
    plant.do_step(0.0, 0.01)
    plant.do_step(0.01, 0.01)
    with pytest.raises(RunError, match="plant: step failed at t = 0.02 s: injected failure"):
        plant.do_step(0.02, 0.01)


def test_a_state_that_becomes_infinite_is_a_run_error_naming_it():
    plant = KinematicBicycle({"v": 1e308})  # the RK4 sum of the x rates overflows
    plant.set_inputs(np.array([0.0]))
    with pytest.raises(RunError, match=r"^plant: step failed at t = 0 s: state became non-finite "
                                       r"\(x=inf, y=2.5, theta=0, delta=0\)$"):
        plant.do_step(0.0, 0.01)


@pytest.mark.parametrize("values, words", [
    ({"v": math.nan}, "p (kinematic-bicycle): parameter v must be finite, got nan"),
    ({"theta0": math.inf}, "parameter theta0 must be finite, got inf"),
    ({"x0": -math.inf}, "parameter x0 must be finite, got -inf"),
    ({"y0": math.nan}, "parameter y0 must be finite, got nan"),
    ({"l": 0.0}, "parameter l must be a finite length > 0, got 0.0"),
    ({"l": math.inf}, "parameter l must be a finite length > 0, got inf"),
    ({"integration_step": 0.0}, "parameter integration_step must be finite and > 0, got 0.0"),
    ({"integration_step": math.nan}, "parameter integration_step must be finite and > 0"),
    ({"fail_at_time": math.nan}, "parameter fail_at_time must not be NaN"),
])
def test_bad_bicycle_parameters_name_the_parameter(values, words):
    with pytest.raises(ScenarioError) as caught:
        KinematicBicycle(values, name="p")
    assert words in str(caught.value)


def _lead_at(lead, t):
    lead.reset()
    lead.do_step(0.0, t)
    return lead.get_outputs().tolist()


def test_the_lead_car_brakes_to_its_minimum_speed_in_closed_form():
    lead = LeadVehicle(x0=50.0, v=20.0, brake_at=2.0, decel=4.0, min_speed=8.0)
    assert lead.get_outputs().tolist() == [50.0, 2.5, 20.0]
    assert _lead_at(lead, 2.0) == [90.0, 2.5, 20.0]  # braking starts after t = 2
    # 1 s of braking: 90 + 20 - 2 = 108 at 16 m/s
    assert _lead_at(lead, 3.0) == pytest.approx([108.0, 2.5, 16.0])
    # at 8 m/s after 3 s (t = 5): 90 + 60 - 18 = 132, then 8 m/s: 2 s later 148
    assert _lead_at(lead, 7.0) == pytest.approx([148.0, 2.5, 8.0])
    slow = LeadVehicle(v=5.0, brake_at=0.0, decel=4.0, min_speed=8.0)  # slower already
    assert _lead_at(slow, 1.0) == [55.0, 2.5, 5.0]


def test_the_lead_car_changes_lane_on_a_half_cosine():
    lead = LeadVehicle(x0=0.0, v=10.0, lane_change_at=1.0, lane_change_y=7.5,
                       lane_change_duration=2.0)
    assert _lead_at(lead, 1.0) == [10.0, 2.5, 10.0]
    assert _lead_at(lead, 1.5)[1] == pytest.approx(2.5 + 5.0 * 0.5 * (1 - math.cos(math.pi / 4)))
    assert _lead_at(lead, 2.0)[1] == pytest.approx(5.0)
    assert _lead_at(lead, 3.0)[1] == pytest.approx(7.5)
    assert _lead_at(lead, 9.0) == pytest.approx([90.0, 7.5, 10.0])


def test_lead_parameters_are_checked_by_name():
    with pytest.raises(ScenarioError, match=r"^lead \(lead-vehicle\): parameter v must be finite"):
        LeadVehicle(v=math.inf)
    with pytest.raises(ScenarioError, match="y0"):
        LeadVehicle(y0=math.nan)
    with pytest.raises(ScenarioError, match="x0"):
        LeadVehicle.from_parameters({"x0": math.nan}, 0.01)
    lead = LeadVehicle.from_parameters({"x0": 30, "v": 15}, 0.02, "car")
    assert (lead.name, lead.period, _lead_at(lead, 2.0)) == ("car", 0.02, [60.0, 2.5, 15.0])
    with pytest.raises(ScenarioError, match="car"):
        LeadVehicle.from_parameters({"speed": 1.0}, 0.01, "car")


# -- the steering actuator (model.c and its twin) against hand-computed responses ---------

def _actuator(prefer, **parameters):
    if prefer == "fmu" and find_c_compiler() is None:
        pytest.skip("needs a C compiler")
    return load_plant("steering-actuator", parameters, period=0.01, prefer=prefer, name="act")


def _wheel(plant, commands, dt=0.01):
    """The wheel angle after each step of the command sequence."""
    plant.reset()
    out = []
    for k, u in enumerate(commands):
        plant.set_inputs(np.array([u]))
        plant.do_step(k * dt, dt)
        out.append(float(plant.get_outputs()[0]))
    return np.array(out)


BOTH = pytest.mark.parametrize("prefer", ["fmu", "python"])


@BOTH
def test_the_actuator_lag_is_the_exact_first_order_step_response(prefer):
    # w(t) = u + (y0 - u) exp(-t / tau) for u held from t = 0, sampled at every step
    plant = _actuator(prefer, tau=0.08, y0=0.05)
    assert plant.get_outputs().tolist() == [0.05]
    t = 0.01 * np.arange(1, 51)
    np.testing.assert_allclose(_wheel(plant, [0.2] * 50), 0.2 + (0.05 - 0.2) * np.exp(-t / 0.08),
                               rtol=0, atol=1e-14)
    # then the command reverses: the response starts from where the wheel is
    w = _wheel(plant, [0.2] * 20 + [-0.1] * 30)
    w20 = 0.2 + (0.05 - 0.2) * math.exp(-0.2 / 0.08)
    np.testing.assert_allclose(w[20:], -0.1 + (w20 + 0.1) * np.exp(-t[:30] / 0.08), atol=1e-14)


@BOTH
def test_the_actuator_rate_limit_ramps_at_rate_max_both_ways(prefer):
    plant = _actuator(prefer, rate_max=0.5, y0=0.1)
    w = _wheel(plant, [0.2] * 30 + [-0.05] * 40)
    # up at 0.5 rad/s (0.005 a step) from 0.1: 0.2 after 20 steps, then held
    np.testing.assert_allclose(w[:20], 0.1 + 0.005 * np.arange(1, 21), atol=1e-15)
    np.testing.assert_allclose(w[20:30], 0.2, atol=1e-15)
    # down to -0.05: 0.25 rad at 0.005 a step = 50 steps, still ramping after 40
    np.testing.assert_allclose(w[30:], 0.2 - 0.005 * np.arange(1, 41), atol=1e-14)


@BOTH
def test_the_actuator_saturates_at_its_end_stops(prefer):
    plant = _actuator(prefer, y_max=0.1, tau=0.05)
    w = _wheel(plant, [0.4] * 100 + [-0.4] * 100)
    assert w[99] == pytest.approx(0.1 * (1 - math.exp(-1.0 / 0.05)), abs=1e-15)
    assert w[-1] == pytest.approx(-0.1, abs=1e-9) and w.max() <= 0.1 and w.min() >= -0.1
    # rate limit, saturation and lag in that order: r ramps to the clamped 0.1, w lags r
    plant = _actuator(prefer, y_max=0.1, rate_max=2.0, tau=0.03)
    w = _wheel(plant, [0.5] * 3)
    a = math.exp(-0.01 / 0.03)
    w1 = 0.02 * (1 - a)
    w2 = 0.04 + (w1 - 0.04) * a
    assert w.tolist() == pytest.approx([w1, w2, 0.06 + (w2 - 0.06) * a], abs=1e-16)


@BOTH
def test_a_pure_saturation_passes_the_command_through_at_once(prefer):
    plant = _actuator(prefer, y_max=0.3)
    plant.reset()
    plant.set_inputs(np.array([0.2]))
    assert plant.get_outputs().tolist() == [0.2]  # before any step: direct feedthrough
    plant.set_inputs(np.array([-0.7]))
    assert plant.get_outputs().tolist() == [-0.3]
    plant.do_step(0.0, 0.01)
    assert plant.get_outputs().tolist() == [-0.3]
    if prefer == "python":
        assert plant.feedthrough == {"y": ("u",)}
        assert _actuator(prefer, tau=0.1).feedthrough == {}
        assert _actuator(prefer, rate_max=1.0).feedthrough == {}
        assert _actuator(prefer).feedthrough == {"y": ("u",)}


def test_the_actuator_twin_is_a_plant_named_and_checked_as_its_fmu():
    twin = _actuator("python", tau=0.1)
    assert isinstance(twin, SteeringActuatorTwin) and isinstance(twin, Plant)
    assert (twin.name, twin.period, twin.inputs, twin.outputs) == ("act", 0.01, ("u",), ("y",))
    default = SteeringActuatorTwin()
    assert (default.name, default.period) == ("actuator", 0.01)
    assert default.params == SteeringActuatorParameters(0.0, math.inf, math.inf, 0.0)
    assert SteeringActuatorParameters.from_mapping(None).y0 == 0.0
    assert SteeringActuatorTwin.from_parameters(None, 0.02).name == "actuator"
    with pytest.raises(ScenarioError) as caught:
        SteeringActuatorParameters.from_mapping({"speed": 1.0})
    assert str(caught.value).startswith("steering-actuator: unknown parameter 'speed'")
    # reset forgets the command: without a new one the wheel stays where it starts
    twin.set_inputs(np.array([0.3]))
    twin.do_step(0.0, 0.01)
    twin.reset()
    twin.do_step(0.0, 0.01)
    assert twin.get_outputs().tolist() == [0.0]
    saturation = SteeringActuatorTwin({"y_max": 0.5})
    saturation.set_inputs(np.array([0.3]))
    saturation.reset()
    assert saturation.get_outputs().tolist() == [0.0]
    twin.set_inputs(np.array([math.nan]))
    with pytest.raises(RunError) as caught:
        twin.do_step(0.25, 0.01)
    assert str(caught.value) == "act: doStep at t=0.25: input u must be finite, got nan"
    twin.close()


@pytest.mark.parametrize("values, message", [
    ({"tau": -1}, "parameter tau must be a finite time >= 0, got -1.0"),
    ({"tau": math.inf}, "parameter tau must be a finite time >= 0, got inf"),
    ({"rate_max": 0}, "parameter rate_max must be > 0 (inf: no limit), got 0.0"),
    ({"rate_max": math.nan}, "parameter rate_max must be > 0 (inf: no limit), got nan"),
    ({"y_max": -0.1}, "parameter y_max must be > 0 (inf: no limit), got -0.1"),
    ({"y_max": 0.0}, "parameter y_max must be > 0 (inf: no limit), got 0.0"),
    ({"y_max": math.nan}, "parameter y_max must be > 0 (inf: no limit), got nan"),
    ({"y0": 2, "y_max": 1}, "parameter y0 must be finite and within +-y_max, got 2.0"),
    ({"y0": -2, "y_max": 1}, "parameter y0 must be finite and within +-y_max, got -2.0"),
    ({"y0": math.inf}, "parameter y0 must be finite and within +-y_max, got inf"),
    ({"foo": 1}, "unknown parameter 'foo'; known parameters: tau, rate_max, y_max, y0"),
])
def test_bad_actuator_parameters_are_one_line_naming_the_parameter(values, message):
    with pytest.raises(ScenarioError) as caught:
        SteeringActuatorTwin(values, name="act")
    assert str(caught.value) == f"act (steering-actuator): {message}"
    # the edges are allowed: tau = 0, y0 = +-y_max
    SteeringActuatorTwin({"tau": 0.0, "y0": -1.0, "y_max": 1.0})


# -- what the model registry builds: names, periods, parameters, time ------------------------

@pytest.mark.parametrize("cls, model", [(KinematicBicycle, "kinematic-bicycle"),
                                        (DynamicSingleTrack, "dynamic-single-track")])
def test_the_registry_constructor_keeps_name_period_and_parameters(cls, model):
    plant = cls.from_parameters({"v": 12.0, "x0": 3.0}, 0.02, "ego")
    assert (plant.name, plant.period, plant.params.v, plant.params.x0) == ("ego", 0.02, 12.0, 3.0)
    assert plant.time == 0.0
    plant.set_inputs(np.array([0.0]))
    plant.do_step(0.0, 0.02)
    assert plant.time == pytest.approx(0.02) and plant.get_outputs()[0] == pytest.approx(3.24)
    plant.set_inputs(np.array([0.2]))
    plant.reset()
    assert plant.time == 0.0 and plant.get_outputs()[0] == 3.0
    plant.do_step(0.0, 0.02)  # reset forgets the wheel angle: straight ahead
    assert plant.get_outputs()[1:3].tolist() == [2.5, 0.0]
    plant.reset()
    with pytest.raises(ScenarioError, match=rf"^ego \({model}\): unknown parameter 'speed'"):
        cls.from_parameters({"speed": 1.0}, 0.02, "ego")
    # a step needing too many substeps, and an injected failure, name the plant and the time
    fine = cls.from_parameters({"integration_step": 1e-8}, 0.02, "ego")
    fine.set_inputs(np.array([0.0]))
    with pytest.raises(RunError) as caught:
        fine.do_step(1.5, 1.0)
    assert str(caught.value) == (f"ego: step at t = 1.5 s: step 1 needs more than {MAX_SUBSTEPS} "
                                 "substeps of integration_step=1e-08")
    failing = cls.from_parameters({"fail_at_time": 0.0}, 0.02, "ego")
    with pytest.raises(RunError) as caught:
        failing.do_step(0.5, 0.02)
    assert str(caught.value) == "ego: step failed at t = 0.5 s: injected failure (fail_at_time=0)"


def test_parameter_tables_name_their_model_by_default():
    with pytest.raises(ScenarioError) as caught:
        BicycleParameters.from_mapping({"speed": 1.0})
    assert str(caught.value).startswith("kinematic-bicycle: unknown parameter 'speed'")
    with pytest.raises(ScenarioError) as caught:
        DynamicSingleTrackParameters.from_mapping({"speed": 1.0})
    assert str(caught.value).startswith("dynamic-single-track: unknown parameter 'speed'")
    assert LeadVehicle.from_parameters(None, 0.01).name == "lead"
    assert KinematicBicycle().name == "plant" and DynamicSingleTrack().name == "plant"
    with pytest.raises(ScenarioError) as caught:
        DynamicSingleTrackParameters.from_mapping({"m": 0.0})
    assert str(caught.value) == "dynamic-single-track: parameter m must be finite and > 0, got 0.0"
    with pytest.raises(ScenarioError) as caught:
        BicycleParameters.from_mapping({"l": 0.0})
    assert str(caught.value) == ("kinematic-bicycle: parameter l must be a finite length > 0, "
                                 "got 0.0")
    # any positive wheelbase is a bicycle (a model car's 0.3 m too)
    assert KinematicBicycle({"l": 0.3}).params.l == 0.3


def test_a_dynamic_state_that_becomes_infinite_is_a_run_error_and_is_not_kept():
    plant = DynamicSingleTrack({"v": 1e308}, name="ego")  # x overflows in the first step
    plant.set_inputs(np.array([0.1]))
    before = plant.get_outputs().tolist()
    with pytest.raises(RunError, match=r"^ego: step failed at t = 0.5 s: state became non-finite "
                                       r"\(x=inf, y=2.5, theta=\S+, beta=\S+, r=\S+, "
                                       r"delta=0.1\)$"):
        plant.do_step(0.5, 0.01)
    assert plant.get_outputs().tolist() == before and plant.time == 0.0


def test_the_lead_cars_outputs_for_many_steps_at_once_are_its_steps_bit_for_bit():
    lead = LeadVehicle(x0=10.0, v=20.0, y0=2.5, brake_at=1.0, decel=4.0, min_speed=8.0,
                       lane_change_at=0.5, lane_change_y=6.5, lane_change_duration=2.0)
    dt = 0.01
    starts = dt * np.arange(600)
    rows = lead.outputs_after_steps(starts, dt)
    stepped = []
    for t in starts:
        lead.do_step(float(t), dt)
        stepped.append(lead.get_outputs())
    np.testing.assert_array_equal(rows, np.array(stepped))
    # braking from any time, and already at the minimum speed (braking does nothing), to the bit
    for min_speed in (8.0, 20.0):
        other = LeadVehicle(x0=50.0, v=20.0, brake_at=0.37, decel=4.0, min_speed=min_speed)
        stepped = []
        for t in starts:
            other.do_step(float(t), dt)
            stepped.append(other.get_outputs())
        np.testing.assert_array_equal(other.outputs_after_steps(starts, dt), np.array(stepped))
    # and the closed form: at t = 2 (1 s braking) x = 10 + 20 + 20 - 2, v = 16; half-way
    # through the lane change at t = 1.5: y = 4.5; from t = 4 on 8 m/s, 3.5 s later 6.5
    at = {round(float(t + dt), 6): r for t, r in zip(starts, rows)}
    assert at[2.0].tolist() == pytest.approx([48.0, 2.5 + 4.0 * 0.5 * (1 - math.cos(0.75 * math.pi)),
                                              16.0])
    assert at[1.5][1] == pytest.approx(4.5)
    assert at[6.0].tolist() == pytest.approx([10 + 20 + 20 * 3 - 0.5 * 4 * 9 + 8 * 2, 6.5, 8.0])
    # no braking below the minimum speed, none before brake_at, none without it
    assert LeadVehicle(v=5.0, brake_at=0.0, decel=4.0, min_speed=8.0).outputs_after_steps(
        np.array([0.0, 1.0]), 1.0).tolist() == [[55.0, 2.5, 5.0], [60.0, 2.5, 5.0]]
    plain = LeadVehicle(x0=0.0, v=10.0, y0=1.0).outputs_after_steps(np.array([0.0, 0.5]), 0.5)
    assert plain.tolist() == [[5.0, 1.0, 10.0], [10.0, 1.0, 10.0]]
    early = LeadVehicle(x0=0.0, v=10.0, brake_at=5.0, decel=1.0, lane_change_at=5.0,
                        lane_change_y=9.0)
    assert early.outputs_after_steps(np.array([0.0, 4.0]), 1.0).tolist() == [
        [10.0, 2.5, 10.0], [50.0, 2.5, 10.0]]


def test_the_lead_cars_outputs_at_once_are_none_where_a_step_would_raise():
    assert LeadVehicle(brake_at=1.0, decel=0.0).outputs_after_steps(np.array([0.0, 1.0]), 0.5) \
        is None
    assert LeadVehicle(lane_change_at=0.5, lane_change_duration=0.0).outputs_after_steps(
        np.array([0.0, 1.0]), 0.5) is None
    # before the event the zero duration or deceleration does not matter
    ok = LeadVehicle(brake_at=5.0, decel=0.0, lane_change_at=5.0, lane_change_duration=0.0)
    assert ok.outputs_after_steps(np.array([0.0]), 1.0).tolist() == [[70.0, 2.5, 20.0]]


@pytest.mark.parametrize("values, message", [
    *[({name: math.inf}, f"parameter {name} must be finite, got inf")
      for name in ("v", "E", "x0", "y0", "psi0")],
    *[({name: bad}, f"parameter {name} must be finite and > 0, got {float(bad)}")
      for name in ("m", "Iz", "lf", "lr", "B", "C", "g", "integration_step")
      for bad in (0.0, math.nan)],
    ({"mu": -0.1}, "parameter mu must be finite and >= 0, got -0.1"),
    ({"mu": math.inf}, "parameter mu must be finite and >= 0, got inf"),
    ({"v_kinematic": -1.0}, "parameter v_kinematic must be finite and >= 0, got -1.0"),
    ({"v_kinematic": math.nan}, "parameter v_kinematic must be finite and >= 0, got nan"),
    ({"v": 0.0, "v_kinematic": 0.0}, "parameter v = 0 with v_kinematic = 0: the tyre equations "
     "divide by v; use v_kinematic > 0 (the kinematic model below it)"),
    ({"fail_at_time": math.nan}, "parameter fail_at_time must not be NaN"),
])
def test_bad_dynamic_parameters_are_one_line_naming_the_parameter(values, message):
    with pytest.raises(ScenarioError) as caught:
        DynamicSingleTrack(values, name="ego")
    assert str(caught.value) == f"ego (dynamic-single-track): {message}"


def test_the_edges_of_the_dynamic_parameters_are_accepted():
    plant = DynamicSingleTrack({"mu": 0.0, "v_kinematic": 0.0, "v": 5.0, "fail_at_time": -1.0})
    assert plant.params.mu == 0.0 and not plant.params.kinematic
    assert DynamicSingleTrack({"v": 0.0}).params.kinematic  # v below v_kinematic = 1
    assert DynamicSingleTrack({"v": 1.0}).params.kinematic is False  # v = v_kinematic: tyres


def test_the_lead_cars_defaults_and_its_checks_word_for_word():
    lead = LeadVehicle()
    assert (lead.x0, lead.y0, lead.v, lead.period, lead.name) == (50.0, 2.5, 20.0, 0.01, "lead")
    assert (lead.brake_at, lead.decel, lead.min_speed) == (None, 0.0, 0.0)
    assert (lead.lane_change_at, lead.lane_change_y, lead.lane_change_duration) == (None, 2.5, 1.0)
    for key in ("x0", "y0", "v"):
        with pytest.raises(ScenarioError) as caught:
            LeadVehicle(**{key: math.nan}, name="car")
        assert str(caught.value) == f"car (lead-vehicle): parameter {key} must be finite, got nan"
