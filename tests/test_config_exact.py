"""The table engine and the scenario's checks: each value reaches its field typed, and each
bad value is one line naming the file, the field and what to do."""

import locale
import math
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from testbench.assembly.registry import make_blocks
from testbench.config.scenario import (
    MAX_LANES, MAX_TICKS, RoadSettings, Scenario, check_mpc_inherited, load_scenario,
    resolve_defaults, scenario_from_dict,
)
from testbench.core.errors import ScenarioError
from testbench.core.tables import (
    apply_override, fill_dataclass, parse_value, read_toml, set_value,
)


@dataclass
class Knobs:
    gain: float = 1.0
    count: int = 2
    on: bool = False
    label: str = "a"
    points: list[float] = field(default_factory=list)
    weights: dict[str, int] = field(default_factory=dict)
    limit: float | None = None
    latency: str | float = "zero"


@pytest.mark.parametrize("text, value", [
    ("25", 25), ("0.3", 0.3), ("true", True), ('"wet"', "wet"), ("[1, 2.5]", [1, 2.5]),
    ("1e3", 1000.0), ("inf", math.inf), ("wet", "wet"), ("plant.v", "plant.v"),
])
def test_a_command_line_value_is_read_as_toml_would_read_it(text, value):
    got = parse_value(text)
    assert got == value and type(got) is type(value)


def test_overrides_make_the_tables_they_need_and_strip_the_blanks():
    data = {"plant": {"v": 30.0}}
    apply_override(data, " plant.v = 25 ")
    apply_override(data, "mpc.weights.q=2.5")
    apply_override(data, "latency=measured")
    assert data == {"plant": {"v": 25}, "mpc": {"weights": {"q": 2.5}}, "latency": "measured"}


@pytest.mark.parametrize("item", ["plant.v", "=3", " =3", "plant..v=1", ".v=1", "plant.=1"])
def test_an_override_that_is_no_key_value_says_how_to_write_it(item):
    with pytest.raises(ScenarioError) as caught:
        apply_override({}, item)
    assert str(caught.value) == f"--set {item!r}: write it as key=value, e.g. --set plant.v=25"


def test_an_override_into_a_value_names_the_value():
    with pytest.raises(ScenarioError) as caught:
        apply_override({"duration": 1.0}, "duration.x=2")
    assert str(caught.value) == "--set 'duration.x=2': 'duration' is a value, not a table"
    with pytest.raises(ScenarioError) as caught:
        set_value({"a": {"b": 1}}, "a.b.c", [1, "x"])
    assert str(caught.value) == """--set 'a.b.c=[1, "x"]': 'a.b' is a value, not a table"""
    with pytest.raises(ScenarioError) as caught:
        set_value({"a": 1}, "a.b", 2, shown="a.b=two")
    assert str(caught.value) == "--set 'a.b=two': 'a' is a value, not a table"


def test_fill_dataclass_types_every_field():
    k = fill_dataclass(Knobs, {"gain": 2, "count": 3, "on": True, "label": "b",
                               "points": [1, 2.5], "weights": {"q": 4}, "limit": "none",
                               "latency": 0.02}, "s.toml", "t.")
    assert k == Knobs(gain=2.0, count=3, on=True, label="b", points=[1.0, 2.5],
                      weights={"q": 4}, limit=None, latency=0.02)
    assert type(k.gain) is float and type(k.points[0]) is float
    assert fill_dataclass(Knobs, {"limit": None, "latency": "measured"}, "s", "").latency == "measured"
    assert fill_dataclass(Knobs, {"limit": 3}, "s", "").limit == 3.0


BIG = 10 ** 400


@pytest.mark.parametrize("raw, words", [
    ({"gian": 1.0}, "s.toml: unknown key 't.gian': did you mean 't.gain'?"),
    ({"zzz": 1.0}, "s.toml: unknown key 't.zzz': valid: gain, count, on, label, points, weights, "
                   "limit, latency"),
    ({"gain": True}, "s.toml: t.gain = True: expected a number"),
    ({"gain": "fast"}, "s.toml: t.gain = 'fast': expected a number"),
    ({"gain": math.nan}, "s.toml: t.gain = nan: expected a finite number"),
    ({"gain": -math.inf}, "s.toml: t.gain = -inf: expected a finite number"),
    ({"count": 2.0}, "s.toml: t.count = 2.0: expected a whole number"),
    ({"count": False}, "s.toml: t.count = False: expected a whole number"),
    ({"on": 1}, "s.toml: t.on = 1: expected true or false"),
    ({"label": 1}, "s.toml: t.label = 1: expected a text in quotes"),
    ({"points": 1.0}, "s.toml: t.points = 1.0: expected a list like [0, 1]"),
    ({"points": [1.0, "x"]}, "s.toml: t.points[1] = 'x': expected a number"),
    ({"weights": [1]}, "s.toml: t.weights = [1]: expected a table"),
    ({"weights": {"q": 0.5}}, "s.toml: t.weights.q = 0.5: expected a whole number"),
    ({"limit": "big"}, "s.toml: t.limit = 'big': expected a number"),
    # a number that is no finite number: the number's error, not "expected a text"
    ({"latency": math.nan}, "s.toml: t.latency = nan: expected a finite number"),
    ({"latency": [1]}, "s.toml: t.latency = [1]: expected a text in quotes"),
    ({"latency": True}, "s.toml: t.latency = True: expected a number"),
    # TOML reads integers of any length: one beyond the float range is no crash
    ({"gain": BIG}, f"s.toml: t.gain = {BIG}: expected a finite number"),
    ({"latency": -BIG}, f"s.toml: t.latency = -{BIG}: expected a finite number"),
])
def test_each_wrong_value_names_the_file_the_field_and_the_type(raw, words):
    with pytest.raises(ScenarioError) as caught:
        fill_dataclass(Knobs, raw, "s.toml", "t.")
    assert str(caught.value) == words


def test_skipped_fields_are_unknown_keys():
    with pytest.raises(ScenarioError, match=r"unknown key 'count': valid: gain, on, label"):
        fill_dataclass(Knobs, {"count": 1}, "s", "", skip={"count"})


def test_read_toml_names_the_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("a = [1,\n")
    with pytest.raises(ScenarioError, match=r"^my.toml: not valid TOML: "):
        read_toml(bad, "my.toml")
    with pytest.raises(ScenarioError, match=r"^gone.toml: cannot be read: "):
        read_toml(tmp_path / "missing.toml", "gone.toml")
    good = tmp_path / "good.toml"
    good.write_text('[plant]\nv = 25.0\n')
    assert read_toml(good, "good.toml") == {"plant": {"v": 25.0}}


def test_overrides_reach_the_fields_that_consume_them():
    s = load_scenario("overtake", ["road.friction=0.3", "lead.y=7.5", "plant.theta0=0.1",
                                   "plant.x0=-3", "reference.y=7.5", "plant.v=25"],
                      duration=2.0)
    assert s.road.friction == 0.3 and s.mpc_settings.friction == 0.3  # the MPC gets it
    assert s.lead.y == 7.5 and s.reference.y == 7.5 and s.mpc_settings.y_ref == 7.5
    assert s.plant.parameters["theta0"] == 0.1 and s.plant.parameters["x0"] == -3.0
    assert s.ego_speed == 25.0 and s.mpc_settings.v == 25.0 and s.duration == 2.0
    assert s.source == "overtake"
    # what [mpc] says itself wins over what it would inherit
    own = load_scenario("overtake", ["road.friction=0.3", "mpc.friction=0.5", "mpc.v=20"])
    assert own.mpc_settings.friction == 0.5 and own.mpc_settings.v == 20.0


def test_the_wheelbase_sets_the_outline_length_and_the_width_stays_the_study_car():
    s = resolve_defaults(Scenario(plant=scenario_from_dict({"plant": {"l": 3.0}}).plant))
    assert (s.vehicle.wheelbase, s.vehicle.length, s.vehicle.width) == (3.0, 3.0, 1.8)
    assert s.mpc_settings.l == 3.0
    plain = scenario_from_dict({})
    assert (plain.vehicle.wheelbase, plain.vehicle.length, plain.ego_speed) == (4.7, 4.7, 30.0)
    assert plain.plant_parameter("v", 12.0) == 12.0 and plain.source == "<dict>"


def test_lane_centres():
    road = RoadSettings(lane_width=4.0)
    assert [road.lane_centre(k) for k in range(3)] == [2.0, 6.0, 10.0]


@pytest.mark.parametrize("data, words", [
    ({"base_step": 0.0}, "s: base_step = 0.0: must be a positive number of seconds"),
    ({"base_step": 1e-10}, "s: base_step = 1e-10 s: must be between 1 ns (1e-9 s) and 1e9 s, e.g. 0.01"),
    ({"base_step": 2e9, "duration": 2e9}, "s: base_step = 2000000000.0 s: must be between 1 ns"),
    ({"plant": {"implementation": "c"}}, "s: plant.implementation = 'c': use 'fmu' or 'python'"),
    ({"plant": {"fmi_version": 1}}, "s: plant.fmi_version = 1: use 2 or 3"),
    ({"plant": {"mode": "x"}}, "s: plant.mode = 'x': a model parameter must be a number"),
    ({"plant": {"v": True}}, "s: plant.v = True: a model parameter must be a number"),
    ({"plant": {"v": BIG}}, f"s: plant.v = {BIG}: too large for a float (at most 1.8e+308)"),
    ({"plant": {"map": {"x": "pos", "y": "pos"}}},
     "s: plant.map: signals 'x' and 'y' are both mapped to FMU variable 'pos'; map each to a "
     "variable of its own (--map x=<variable> --map y=<variable>)"),
    ({"road": {"lanes": 0}}, "s: road: need at least one lane of positive width"),
    ({"road": {"lane_width": 0.0}}, "s: road: need at least one lane of positive width"),
    ({"road": {"lanes": MAX_LANES + 1}}, f"s: road.lanes = {MAX_LANES + 1}: at most {MAX_LANES} lanes"),
    ({"road": {"friction": 0.0}}, "s: road.friction = 0.0: must be > 0"),
    ({"road": 3}, "s: 'road' must be a table ([road]), not a value"),
    ({"lead": {"manoeuvres": []}}, "s: unknown key 'lead.manoeuvres': valid: enabled, gap, y, v"),
    ({"plant": {"period": "x"}}, "s: plant.period = 'x': expected a number"),
    ({"faults": [{"kind": "nope"}]}, "s: faults[0].kind = 'nope': use one of noise, bias, "
                                     "dropout, delay, saturation, stuck, lead-brake, "
                                     "lead-lane-change"),
    ({"system": {"components": 3}}, "s: system.components must be a list "
                                    "([[system.components]])"),
    ({"reference": {"y": "x"}}, "s: reference.y = 'x': expected a number"),
    ({"open_loop": {"period": "x"}}, "s: open_loop.period = 'x': expected a number"),
    ({"requirements": [{"nme": "x"}]}, "s: requirements[0]: unknown key 'nme': a requirement "
                                       "has name and formula"),
    ({"duration": 2e9}, "s: duration = 2000000000.0 s: too long, at most 1e9 s"),
    ({"duration": 1e5 + 0.01}, f"s: duration = 100000.01 s is 10000001 base steps of 0.01 s, "
                               f"more than the {MAX_TICKS} a run can hold"),
    ({"duration": 1.0, "latency": 1.5}, "s: latency = 1.5: a delay of 1.5 s is longer than the "
                                        "run (duration 1 s): use a delay below the duration"),
    ({"latency": "soon"}, "s: latency = 'soon': use 'zero', 'measured' or a delay in seconds"),
    ({"mpc": {"T": 2e9}}, "s: mpc.T = 2000000000.0 s: too long, at most 1e9 s"),
])
def test_scenario_checks_name_the_field_and_what_to_do(data, words):
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data, "s")
    assert str(caught.value).startswith(words)


@pytest.mark.parametrize("data", [
    {"base_step": 1e-9, "duration": 1e-3},
    {"base_step": 1e9, "duration": 1e9, "plant": {"period": 1e9}, "pid": {"period": 1e9},
     "open_loop": {"period": 1e9}},
    {"road": {"lanes": MAX_LANES}}, {"road": {"lanes": 1, "lane_width": 0.1}},
    {"duration": 1e5}, {"duration": 1.0, "latency": 1.0}, {"mpc": {"T": 1e9}},
    {"plant": {"fmi_version": 2, "implementation": "python"}},
])
def test_values_on_the_limits_are_accepted(data):
    scenario_from_dict(data, "s")


def test_an_unknown_scenario_lists_the_built_in_ones():
    with pytest.raises(ScenarioError) as caught:
        load_scenario("overtak")
    assert str(caught.value) == ("scenario 'overtak': no such built-in scenario or file "
                                 "(built-in: lane-change, overtake)")


@dataclass
class MineSettings:
    gain: float = 1.0
    period: float | None = 0.1


def _own(name):
    return {"mine": MineSettings} if name == "mine-ctrl" else {}


def test_a_user_controller_gets_its_own_tables_typed():
    s = load_scenario("lane-change", ["mine.gain=3"], controller="mine-ctrl", own_tables=_own,
                      values={"mine.period": 0.2})
    assert s.controller_settings == {"mine": MineSettings(gain=3.0, period=0.2)}
    by_key = scenario_from_dict({"controller": "mine-ctrl"}, "s", own_tables=_own)
    assert by_key.controller_settings == {"mine": MineSettings()}
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict({"mine": {}}, "s", controller="other", own_tables=_own)
    # another controller's run: the table is no key of the scenario
    assert str(caught.value) == ("s: unknown key 'mine': valid: name, description, duration, "
                                 "base_step, controller, latency")


@pytest.mark.parametrize("data, words", [
    ({"mien": {}}, "s: unknown key 'mien': did you mean 'mine'?"),
    ({"mine": 3}, "s: 'mine' must be a table ([mine]), not a value"),
    ({"mine": {"gian": 1}}, "s: unknown key 'mine.gian': did you mean 'mine.gain'?"),
    ({"mine": {"period": 0.0}}, "s: mine.period = 0.0 s: must be a positive number of seconds, "
                                "at most 1e9 s"),
    ({"mine": {"period": 2e9}}, "s: mine.period = 2000000000.0 s: must be a positive number"),
    ({"mine": {"period": 0.015}}, "s: mine.period = 0.015 s is not a whole multiple"),
])
def test_a_user_controller_table_is_checked_by_name(data, words):
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data, "s", controller="mine-ctrl", own_tables=_own)
    assert str(caught.value).startswith(words)


def test_a_scenario_file_is_named_by_its_path(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text('duration = 1.5\n[plant]\nv = 20.0\n')
    s = load_scenario(path)
    assert s.source == str(path) and s.duration == 1.5 and s.ego_speed == 20.0
    with pytest.raises(ScenarioError, match=rf"^{path}: road.friction = 0.0: must be > 0$"):
        load_scenario(path, ["road.friction=0"])


def test_an_override_value_may_hold_an_equals_sign_and_errors_quote_it_as_typed():
    data: dict = {"duration": 1.0}
    apply_override(data, 'description="v=25 at x=0"')
    assert data["description"] == "v=25 at x=0"
    with pytest.raises(ScenarioError) as caught:
        apply_override(data, "duration.x = 2.50")
    assert str(caught.value) == "--set 'duration.x = 2.50': 'duration' is a value, not a table"


def test_a_list_of_tables_is_entered_by_index():
    """``faults.1.delay``: the second [[faults]] entry; the list itself or a wrong index is
    an error that says which indices there are."""
    data = {"faults": [{"kind": "delay"}, {"kind": "noise"}]}
    set_value(data, "faults.1.delay", 0.2)
    apply_override(data, "faults.0.signal=y")
    assert data == {"faults": [{"kind": "delay", "signal": "y"},
                               {"kind": "noise", "delay": 0.2}]}
    for item in ("faults.delay=0.1", "faults.2.delay=0.1", "faults.x.delay=0.1",
                 "faults.-1.delay=0.1"):
        with pytest.raises(ScenarioError) as caught:
            apply_override(data, item)
        assert str(caught.value) == (f"--set {item!r}: 'faults' is a list of 2 table(s): pick "
                                     f"one by its index, faults.0 to faults.1")
    with pytest.raises(ScenarioError) as caught:
        set_value({"faults": [{"kind": "delay"}]}, "faults.1.x", 1)
    assert str(caught.value) == ("--set 'faults.1.x=1': 'faults' is a list of 1 table(s): "
                                 "pick one by its index, faults.0 to faults.0")
    # a list deeper down: [[system.components]]
    with pytest.raises(ScenarioError) as caught:
        set_value({"system": {"components": [{"name": "a"}]}}, "system.components.period", 0.1)
    assert str(caught.value) == ("--set 'system.components.period=0.1': 'system.components' is "
                                 "a list of 1 table(s): pick one by its index, "
                                 "system.components.0 to system.components.0")
    with pytest.raises(ScenarioError) as caught:
        set_value({"system": {"components": [{"name": "a"}]}}, "system.components.1.x", 0.1)
    assert str(caught.value) == ("--set 'system.components.1.x=0.1': 'system.components' is "
                                 "a list of 1 table(s): pick one by its index, "
                                 "system.components.0 to system.components.0")
    with pytest.raises(ScenarioError) as caught:
        set_value({"plant": {"v": 30.0}}, "plant.v.a.b", 1)
    assert str(caught.value) == "--set 'plant.v.a.b=1': 'plant.v' is a value, not a table"
    # a list of values is no list of tables
    with pytest.raises(ScenarioError) as caught:
        set_value({"mpc": {"w": [1.0, 2.0]}}, "mpc.w.0", 3.0)
    assert str(caught.value) == "--set 'mpc.w.0=3.0': 'mpc.w' is a value, not a table"


def test_a_user_controller_period_on_its_limits():
    top = 1e9
    s = scenario_from_dict({"mine": {"period": top}}, "s", controller="mine-ctrl", own_tables=_own)
    assert s.controller_settings["mine"].period == top
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict({"mine": {"period": top + 0.5}}, "s", controller="mine-ctrl",
                           own_tables=_own)
    assert str(caught.value) == ("s: mine.period = 1000000000.5 s: must be a positive number "
                                 "of seconds, at most 1e9 s")


@pytest.mark.parametrize("key, words", [
    ("gap", "did you mean 'lead.gap'?"),
    ("kc", "did you mean 'pid.kc'?"),
    ("v", "did you mean 'plant.v' or 'lead.v' or 'mpc.v'?"),  # the car's, the lead's, the MPC's
    ("x0", "did you mean 'plant.x0'?"),  # a vehicle role, a key of [plant]
])
def test_a_tables_key_written_at_the_top_names_its_tables(key, words):
    for data in ({key: 1.0}, {"duration": 2.0, key: 1.0}):  # after a top-level key too
        with pytest.raises(ScenarioError) as caught:
            scenario_from_dict(data, "s")
        assert str(caught.value) == f"s: unknown key '{key}': {words}"


def test_what_the_mpc_inherits_is_checked_as_its_own_keys():
    with pytest.raises(ScenarioError) as caught:
        check_mpc_inherited(load_scenario("overtake", ["plant.v=nan"]))
    assert str(caught.value) == "overtake: mpc.v = nan: expected a finite number"
    check_mpc_inherited(load_scenario("overtake", ["plant.v=nan", "mpc.v=30"]))  # its own wins
    for key in ("T", "period"):
        with pytest.raises(ScenarioError) as caught:
            check_mpc_inherited(load_scenario("overtake", [f"mpc.{key}=0.015"]))
        assert str(caught.value) == (f"overtake: mpc.{key} = 0.015 s is not a whole multiple of "
                                     f"the base step 0.01 s: use a multiple such as 0.01 s")
    check_mpc_inherited(load_scenario("overtake", ["mpc.period=0.2"]))
    # a period of 1e9 s is checked against the clock too (here a base step of 0.3 s)
    slow = {"base_step": 0.3, "duration": 3.0, "plant": {"period": 0.3},
            "pid": {"period": 0.3}, "open_loop": {"period": 0.3}, "mpc": {"T": 1e9}}
    with pytest.raises(ScenarioError) as caught:
        check_mpc_inherited(scenario_from_dict(slow, "s"))
    assert str(caught.value) == ("s: mpc.T = 1000000000.0 s is not a whole multiple of the "
                                 "base step 0.3 s: use a multiple such as 1e+09 s")
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict({"mpc": {"period": 2e9}}, "s")
    assert str(caught.value) == "s: mpc.period = 2000000000.0 s: too long, at most 1e9 s"


def test_overrides_do_not_stay_in_the_parsed_file(tmp_path):
    """A sweep loads one file for every point: one point's --set must not reach the next."""
    path = tmp_path / "mine.toml"
    path.write_text('[plant]\nv = 20.0\n[mpc]\nN = 12\n')
    assert load_scenario(path, ["plant.v=25", "mpc.N=20"]).ego_speed == 25.0
    again = load_scenario(path)
    assert again.ego_speed == 20.0 and again.mpc == {"N": 12}


def test_an_unreadable_scenario_file_is_one_line(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'description = "caf\xe9"\n')
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert str(caught.value).startswith(f"{path}: cannot be read: 'utf-8' codec can't decode")


@pytest.mark.parametrize("key, words", [
    ("T", "mpc setting T = 0.0: must be a finite number > 0"),
    ("period", "mpc setting period = 0.0: must be a finite number > 0, or None for absent"),
])
def test_a_zero_mpc_period_is_named_by_the_mpcs_own_check(key, words):
    """Not the clock's "positive number of seconds": the MPC's check says what it takes."""
    s = load_scenario("overtake", [f"mpc.{key}=0"])
    with pytest.raises(ScenarioError) as caught:
        make_blocks("mpc-sloped", s)
    assert str(caught.value) == f"overtake: {words}"


@pytest.mark.parametrize("data, words", [
    ({"base_step": 1e9 + 0.5}, "base_step = 1000000000.5 s: must be between 1 ns (1e-9 s) and "
                               "1e9 s, e.g. 0.01"),
    ({"mpc": {"T": 1e9 + 0.5}}, "mpc.T = 1000000000.5 s: too long, at most 1e9 s"),
    ({"mpc": {"period": 1e9 + 0.5}}, "mpc.period = 1000000000.5 s: too long, at most 1e9 s"),
    ({"duration": 1e9 + 0.5}, "duration = 1000000000.5 s: too long, at most 1e9 s"),
    ({"pid": {"period": 1e9 + 0.5}}, "pid.period = 1000000000.5 s: too long, at most 1e9 s"),
    ({"mpc": {"N": 1.5}}, "mpc.N = 1.5: expected a whole number"),
])
def test_just_past_a_limit_is_refused_with_the_limits_words(data, words):
    """Half a second past 1e9 s: each value's own refusal, not a later check's."""
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(data, "s")
    assert str(caught.value) == f"s: {words}"


def test_a_scenario_file_without_suffix_and_a_path_written_loosely(tmp_path):
    """A file named like no built-in scenario loads from its path, with or without .toml;
    errors name the path as the file system spells it."""
    plain = tmp_path / "mine"
    plain.write_text("duration = 1.5\n")
    assert load_scenario(str(plain)).duration == 1.5
    loose = f"{tmp_path}/./mine"
    assert load_scenario(loose).source == str(plain)


def test_a_utf8_scenario_file_loads_under_an_ascii_locale(tmp_path):
    """Scenario files are UTF-8 whatever the locale (a C-locale container, Windows)."""
    path = tmp_path / "café.toml"
    path.write_text('description = "Überholen à 30 m/s"\n', encoding="utf-8")
    saved = locale.setlocale(locale.LC_CTYPE)
    locale.setlocale(locale.LC_CTYPE, "C")
    try:
        assert load_scenario(path).description == "Überholen à 30 m/s"
        assert read_toml(path, "s") == {"description": "Überholen à 30 m/s"}
    finally:
        locale.setlocale(locale.LC_CTYPE, saved)


def test_the_system_table_reaches_the_scenario():
    path = Path(__file__).resolve().parent.parent / "examples" / "multi.toml"
    s = load_scenario(path)
    assert [c.name for c in s.system.components] == ["lead", "actuator"]
    assert s.system.components[1].parameters == {"tau": 0.1, "rate_max": 0.5}
    assert [(c.source, c.target) for c in s.system.connections] == [
        ("controller.delta", "actuator.u"), ("actuator.y", "plant.delta")]
    assert s.system.source == str(path) and scenario_from_dict({}).system is None


def test_the_requirements_reach_the_scenario_named_by_their_file():
    s = load_scenario("overtake")
    assert [r.name for r in s.requirements] == [
        "no-collision", "eq25a-steering", "eq25b-lateral-position", "eq25c-steering-rate",
        "eq25d-heading"]
    assert s.requirements[0].formula == "always (clearance > 0)"
    assert s.requirements[0].source == "overtake: requirements[0] 'no-collision'"


def test_without_a_controller_key_the_tables_are_the_default_controllers():
    """The scenario's controller is 'pid' unless it says otherwise: its tables are typed."""
    pid_tables = {"mine": MineSettings}
    s = scenario_from_dict({"mine": {"gain": 2.0}}, "s",
                           own_tables=lambda name: pid_tables if name == "pid" else {})
    assert s.controller_settings == {"mine": MineSettings(gain=2.0)}
