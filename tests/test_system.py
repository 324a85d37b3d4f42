"""Several FMUs in one run: the lead car and a steering actuator as their own FMUs,
connections from the scenario, direct feedthrough within a tick, algebraic loops refused."""

import math
import textwrap

import numpy as np
import pytest

import testbench
from models.steering_actuator import SteeringActuatorTwin
from testbench.core.errors import ScenarioError
from testbench.recording import read_recording
from testbench.master.algorithm import simulate
from testbench.config.scenario import load_scenario
from testbench.assembly.registry import make_blocks
from testbench.assembly.runner import build_plants
from testbench.assembly.system import build_system
from testbench.config.system import parse_system
from testbench.master.connections import PlantConnection


def run_system(scenario, out=None):
    return testbench.run(scenario=scenario, out=out, record=out is not None)

OVERTAKE = """
name = "multi"
duration = {duration}
controller = "pid"
[plant]
v = 30.0
y0 = 2.5
[lead]
enabled = true
gap = 50.0
[[system.components]]
name = "lead"
model = "lead-vehicle-fmu"
period = 0.01
parameters = {{x0 = 50, v = 20}}
[[system.components]]
name = "actuator"
model = "steering-actuator"
period = 0.01
fmi_version = {fmi}
parameters = {actuator}
[[system.connections]]
from = "controller.delta"
to = "actuator.u"
[[system.connections]]
from = "actuator.y"
to = "plant.delta"
"""


def _scenario(tmp_path, actuator="{tau = 0.1, rate_max = 0.5}", duration=12.0, fmi=3,
              extra=""):
    path = tmp_path / "multi.toml"
    path.write_text(OVERTAKE.format(actuator=actuator, duration=duration, fmi=fmi) + extra)
    return path


@pytest.fixture(scope="module")
def reference():
    return testbench.run(controller="pid", scenario="overtake", record=False)


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_pure_saturation_passes_the_command_through_within_the_tick(tmp_path, reference, fmi):
    # tau = 0, no rate limit, y_max at the PID's own limit: the actuator is transparent, so
    # ego + lead FMU + actuator FMU reproduce the single-FMU run exactly, tick for tick.
    spec = _scenario(tmp_path, "{y_max = 0.39269908169872414}", fmi=fmi)
    run = run_system(load_scenario(spec))
    assert run.ok and run.plants == ("plant", "lead", "actuator")
    for name in ("x", "y", "theta", "delta", "lead_x", "lead_y", "lead_v"):
        np.testing.assert_array_equal(run.signals[name], reference.signals[name])
    np.testing.assert_array_equal(run.signals["actuator.y"], run.signals["delta"])


def test_ego_lead_and_lagging_actuator_run_and_are_recorded(tmp_path, reference):
    out = tmp_path / "multi.rrd"
    run = run_system(load_scenario(_scenario(tmp_path)), out=out)
    assert run.ok and len(run.times) == 1201
    wheel, command = run.signals["actuator.y"], run.signals["delta"]
    assert wheel[0] == 0.0 and np.all(np.abs(np.diff(wheel)) <= 0.5 * 0.01 + 1e-12)
    assert np.max(np.abs(wheel - command)) > 0.1  # the lag and rate limit act
    assert not np.array_equal(run.signals["y"], reference.signals["y"])
    np.testing.assert_array_equal(run.signals["lead_x"], reference.signals["lead_x"])
    data = read_recording(out)
    for name in ("x", "y", "lead_x", "actuator.y", "delta"):
        times, values = data[f"signals/{name}"]
        np.testing.assert_array_equal(values, run.signals[name])


def test_actuator_fmu_and_twin_agree(tmp_path):
    spec = _scenario(tmp_path, "{tau = 0.05, rate_max = 0.4, y_max = 0.3}", duration=3.0)
    fmu = run_system(load_scenario(spec))
    twin_spec = _scenario(tmp_path, "{tau = 0.05, rate_max = 0.4, y_max = 0.3}", duration=3.0)
    scenario = load_scenario(twin_spec)
    scenario.system.components[1].implementation = "python"
    twin = run_system(scenario)
    for name in ("y", "actuator.y"):
        np.testing.assert_allclose(fmu.signals[name], twin.signals[name], rtol=0, atol=1e-12)


class Gain:
    """A Python plant with direct feedthrough: y = k u at the same instant."""

    def __init__(self, name, u, y, k=0.5):
        self.name, self.period, self.k = name, 0.01, k
        self.inputs, self.outputs, self.feedthrough = (u,), (y,), {y: (u,)}
        self.u = 0.0

    def reset(self):
        self.u = 0.0

    def set_inputs(self, values):
        self.u = float(values[0])

    def do_step(self, t, dt):
        pass

    def get_outputs(self):
        return np.array([self.k * self.u])

    def close(self):
        pass


def test_the_system_leaves_the_plants_as_built_and_wires_them_by_connections(tmp_path):
    scenario = load_scenario(_scenario(tmp_path, "{tau = 0.1}", duration=1.0))
    ego, lead = build_plants(scenario)
    built_as = (ego.inputs, ego.outputs, hasattr(ego, "feedthrough"))
    plants, wiring = build_system(scenario, [ego, lead], make_blocks("pid", scenario),
                                  scenario.system)
    try:
        assert [p.name for p in plants] == ["plant", "lead", "actuator"]
        assert plants[0] is ego and plants[1] is not lead  # the lead component replaces it
        assert (ego.inputs, ego.outputs, hasattr(ego, "feedthrough")) == built_as
        assert plants[2].inputs == ("u",)  # the model's own input name
        assert set(wiring.connections) == {PlantConnection("delta", "actuator", "u"),
                                           PlantConnection("actuator.y", "plant", "delta")}
    finally:
        for p in plants:
            p.close()


def test_an_algebraic_loop_is_refused_before_the_run():
    with pytest.raises(ScenarioError, match=r"algebraic loop: .*\[a\].*\[b\].*no direct "
                                            r"feedthrough"):
        simulate([Gain("a", "yb", "ya"), Gain("b", "ya", "yb")], [], 1.0, 0.01)


def test_a_loop_of_saturations_in_the_scenario_is_a_scenario_error(tmp_path):
    extra = textwrap.dedent("""
        [[system.components]]
        name = "sat2"
        model = "steering-actuator"
        [[system.connections]]
        from = "sat2.y"
        to = "actuator.u"
        [[system.connections]]
        from = "actuator.y"
        to = "sat2.u"
    """)
    text = OVERTAKE.format(actuator="{}", duration=1.0, fmi=3)
    text = text.replace('from = "controller.delta"\nto = "actuator.u"',
                        'from = "actuator.y"\nto = "plant.delta"').replace(
        '[[system.connections]]\nfrom = "actuator.y"\nto = "plant.delta"\n', "", 1)
    path = tmp_path / "loop.toml"
    path.write_text(text + extra)
    with pytest.raises(ScenarioError, match=r"algebraic loop: .*actuator.*sat2"):
        run_system(load_scenario(path))


def test_feedthrough_chain_is_evaluated_in_dependency_order():
    # b is listed first but reads a's output: within one tick u -> a -> b.
    from controllers.open_loop import OpenLoop, OpenLoopSettings

    cmd = OpenLoop(OpenLoopSettings(times=[0.0, 0.5], values=[1.0, 2.0], period=0.01))
    trace = simulate([Gain("b", "ya", "yb"), Gain("a", "delta", "ya")], [cmd], 1.0, 0.01)
    np.testing.assert_array_equal(trace.signal("yb"), 0.25 * trace.signal("delta"))


def test_twin_declares_feedthrough_only_for_a_pure_saturation():
    assert SteeringActuatorTwin({"y_max": 0.3}).feedthrough == {"y": ("u",)}
    assert SteeringActuatorTwin({"tau": 0.1}).feedthrough == {}
    assert SteeringActuatorTwin({"rate_max": 1.0}).feedthrough == {}


@pytest.mark.parametrize("table, message", [
    ({"components": [{"name": "act", "modle": "x"}]},
     r"component 'act': unknown key 'modle' \(did you mean 'model'\?\)"),
    ({"components": [{"name": "plant", "model": "steering-actuator"}]}, "reserved"),
    ({"connections": [{"from": "actuator", "to": "plant.delta"}]}, "<component>.<variable>"),
    ({"component": []}, r"did you mean 'components'"),
])
def test_malformed_system_tables_name_the_file_and_the_key(table, message):
    with pytest.raises(ScenarioError, match=message) as caught:
        parse_system(table, "my.toml")
    assert str(caught.value).startswith("my.toml: ") and "\n" not in str(caught.value)


@pytest.mark.parametrize("old, new, message", [
    ('to = "actuator.u"', 'to = "actuator.uu"',
     r"multi.toml: connection controller.delta -> actuator.uu: 'actuator' has no input 'uu' "
     r"\(did you mean 'u'\?\)"),
    ('from = "actuator.y"', 'from = "actuatr.y"',
     r"connection actuatr.y -> plant.delta: no component, plant or block 'actuatr' "
     r"\(did you mean 'actuator'\?\)"),
    ('from = "controller.delta"', 'from = "controller.delt"',
     r"'controller' has no output 'delt' \(did you mean 'delta'\?\)"),
    ("parameters = {tau", "parameters = {taux",
     r"component 'actuator'.*unknown parameter 'taux' \(did you mean 'tau'\?\)"),
])
def test_bad_names_are_one_line_errors_with_a_suggestion(tmp_path, old, new, message):
    path = _scenario(tmp_path, "{tau = 0.1}")
    path.write_text(path.read_text().replace(old, new, 1))
    with pytest.raises(ScenarioError, match=message) as caught:
        run_system(load_scenario(path))
    assert "\n" not in str(caught.value)


def test_inf_parameters_and_period_of_a_component(tmp_path):
    path = _scenario(tmp_path, "{tau = 0.1}", duration=1.0)
    path.write_text(path.read_text().replace("period = 0.01\nfmi_version", "period = 0.02\n"
                                             "fmi_version", 1))
    run = run_system(load_scenario(path))
    wheel = run.signals["actuator.y"]
    assert run.ok and np.all(wheel[1::2] == wheel[0:-1:2])  # held between its 0.02 s steps
    assert math.isinf(SteeringActuatorTwin().params.rate_max)
