"""Scenario files and --set overrides: what a user types is checked before the run."""

import math

import pytest

from testbench.core.errors import ScenarioError
from testbench.config.scenario import MPC_KEYS, builtin_scenarios, load_scenario
from testbench.core.tables import apply_override


def test_builtin_scenarios_carry_the_papers_settings():
    assert {"lane-change", "overtake"} <= set(builtin_scenarios())
    overtake = load_scenario("overtake")
    assert overtake.duration == 12.0 and overtake.base_step == 0.01
    assert overtake.plant.parameters["v"] == 30.0 and overtake.lead.v == 20.0
    assert overtake.lead.gap == 50.0 and overtake.lead.enabled
    assert overtake.mpc["N"] == 15 and overtake.mpc["T"] == 0.3
    assert overtake.mpc["delta_rate_max"] == 0.05
    assert math.isclose(overtake.mpc["theta_max"], math.pi / 4)
    lane = load_scenario("lane-change")
    assert not lane.lead.enabled and lane.reference.y == 7.5
    assert lane.mpc["delta_rate_max"] == "none" and lane.mpc["N"] == 10


def test_overrides_reach_plant_parameters_tables_and_top_level():
    s = load_scenario("overtake", ["plant.v=25", "mpc.N=20", "latency=measured",
                                   "lead.enabled=false", "plant.map.delta=\"steer\""], duration=3)
    assert s.plant.parameters["v"] == 25.0
    assert s.mpc["N"] == 20
    assert s.latency == "measured"
    assert not s.lead.enabled
    assert s.plant.map == {"delta": "steer"}
    assert s.duration == 3.0


@pytest.mark.parametrize(
    "override, message",
    [
        (["lead.gapp=3"], "unknown key 'lead.gapp': did you mean 'lead.gap'?"),
        (["duration=0"], "duration = 0.0: must be a positive number of seconds"),
        (["pid.period=0.015"], "pid.period = 0.015 s is not a whole multiple of the base step"),
        (["duration=12.005"], "duration = 12.005 s is not a whole multiple of the base step"),
        (["pid.kc=fast"], "pid.kc = 'fast': expected a number"),
        (["plant.fmi_version=4"], "plant.fmi_version = 4: use 2 or 3"),
        (["plant.v=\"fast\""], "plant.v = 'fast': a model parameter must be a number"),
        (["lead.enabled=1"], "lead.enabled = 1: expected true or false"),
        (["nme=x"], "unknown key 'nme': did you mean 'name'?"),
    ],
)
def test_bad_values_name_the_field_and_what_to_do(override, message):
    with pytest.raises(ScenarioError) as error:
        load_scenario("overtake", override)
    assert message in str(error.value)
    assert "\n" not in str(error.value)


def test_bad_override_syntax_and_unknown_scenarios():
    with pytest.raises(ScenarioError, match="write it as key=value"):
        apply_override({}, "plant.v")
    with pytest.raises(ScenarioError, match="'duration' is a value, not a table"):
        apply_override({"duration": 1.0}, "duration.x=2")
    with pytest.raises(ScenarioError, match="no such built-in scenario or file"):
        load_scenario("overtak")


def test_a_scenario_file_is_read_and_its_errors_name_it(tmp_path):
    good = tmp_path / "wet.toml"
    good.write_text('name = "wet"\nduration = 2.0\n[road]\nfriction = 0.3\n[lead]\nenabled = true\n')
    s = load_scenario(good)
    assert s.name == "wet" and s.road.friction == 0.3 and s.lead.enabled
    bad = tmp_path / "bad.toml"
    bad.write_text("[road]\nlane_widht = 4.0\n")
    with pytest.raises(ScenarioError) as error:
        load_scenario(bad)
    assert str(bad) in str(error.value) and "did you mean 'road.lane_width'?" in str(error.value)
    broken = tmp_path / "broken.toml"
    broken.write_text("duration = = 3\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(broken)


def test_the_mpc_table_is_typed_when_read_with_its_defaults_from_the_scenario():
    from testbench.core.vehicle import STUDY_VEHICLE

    s = load_scenario("lane-change", ["plant.v=25", "plant.l=3.0", "road.friction=0.5"])
    assert s.mpc_settings.delta_rate_max is None and s.mpc_settings.N == 10
    assert (s.mpc_settings.v, s.mpc_settings.l, s.mpc_settings.friction) == (25.0, 3.0, 0.5)
    assert s.mpc_settings.y_ref == 7.5  # reference.y
    assert s.ego_speed == 25.0
    assert (s.vehicle.wheelbase, s.vehicle.length, s.vehicle.width) == (3.0, 3.0, STUDY_VEHICLE.width)
    assert load_scenario("lane-change", ["plant.l=3.0", "mpc.l=4.0"]).mpc_settings.l == 4.0
    with pytest.raises(ScenarioError, match="unknown key 'mpc.Nx': did you mean 'mpc.N'?"):
        load_scenario("lane-change", ["mpc.Nx=3"])


def test_the_keys_a_run_without_an_mpc_checks_mpc_against_are_the_mpc_settings_fields():
    """``MPC_KEYS`` checks ``[mpc]`` where the MPC's settings are not loaded (a PID run): the
    same names, types and order as ``MpcSettings``, or a PID run would refuse a valid key,
    let a typo through, or list the valid keys otherwise than an MPC run."""
    import dataclasses
    import typing

    from controllers.mpc.settings import MpcSettings

    hints = typing.get_type_hints(MpcSettings)
    assert list(MPC_KEYS.items()) == [(f.name, hints[f.name])
                                      for f in dataclasses.fields(MpcSettings)]


def test_lead_manoeuvres_are_part_of_the_lead_settings_and_typed_values_go_in_directly():
    faults = [{"kind": "lead-brake", "at": 2.0}, {"kind": "noise"}]
    s = load_scenario("overtake", values={"faults": faults, "plant.map.delta": "steer",
                                          "latency": 0.02})
    assert s.lead.manoeuvres.brake.at == 2.0 and s.lead.manoeuvres.lane_change is None
    assert s.plant.map == {"delta": "steer"} and s.latency == 0.02
    assert not load_scenario("overtake").lead.manoeuvres.any


def test_a_scenario_file_edited_between_loads_and_overrides_of_one_load_stay_in_it(tmp_path):
    """Scenario files are parsed once per text (a sweep loads one per point): an edit must
    be seen at the next load, and one load's --set must not reach the next load."""
    path = tmp_path / "mine.toml"
    path.write_text('name = "mine"\n[plant]\nv = 20.0\n')
    assert load_scenario(path, ["plant.v=25"]).plant.parameters["v"] == 25.0
    assert load_scenario(path).plant.parameters["v"] == 20.0
    path.write_text('name = "mine"\n[plant]\nv = 21.0\n')  # same size, likely same mtime
    assert load_scenario(path).plant.parameters["v"] == 21.0
