"""The plant binding, exactly: each scenario role reaches the right plant variable with the
right value, each refusal is the exact line a user reads, and the FMI functions are the
standard's, called on real compiled FMUs.

The FMUs are real: the foreign C vehicle of ``tests/foreign_vehicle.py`` (speed, wheelbase
and integration_step parameters, pos_x/pos_y/yaw outputs whose start values may be set,
input steer; FMI 2 and 3), copies of it whose model description renames one variable (what
another exporter calls it), the VanDerPol reference FMU (no inputs), the built-in bicycle and
the bouncing ball of ``tests/fmus``. The truths are the FMI standard's function names and
signatures, the FMUs' model descriptions and eq. (2a-c) of the study.
"""

from __future__ import annotations

import ctypes
import math
import subprocess
import zipfile
from pathlib import Path

import fmpy
import pytest
from fmpy.fmi2 import FMU2Model, fmi2EventInfo
from fmpy.fmi3 import FMU3Model

import reference_fmus
from fmu_corpus import rewrite
from foreign_vehicle import c_vehicle_fmu
from testbench.assembly.plant_roles import (
    GUESSES, PlantBinding, RoleValue, bind_roles, controller_roles, role_summary,
)
from testbench.config.scenario import load_scenario, scenario_from_dict
from testbench.core.errors import ScenarioError
from testbench.fmi import build as fmu_build
from testbench.fmi.binding import FmiBinding, discrete_update_arguments, status_name
from testbench.fmi.build import cached_fmu, find_c_compiler

SIGNALS = {"x": "pos_x", "y": "pos_y", "theta": "yaw", "delta": "steer"}
BALL_DIR = Path(__file__).parent / "fmus" / "bouncing_ball"
SRC = "mine.toml"

needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")


def bound(plant: dict) -> PlantBinding:
    return bind_roles(scenario_from_dict({"plant": plant}, SRC))


def refusal(plant: dict) -> str:
    with pytest.raises(ScenarioError) as caught:
        bound(plant)
    return str(caught.value)


# --- a built-in model takes the roles by their own names ------------------------------------

def test_a_built_in_model_gets_each_role_set_or_its_own_default():
    b = bound({"v": 25.0, "theta0": 0.1, "integration_step": 0.002})
    assert b.parameters == {"v": 25.0, "theta0": 0.1, "integration_step": 0.002}
    assert b.signal_map == {}
    # kinematic-bicycle's own defaults: l 4.7 m, x0 0, y0 2.5 m (models.BicycleParameters)
    assert b.roles == {"v": RoleValue(25.0, "v", "parameter"),
                       "l": RoleValue(4.7, "l", "parameter, default"),
                       "x0": RoleValue(0.0, "x0", "parameter, default"),
                       "y0": RoleValue(2.5, "y0", "parameter, default"),
                       "theta0": RoleValue(0.1, "theta0", "parameter")}


def test_a_built_in_role_renamed_or_declared_not_applicable():
    """The dynamic single track calls its heading psi0 and has no wheelbase parameter."""
    b = bound({"model": "dynamic-single-track", "theta0": 0.2, "l": 3.0, "v": 20.0,
               "map": {"theta0": "psi0", "v": "none", "delta": "steer"}})
    assert b.parameters == {"psi0": 0.2, "l": 3.0}
    assert b.signal_map == {"delta": "steer"}
    assert b.roles == {"v": RoleValue(None, None, "not applicable"),
                       "l": RoleValue(None, None, "not taken by dynamic-single-track"),
                       "x0": RoleValue(0.0, "x0", "parameter, default"),
                       "y0": RoleValue(2.5, "y0", "parameter, default"),
                       "theta0": RoleValue(0.2, "psi0", "parameter")}
    plain = bound({"model": "dynamic-single-track"})
    assert plain.roles["theta0"] == RoleValue(None, None, "not set")
    assert plain.roles["v"] == RoleValue(30.0, "v", "parameter, default")
    assert bound({"model": "dynamic-single-track", "map": {"theta0": "psi0"}}).roles[
        "theta0"] == RoleValue(0.0, "psi0", "parameter, default")
    # a role the model ignores, mapped to a parameter it has, is passed on
    assert bound({"model": "dynamic-single-track", "l": 2.5, "map": {"l": "lf"}}).roles[
        "l"] == RoleValue(2.5, "lf", "parameter")


def test_a_built_in_role_mapped_to_no_parameter_is_refused():
    assert refusal({"map": {"l": "wheelbase"}}) == (
        f"{SRC}: kinematic-bicycle: role 'l' (wheelbase) is mapped to 'wheelbase', which is not "
        f"a parameter of the model; its parameters: v, l, x0, y0, theta0, integration_step, "
        f"fail_at_time; write --map l=<parameter> or --map l=none")


def test_a_built_in_parameter_set_twice_is_refused():
    assert refusal({"v": 30.0, "l": 4.7, "map": {"v": "l"}}) == (
        f"{SRC}: kinematic-bicycle: plant.v and plant.l both set parameter 'l'; set it once")
    assert refusal({"integration_step": 0.002, "x0": 1.0, "map": {"x0": "integration_step"}}) == (
        f"{SRC}: kinematic-bicycle: plant.integration_step and plant.x0 both set parameter "
        f"'integration_step'; set it once")


# --- an FMU from another tool ---------------------------------------------------------------

@pytest.fixture(scope="module")
def cars(tmp_path_factory) -> dict[int, Path]:
    if find_c_compiler() is None:
        pytest.skip("needs a C compiler")
    root = tmp_path_factory.mktemp("cars")
    return {v: c_vehicle_fmu(root / f"their_car{v}.fmu", v) for v in (2, 3)}


def renamed(car: Path, target: Path, old: str, new: str) -> Path:
    """The car with one variable called otherwise (as another exporter names it)."""
    def edit(text: str) -> str:
        assert text.count(f'name="{old}"') == 1
        return text.replace(f'name="{old}"', f'name="{new}"')
    return rewrite(car, target, edit_xml=edit)


@needs_cc
@pytest.mark.parametrize("version", [2, 3])
def test_an_fmu_gets_each_role_in_the_variable_the_map_or_its_signal_names(cars, version):
    car = str(cars[version])
    b = bound({"model": car, "v": 30.0, "l": 4.7, "y0": 2.5,
               "map": {**SIGNALS, "v": "speed", "l": "wheelbase"}})
    assert b.parameters == {"speed": 30.0, "wheelbase": 4.7, "pos_y": 2.5}
    assert b.signal_map == SIGNALS
    # x0, theta0: the start values of pos_x and yaw in the model description (0)
    assert b.roles == {"v": RoleValue(30.0, "speed", "parameter"),
                       "l": RoleValue(4.7, "wheelbase", "parameter"),
                       "x0": RoleValue(0.0, "pos_x", "start value, default"),
                       "y0": RoleValue(2.5, "pos_y", "start value"),
                       "theta0": RoleValue(0.0, "yaw", "start value, default")}
    # nothing set: the FMU's own start values (speed 10, wheelbase 2.5)
    b = bound({"model": car, "map": {**SIGNALS, "v": "speed", "l": "wheelbase"}})
    assert b.parameters == {}
    assert b.roles == {"v": RoleValue(10.0, "speed", "parameter, default"),
                       "l": RoleValue(2.5, "wheelbase", "parameter, default"),
                       "x0": RoleValue(0.0, "pos_x", "start value, default"),
                       "y0": RoleValue(0.0, "pos_y", "start value, default"),
                       "theta0": RoleValue(0.0, "yaw", "start value, default")}
    # other parameters go by their own name; a role the FMU lacks, declared so, is dropped
    b = bound({"model": car, "v": 30.0, "l": 4.7, "y0": 2.5, "integration_step": 0.002,
               "map": {**SIGNALS, "v": "speed", "l": "none"}})
    assert b.parameters == {"speed": 30.0, "integration_step": 0.002, "pos_y": 2.5}
    assert b.roles == {"v": RoleValue(30.0, "speed", "parameter"),
                       "l": RoleValue(None, None, "not applicable"),
                       "x0": RoleValue(0.0, "pos_x", "start value, default"),
                       "y0": RoleValue(2.5, "pos_y", "start value"),
                       "theta0": RoleValue(0.0, "yaw", "start value, default")}
    # unset roles the FMU has nowhere: not set
    b = bound({"model": car, "y0": 2.5, "map": {"delta": "steer", "v": "speed", "y": "pos_y"}})
    assert b.roles == {"v": RoleValue(10.0, "speed", "parameter, default"),
                       "l": RoleValue(None, None, "not set"),
                       "x0": RoleValue(None, None, "not set"),
                       "y0": RoleValue(2.5, "pos_y", "start value"),
                       "theta0": RoleValue(None, None, "not set")}


@needs_cc
@pytest.mark.parametrize("start", ["inf", "-INF", "nan"])
def test_a_start_value_that_is_no_finite_number_is_reported_unknown(cars, tmp_path, start):
    car = rewrite(cars[2], tmp_path / "inf.fmu",
                  edit_xml=lambda t: t.replace('name="wheelbase" valueReference="6" '
                                               'causality="parameter" variability="fixed" '
                                               'initial="exact"><Real start="2.5"/>',
                                               'name="wheelbase" valueReference="6" '
                                               'causality="parameter" variability="fixed" '
                                               f'initial="exact"><Real start="{start}"/>'))
    b = bound({"model": str(car), "map": {**SIGNALS, "l": "wheelbase"}})
    assert b.roles["l"] == RoleValue(None, "wheelbase", "parameter, default")


@needs_cc
def test_a_parameter_of_the_roles_own_name_takes_it_without_a_map(cars, tmp_path):
    car = renamed(cars[2], tmp_path / "v.fmu", "speed", "v")
    b = bound({"model": str(car), "v": 25.0, "map": {"delta": "steer"}})
    assert b.parameters == {"v": 25.0}
    assert b.roles["v"] == RoleValue(25.0, "v", "parameter")


@needs_cc
def test_an_output_named_as_the_signal_takes_the_initial_state_as_its_start(cars, tmp_path):
    """pos_y called y: y0 goes to the start of y with no map for either."""
    car = renamed(cars[2], tmp_path / "y.fmu", "pos_y", "y")
    b = bound({"model": str(car), "y0": 3.0,
               "map": {"x": "pos_x", "theta": "yaw", "delta": "steer"}})
    assert b.parameters == {"y": 3.0}
    assert b.roles["y0"] == RoleValue(3.0, "y", "start value")
    assert b.roles["x0"] == RoleValue(0.0, "pos_x", "start value, default")


@needs_cc
def test_a_signal_mapped_to_a_parameter_holds_no_initial_state(cars):
    car = cars[2]
    assert refusal({"model": str(car), "x0": 1.0,
                    "map": {"x": "integration_step", "delta": "steer"}}).startswith(
        f"{SRC}: {car}: the scenario sets plant role x0 (initial x), but the FMU has no "
        f"parameter of that name (nor a start value of the variable of signal x that may be "
        f"set); ")


@needs_cc
@pytest.mark.parametrize("version", [2, 3])
def test_roles_the_fmu_cannot_take_are_refused_with_the_map_to_write(cars, version):
    car = cars[version]
    # no map at all: an FMU with an input is a vehicle to bind, not a free-running model
    assert refusal({"model": str(car), "v": 30.0}).startswith(
        f"{SRC}: {car}: the scenario sets plant role v (speed), but the FMU has no parameter "
        f"of that name; ")
    assert refusal({"model": str(car), "v": 30.0, "l": 4.7, "map": SIGNALS}) == (
        f"{SRC}: {car}: the scenario sets plant roles v (speed), l (wheelbase), but the FMU has "
        f"no parameter of that name; its parameters: speed, wheelbase, integration_step; start "
        f"values it lets be set: pos_x, pos_y, yaw; write --map v=speed --map l=wheelbase "
        f"([plant.map] in a scenario), or --map ROLE=none for a role the FMU does not have")
    # the initial state, signals not mapped: no variable y or x to take the start value
    assert refusal({"model": str(car), "x0": 1.0, "y0": 2.5, "map": {"delta": "steer"}}) == (
        f"{SRC}: {car}: the scenario sets plant roles x0 (initial x), y0 (initial y), but the "
        f"FMU has no parameter of that name (nor a start value of the variable of signal x, y "
        f"that may be set); its parameters: speed, wheelbase, integration_step; start values "
        f"it lets be set: pos_x, pos_y, yaw; write --map x0=<variable> --map y0=<variable> "
        f"([plant.map] in a scenario), or --map ROLE=none for a role the FMU does not have")
    assert refusal({"model": str(car), "theta0": 0.1, "map": {"delta": "steer"}}).startswith(
        f"{SRC}: {car}: the scenario sets plant role theta0 (initial heading), but the FMU has "
        f"no parameter of that name (nor a start value of the variable of signal theta that "
        f"may be set); ")


@needs_cc
def test_an_fmu_with_no_settable_start_values_says_none(cars, tmp_path):
    car = rewrite(cars[2], tmp_path / "calc.fmu",
                  edit_xml=lambda t: t.replace('causality="output" variability="continuous" '
                                               'initial="exact"',
                                               'causality="output" variability="continuous" '
                                               'initial="calculated"'))
    line = refusal({"model": str(car), "y0": 2.5, "map": SIGNALS})
    assert ("its parameters: speed, wheelbase, integration_step; start values it lets be set: "
            "none; write --map y0=<variable>") in line


@needs_cc
def test_an_fmu_whose_tunables_are_no_parameters_says_none(cars, tmp_path):
    """Speed and wheelbase as local variables with a start value: no parameters, and the
    refusal points at the start values instead."""
    car = rewrite(cars[2], tmp_path / "locals.fmu",
                  edit_xml=lambda t: t.replace('causality="parameter"', 'causality="local"'))
    line = refusal({"model": str(car), "v": 30.0, "map": SIGNALS})
    assert ("the FMU has no parameter of that name; its parameters: none; start values it lets "
            "be set: pos_x, pos_y, yaw, speed, wheelbase, integration_step; write --map v=speed "
            "([plant.map]") in line, line


@needs_cc
@pytest.mark.parametrize("role, name", [(role, name) for role, names in GUESSES.items()
                                        for name in names] + [("v", "Velocity")])
def test_the_refusal_guesses_what_another_tool_calls_the_role(cars, tmp_path, role, name):
    """speed and wheelbase renamed to each name other tools use; the initial state in a
    parameter (integration_step renamed): the refusal names it, whatever its case."""
    old = {"v": "speed", "l": "wheelbase"}.get(role, "integration_step")
    car = renamed(cars[2], tmp_path / "car.fmu", old, name)
    line = refusal({"model": str(car), role: 1.0, "map": {"delta": "steer"}})
    assert f"; write --map {role}={name} ([plant.map]" in line, line


@needs_cc
def test_a_role_mapped_to_a_variable_that_cannot_take_it_is_refused(cars):
    car = cars[2]
    candidates = ("its parameters: speed, wheelbase, integration_step; start values it lets "
                  "be set: pos_x, pos_y, yaw")
    assert refusal({"model": str(car), "map": {**SIGNALS, "l": "wheelbse"}}) == (
        f"{SRC}: {car}: role 'l' (wheelbase) is mapped to FMU variable 'wheelbse', which does "
        f"not exist; {candidates}; write --map l=wheelbase or --map l=none if it does not apply")
    assert refusal({"model": str(car), "map": {**SIGNALS, "v": "time"}}) == (
        f"{SRC}: {car}: role 'v' (speed) is mapped to FMU variable 'time', which cannot be set "
        f"before the run (causality 'independent'); {candidates}; write --map v=speed or "
        f"--map v=none if it does not apply")
    # an input's start is no parameter (fmpy reads its initial as "exact")
    assert refusal({"model": str(car), "map": {"x": "pos_x", "y": "pos_y", "theta": "yaw",
                                               "x0": "steer"}}) == (
        f"{SRC}: {car}: role 'x0' (initial x) is mapped to FMU variable 'steer', which cannot "
        f"be set before the run (causality 'input', initial 'exact'); {candidates}; write "
        f"--map x0=<variable> or --map x0=none if it does not apply")


@needs_cc
def test_an_fmu_variable_set_twice_is_refused(cars, tmp_path):
    car = cars[2]
    assert refusal({"model": str(car), "v": 30.0, "speed": 25.0,
                    "map": {**SIGNALS, "v": "speed"}}) == (
        f"{SRC}: {car}: plant.v and plant.speed both set FMU variable 'speed'; set it once")
    # a wheelbase called l takes plant.l, and plant.v mapped to it too
    car = renamed(car, tmp_path / "l.fmu", "wheelbase", "l")
    assert refusal({"model": str(car), "v": 30.0, "l": 4.7, "map": {**SIGNALS, "v": "l"}}) == (
        f"{SRC}: {car}: plant.l and plant.v both set FMU variable 'l'; set it once")


@pytest.fixture(scope="module")
def vanderpol(tmp_path_factory) -> Path:
    if find_c_compiler() is None:
        pytest.skip("needs a C compiler")
    return reference_fmus.build("vanderpol", 2, tmp_path_factory.mktemp("vdp"))


def test_a_free_running_fmu_takes_roles_only_as_parameters_of_their_name(vanderpol, tmp_path):
    """VanDerPol has no input: its outputs x0 and x1 are no initial state of a car."""
    b = bound({"model": str(vanderpol), "mu": 2.0, "x0": 1.0, "v": 30.0})
    assert b.parameters == {"mu": 2.0} and b.signal_map == {} and b.roles == {}
    with_v = renamed(vanderpol, tmp_path / "vdp_v.fmu", "mu", "v")
    assert bound({"model": str(with_v), "v": 3.0, "x0": 1.0}).parameters == {"v": 3.0}
    # a map makes it a vehicle: the roles are bound (and reported) as for any FMU
    b = bound({"model": str(vanderpol), "v": 2.0, "map": {"v": "mu", "x0": "none"}})
    assert b.parameters == {"mu": 2.0}
    assert b.roles["v"] == RoleValue(2.0, "mu", "parameter")
    assert b.roles["x0"] == RoleValue(None, None, "not applicable")


def test_a_model_that_is_no_fmu_keeps_its_parameters_for_load_plant_to_judge(tmp_path):
    assert bound({"model": "no-such-model", "v": 3.0}) == PlantBinding({"v": 3.0}, {})
    broken = tmp_path / "broken.fmu"
    broken.write_text("not a zip")
    assert bound({"model": str(broken), "v": 3.0, "map": {"delta": "d"}}) == PlantBinding(
        {"v": 3.0}, {"delta": "d"})


# --- what the controller's own model uses, and the summary rows ------------------------------

def test_the_roles_of_the_controllers_model():
    s = load_scenario("overtake", ["plant.v=25", "mpc.l=3.0"])
    assert controller_roles("mpc-sloped", s) == {"v": (25.0, "mpc.v"), "l": (3.0, "mpc.l")}
    assert controller_roles("pid", s) == {"v": (25.0, "plant.v: the PID reference's x_s")}
    assert controller_roles("pid", load_scenario("lane-change")) == {}
    assert controller_roles("open-loop", s) == {}


def test_the_summary_row_of_each_role():
    binding = PlantBinding({}, {}, {"v": RoleValue(25.0, "speed", "parameter"),
                                    "l": RoleValue(None, None, "not applicable")})
    assert role_summary(binding, {"v": (30.0, "mpc.v")}) == {
        "v": {"plant": 25.0, "plant_variable": "speed", "plant_how": "parameter",
              "controller": 30.0, "controller_setting": "mpc.v"},
        "l": {"plant": None, "plant_variable": None, "plant_how": "not applicable",
              "controller": None, "controller_setting": None}}


# --- the FMI functions ----------------------------------------------------------------------

def test_status_words_are_the_fmi_standards():
    assert [status_name(s) for s in range(6)] == ["ok", "warning", "discard", "error", "fatal",
                                                 "pending"]
    assert status_name(6) == "status 6" and status_name(-1) == "status -1"


FMI2 = {"set_real": "fmi2SetReal", "get_real": "fmi2GetReal", "reset": "fmi2Reset"}
FMI3 = {"set_real": "fmi3SetFloat64", "get_real": "fmi3GetFloat64", "reset": "fmi3Reset"}
NAMES = {
    (2, "cs"): {**FMI2, "do_step": "fmi2DoStep"},
    (3, "cs"): {**FMI3, "do_step": "fmi3DoStep"},
    (2, "me"): {**FMI2, "set_time": "fmi2SetTime", "set_x": "fmi2SetContinuousStates",
                "get_dx": "fmi2GetDerivatives", "get_z": "fmi2GetEventIndicators",
                "get_x": "fmi2GetContinuousStates",
                "get_nominals": "fmi2GetNominalsOfContinuousStates",
                "completed": "fmi2CompletedIntegratorStep", "enter_event": "fmi2EnterEventMode",
                "update": "fmi2NewDiscreteStates", "enter_ct": "fmi2EnterContinuousTimeMode"},
    (3, "me"): {**FMI3, "set_time": "fmi3SetTime", "set_x": "fmi3SetContinuousStates",
                "get_dx": "fmi3GetContinuousStateDerivatives",
                "get_z": "fmi3GetEventIndicators", "get_x": "fmi3GetContinuousStates",
                "get_nominals": "fmi3GetNominalsOfContinuousStates",
                "completed": "fmi3CompletedIntegratorStep", "enter_event": "fmi3EnterEventMode",
                "update": "fmi3UpdateDiscreteStates",
                "enter_ct": "fmi3EnterContinuousTimeMode"},
}


def _model(path: Path, version: int, tmp_path: Path):
    """The FMU's Model Exchange interface instantiated and initialized by fmpy."""
    md = fmpy.read_model_description(str(path))
    unzipped = fmpy.extract(str(path), unzipdir=str(tmp_path / "unzipped"))
    identifier = md.modelExchange.modelIdentifier
    if version == 2:
        model = FMU2Model(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=identifier,
                          instanceName="m1")
    else:
        model = FMU3Model(guid=md.instantiationToken, unzipDirectory=unzipped,
                          modelIdentifier=identifier, instanceName="m1")
    model.instantiate()
    return md, model


def _doubles(*values: float):
    return (ctypes.c_double * len(values))(*values)


@needs_cc
@pytest.mark.parametrize("version", [2, 3])
def test_the_bicycles_functions_are_the_standards_and_compute_eq_2(version, tmp_path):
    """CS and ME function tables by the standard's names; through them, the bicycle's states
    start at the model description's x0, y0, theta0 and move as eq. (2a-c) says."""
    path = cached_fmu("kinematic-bicycle", version)
    md, model = _model(path, version, tmp_path)
    try:
        cs = FmiBinding(model, version == 3, "cs")
        assert cs.names == NAMES[version, "cs"]
        fmi = FmiBinding(model, version == 3, "me")
        assert fmi.names == NAMES[version, "me"] and fmi.v3 == (version == 3)
        assert fmi.component == model.component and fmi.c.value == model.component
        if version == 2:
            model.setupExperiment()
        model.enterInitializationMode()
        model.exitInitializationMode()
        vr = {v.name: v.valueReference for v in md.modelVariables}
        refs = (ctypes.c_uint32 * 1)(vr["delta"])
        value = _doubles(0.1)
        args = (fmi.c, refs, ctypes.c_size_t(1), value) + ((ctypes.c_size_t(1),) if version == 3
                                                             else ())
        assert fmi.set_real(*args) == 0
        out = _doubles(0.0)
        assert fmi.get_real(*(args[:3] + (out,) + args[4:])) == 0 and out[0] == 0.1
        x, dx = _doubles(0, 0, 0), _doubles(0, 0, 0)
        assert fmi.get_x(fmi.c, x, ctypes.c_size_t(3)) == 0
        assert list(x) == [0.0, 2.5, 0.0]  # x0, y0, theta0 of the description
        # typed: pointers as plain ints, as CVODE's callbacks pass them
        get_dx = fmi.typed("get_dx")
        assert get_dx.argtypes == (ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t)
        assert get_dx(fmi.component, ctypes.addressof(dx), 3) == 0
        v, l = 30.0, 4.7  # noqa: E741 - the paper's symbols
        assert list(dx) == pytest.approx([v, 0.0, v / l * math.tan(0.1)], rel=1e-15, abs=0)
        assert fmi.typed("set_time").argtypes == (ctypes.c_void_p, ctypes.c_double)
    finally:
        model.terminate()
        model.freeInstance()


@pytest.fixture(scope="module")
def ball(tmp_path_factory) -> dict[int, Path]:
    """The bouncing-ball ME FMU of tests/fmus, FMI 2 and 3 (as test_model_exchange builds it)."""
    if find_c_compiler() is None:
        pytest.skip("needs a C compiler")
    out = tmp_path_factory.mktemp("ball")
    fmus = {}
    for version in (2, 3):
        library = out / f"bouncing_ball{version}{fmpy.sharedLibraryExtension}"
        subprocess.run([find_c_compiler(), *fmu_build.CFLAGS, f"-DFMI_VERSION={version}",
                        f"-I{fmu_build.fmi_header_dir()}", "-o", str(library),
                        str(BALL_DIR / "bouncing_ball.c"), *fmu_build.LIBS],
                       check=True, capture_output=True, text=True)
        fmus[version] = out / f"bouncing_ball-fmi{version}.fmu"
        with zipfile.ZipFile(fmus[version], "w") as zf:
            zf.write(BALL_DIR / f"modelDescription.fmi{version}.xml", "modelDescription.xml")
            zf.write(library, f"binaries/{fmu_build.binary_dir_name(version)}/"
                              f"bouncing_ball{fmpy.sharedLibraryExtension}")
    return fmus


@pytest.mark.parametrize("version", [2, 3])
def test_the_discrete_update_reads_what_the_fmu_wrote(ball, version, tmp_path):
    """A time event announced at initialization (t_push = 1.2345 s) and served there: the
    push changes the velocity state and no next event is left."""
    md, model = _model(ball[version], version, tmp_path)
    try:
        fmi = FmiBinding(model, version == 3, "me")
        vr = {v.name: v.valueReference for v in md.modelVariables}
        refs = (ctypes.c_uint32 * 1)(vr["t_push"])
        extra = (ctypes.c_size_t(1),) if version == 3 else ()
        assert fmi.set_real(fmi.c, refs, ctypes.c_size_t(1), _doubles(1.2345), *extra) == 0
        if version == 2:
            model.setupExperiment()
        model.enterInitializationMode()
        model.exitInitializationMode()
        arguments, read = discrete_update_arguments(version == 3)
        assert fmi.update(fmi.c, *arguments) == 0
        assert read() == (False, False, False, False, True, 1.2345)
        assert fmi.enter_ct(fmi.c) == 0
        assert fmi.set_time(fmi.c, ctypes.c_double(1.2345)) == 0
        assert fmi.enter_event(fmi.c) == 0
        assert fmi.update(fmi.c, *arguments) == 0
        needed, terminate, nominals, values, defined, _ = read()
        assert (needed, terminate, nominals, values, defined) == (False, False, False, True,
                                                                  False)
    finally:
        model.terminate()
        model.freeInstance()


@pytest.mark.parametrize("version", [2, 3])
def test_the_discrete_update_reads_each_flag_in_the_standards_order(version):
    """Each out-argument written alone, as an FMU would: the reader gives (needed, terminate,
    nominals changed, values changed, next time defined, next time) in that order."""
    arguments, read = discrete_update_arguments(version == 3)
    fields = ("newDiscreteStatesNeeded", "terminateSimulation",
              "nominalsOfContinuousStatesChanged", "valuesOfContinuousStatesChanged",
              "nextEventTimeDefined")
    for k in range(5):
        if version == 3:
            assert len(arguments) == 6
            for i in range(5):
                ctypes.cast(arguments[i], ctypes.POINTER(ctypes.c_bool))[0] = i == k
            ctypes.cast(arguments[5], ctypes.POINTER(ctypes.c_double))[0] = 7.5 + k
        else:
            assert len(arguments) == 1
            info = ctypes.cast(arguments[0], ctypes.POINTER(fmi2EventInfo))[0]
            for i, name in enumerate(fields):
                setattr(info, name, 1 if i == k else 0)
            info.nextEventTime = 7.5 + k
        expected = tuple(i == k for i in range(5)) + (7.5 + k,)
        got = read()
        assert got == expected and all(type(f) is bool for f in got[:5])
