"""SSP 1.0: the ego + lead + actuator system packed into an .ssp runs exactly as the TOML."""

import zipfile

import numpy as np
import pytest

import testbench

from testbench.core.errors import ScenarioError
from testbench.config.ssp import read_ssp, ssp_scenario, write_ssp
from testbench.config.scenario import load_scenario

SCENARIO = """
name = "multi"
duration = 4.0
controller = "pid"
[plant]
v = 30.0
y0 = 2.5
[lead]
enabled = true
[[system.components]]
name = "lead"
model = "lead-vehicle-fmu"
parameters = {x0 = 45, v = 21}
[[system.components]]
name = "actuator"
model = "steering-actuator"
period = 0.02
parameters = {tau = 0.08, rate_max = 0.6, y_max = inf}
[[system.connections]]
from = "controller.delta"
to = "actuator.u"
[[system.connections]]
from = "actuator.y"
to = "plant.delta"
"""


@pytest.fixture()
def toml(tmp_path):
    path = tmp_path / "multi.toml"
    path.write_text(SCENARIO)
    return load_scenario(path)


def test_ssp_of_the_system_runs_identically_to_the_toml(tmp_path, toml):
    scenario = toml
    ssp = write_ssp(scenario, scenario.system, tmp_path / "multi.ssp")
    names = zipfile.ZipFile(ssp).namelist()
    assert names == ["SystemStructure.ssd", "resources/plant.fmu", "resources/lead.fmu",
                     "resources/actuator.fmu"]
    from_ssp, keep = ssp_scenario(scenario, ssp)
    assert from_ssp.plant.model.endswith("plant.fmu")
    assert [c.period for c in from_ssp.system.components] == [None, 0.02]
    assert from_ssp.system.components[1].parameters["y_max"] == float("inf")
    a = testbench.run(scenario=scenario, record=False)
    b = testbench.run(scenario=from_ssp, record=False)
    assert a.ok and b.ok and list(a.signals) == list(b.signals)
    for name in a.signals:
        np.testing.assert_array_equal(a.signals[name], b.signals[name])
    assert a.signals["lead_x"][0] == 45.0 and a.signals["lead_v"][-1] == 21.0
    # and as the plant on the command line: testbench run multi.ssp
    c = testbench.run(plant=str(ssp), scenario=tmp_path / "multi.toml", record=False)
    np.testing.assert_array_equal(c.signals["y"], a.signals["y"])


def test_connections_follow_connector_kinds_and_parameter_prefixes(tmp_path, toml):
    ssp = write_ssp(toml, toml.system, tmp_path / "multi.ssp")
    with zipfile.ZipFile(ssp) as zf:
        files = {n: zf.read(n) for n in zf.namelist()}
    ssd = files["SystemStructure.ssd"].decode()
    # the same connection written end-first, and a prefixed parameter binding
    ssd = ssd.replace('startConnector="y" endElement="plant" endConnector="delta" '
                      'startElement="actuator"',
                      'startElement="plant" startConnector="delta" endElement="actuator" '
                      'endConnector="y"')
    ssd = ssd.replace('<ssd:ParameterBinding>\n            <ssd:ParameterValues>\n'
                      '              <ssv:ParameterSet version="1.0" name="lead-parameters">',
                      '<ssd:ParameterBinding prefix="car.">\n            <ssd:ParameterValues>\n'
                      '              <ssv:ParameterSet version="1.0" name="lead-parameters">')
    ssd = ssd.replace('<ssv:Parameter name="x0">\n                    <ssv:Real value="45.0"',
                      '<ssv:Parameter name="car.x0">\n                    <ssv:Real value="45.0"')
    assert 'startElement="plant"' in ssd and 'name="car.x0"' in ssd and 'prefix="car."' in ssd
    files["SystemStructure.ssd"] = ssd.encode()
    edited = tmp_path / "edited.ssp"
    with zipfile.ZipFile(edited, "w") as zf:
        for n, data in files.items():
            zf.writestr(n, data)
    read = read_ssp(edited)
    assert [str(c) for c in read.system.connections] == ["controller.delta -> actuator.u",
                                                         "actuator.y -> plant.delta"]
    assert read.system.components[0].parameters["x0"] == 45.0


def test_invalid_ssd_is_one_line_naming_the_file(tmp_path, toml):
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(bad, "w") as zf:
        zf.writestr("SystemStructure.ssd", '<ssd:SystemStructureDescription xmlns:ssd='
                    '"http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" '
                    'name="x"><ssd:Bogus/></ssd:SystemStructureDescription>')
    with pytest.raises(ScenarioError, match=r"bad.ssp: SystemStructure.ssd is not valid SSP "
                                            r"1.0: ERROR") as caught:
        read_ssp(bad)
    assert "\n" not in str(caught.value)
    with pytest.raises(ScenarioError, match="no such SSP file"):
        read_ssp(tmp_path / "missing.ssp")


def test_python_components_cannot_go_into_an_ssp(tmp_path, toml):
    toml.system.components[1].implementation = "python"
    with pytest.raises(ScenarioError, match=r"component 'actuator': implementation 'python'"):
        write_ssp(toml, toml.system, tmp_path / "x.ssp")
