"""FmuPlant against the Python twin, its life cycle, and its one-line error messages."""

from __future__ import annotations

import math
import re
import zipfile
from pathlib import Path

import numpy as np
import pytest

from models.kinematic_bicycle import KinematicBicycle
from models.lead_vehicle import LeadVehicle
from testbench.core.blocks import Plant
from testbench.core.errors import ModelError, RunError, ScenarioError
from testbench.fmi.build import build_fmu, find_c_compiler
from testbench.fmi.cs_plant import FmuPlant
from testbench.fmi.description import describe_fmu
from testbench.assembly.plants import load_plant

needs_cc = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")

DT = 0.01
N_STEPS = 1200  # 12 s, as in the study


@pytest.fixture(scope="module")
def fmus(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    if find_c_compiler() is None:
        pytest.skip("needs a C compiler")
    out = tmp_path_factory.mktemp("fmus")
    return {v: build_fmu("kinematic-bicycle", v, out) for v in (2, 3)}


def _steering(k: int) -> float:
    return 0.05 * math.sin(0.8 * k * DT) + 0.01 * math.cos(3.0 * k * DT)


def _run(plant: Plant, n: int = N_STEPS) -> np.ndarray:
    plant.reset()
    rows = [plant.get_outputs()]
    for k in range(n):
        plant.set_inputs(np.array([_steering(k)]))
        plant.do_step(k * DT, DT)
        rows.append(plant.get_outputs())
    return np.array(rows)


def _edited(source: Path, target: Path, edit) -> Path:
    """A copy of an FMU with its modelDescription.xml changed by ``edit``."""
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(target, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "modelDescription.xml":
                data = edit(data.decode()).encode()
            dst.writestr(item, data)
    return target


@needs_cc
@pytest.mark.parametrize("version", [2, 3])
def test_fmu_and_twin_agree_over_12_s(fmus, version):
    with FmuPlant(fmus[version]) as fmu:
        assert isinstance(fmu, Plant)
        a = _run(fmu)
    b = _run(KinematicBicycle())
    assert a.shape == (N_STEPS + 1, 3)
    assert np.max(np.abs(a - b)) <= 1e-9
    assert abs(a[-1, 1] - 2.5) > 1.0  # the input really steered the car


@needs_cc
@pytest.mark.parametrize("version", [2, 3])
def test_reset_gives_the_same_run_again(fmus, version):
    with FmuPlant(fmus[version]) as fmu:
        first = _run(fmu, 300)
        second = _run(fmu, 300)
    np.testing.assert_array_equal(first, second)


@needs_cc
@pytest.mark.parametrize("version", [2, 3])
def test_parameters_are_applied_and_survive_reset(fmus, version):
    with FmuPlant(fmus[version], {"v": 25.0, "y0": 7.5}) as fmu:
        for _ in range(2):
            fmu.reset()
            np.testing.assert_array_equal(fmu.get_outputs(), [0.0, 7.5, 0.0])
            fmu.set_inputs(np.array([0.0]))
            for k in range(100):
                fmu.do_step(k * DT, DT)
            assert fmu.get_outputs()[0] == pytest.approx(25.0, abs=1e-10)


@needs_cc
@pytest.mark.parametrize("version", [2, 3])
def test_failure_at_fail_at_time_raises_run_error_naming_the_time(fmus, version):
    with FmuPlant(fmus[version], {"fail_at_time": 0.5}) as fmu:
        fmu.set_inputs(np.array([0.0]))
        with pytest.raises(RunError) as info:
            for k in range(N_STEPS):
                fmu.do_step(k * DT, DT)
        assert k == 50
        message = str(info.value)
        assert "t = 0.5 s" in message and "injected failure" in message and "\n" not in message
        fmu.reset()  # the FMU is usable again after a reset
        fmu.do_step(0.0, DT)


@needs_cc
@pytest.mark.parametrize("version", [2, 3])
def test_non_finite_state_is_a_run_error_not_a_crash(fmus, version):
    with FmuPlant(fmus[version]) as fmu:
        fmu.set_inputs(np.array([math.nan]))
        with pytest.raises(RunError, match=r"t = 0\.2 s.*non-finite"):
            fmu.do_step(0.2, DT)


def test_twin_fails_the_same_way():
    twin = KinematicBicycle({"fail_at_time": 0.5})
    with pytest.raises(RunError, match=r"t = 0\.5 s"):
        for k in range(100):
            twin.do_step(k * DT, DT)
    assert k == 50


@needs_cc
@pytest.mark.parametrize(
    ("kwargs", "error", "pattern"),
    [
        ({"parameters": {"vv": 25.0}}, ScenarioError, r"unknown parameter 'vv' \(did you mean 'v'\?\)"),
        ({"parameters": {"x": 1.0}}, ScenarioError, r"'x' is not a parameter.*did you mean 'x0'"),
        ({"mapping": {"delta": "steer"}}, ScenarioError,
         r"input signal 'delta' is mapped to FMU variable 'steer', which does not exist"),
        ({"inputs": ("delt",)}, ScenarioError, r"no FMU variable 'delt'.*did you mean 'delta'"),
        ({"mapping": {"delta": "theta"}}, ModelError,
         r"'theta' \(for input signal 'delta'\) has causality 'output'; an input needs causality 'input'"),
        ({"outputs": ("x", "delta")}, ModelError,
         r"'delta' \(for output signal 'delta'\) has causality 'input'"),
        ({"mapping": {"speed": "v"}}, ScenarioError, r"signal 'speed', which is neither an input"),
        ({"parameters": {"l": -1.0}}, ScenarioError,
         r"rejected parameters l=-1.*l must be a finite length > 0"),
    ],
)
def test_configuration_errors_are_one_line(fmus, kwargs, error, pattern):
    with pytest.raises(error) as info:
        FmuPlant(fmus[3], **kwargs)
    message = str(info.value)
    assert "\n" not in message and str(fmus[3]) in message
    assert re.search(pattern, message), message


@needs_cc
def test_wrong_type_is_a_model_error(fmus, tmp_path):
    def add_integer_input(xml: str) -> str:
        return xml.replace("</ModelVariables>", '<Int32 name="gear" valueReference="12" '
                           'causality="input" variability="discrete" start="1"/></ModelVariables>')

    path = _edited(fmus[3], tmp_path / "typed.fmu", add_integer_input)
    with pytest.raises(ModelError, match=r"'gear' \(for input signal 'delta'\) has type Int32; "
                                         r"signals must be Float64"):
        FmuPlant(path, mapping={"delta": "gear"})


@needs_cc
def test_model_exchange_only_and_old_versions_are_refused(fmus, tmp_path):
    me = _edited(fmus[2], tmp_path / "me.fmu", lambda x: re.sub(
        r"<CoSimulation(.*?)>.*?</CoSimulation>", r"<ModelExchange\1/>", x, flags=re.S)
        .replace('canHandleVariableCommunicationStepSize="true"', ""))
    with pytest.raises(ModelError, match="no Co-Simulation interface.*run it through Model "
                                         "Exchange"):
        FmuPlant(me)
    old = _edited(fmus[2], tmp_path / "old.fmu", lambda x: x.replace('fmiVersion="2.0"',
                                                                    'fmiVersion="1.0"'))
    with pytest.raises(ModelError, match="FMI version 1.0 is not supported"):
        FmuPlant(old)


def test_not_an_fmu(tmp_path):
    text = tmp_path / "plant.fmu"
    text.write_text("hello")
    with pytest.raises(ModelError, match="not an FMU"):
        FmuPlant(text)
    empty = tmp_path / "empty.fmu"
    with zipfile.ZipFile(empty, "w") as zf:
        zf.writestr("readme.txt", "no model here")
    with pytest.raises(ModelError, match="no modelDescription.xml"):
        FmuPlant(empty)
    with pytest.raises(ModelError, match="no such FMU file"):
        FmuPlant(tmp_path / "missing.fmu")


@needs_cc
def test_mapping_renames_signals(fmus, tmp_path):
    renamed = _edited(fmus[3], tmp_path / "steer.fmu",
                      lambda x: x.replace('name="delta"', 'name="steer"'))
    with FmuPlant(renamed, mapping={"delta": "steer"}) as fmu:
        assert fmu.inputs == ("delta",)
        a = _run(fmu, 200)
    np.testing.assert_allclose(a, _run(KinematicBicycle(), 200), rtol=0, atol=1e-12)


@needs_cc
def test_describe_fmu_lists_version_interfaces_binaries_sources_variables(fmus):
    text = describe_fmu(fmus[3])
    assert "FMI version   3.0" in text and "Co-Simulation" in text
    assert "x86_64-linux" in text or "linux" in text
    assert "sources       yes" in text and "model.c" in text
    row = next(line for line in text.splitlines() if line.strip().startswith("v "))
    assert row.split()[:5] == ["v", "parameter", "fixed", "Float64", "30"]


def test_lead_vehicle_position_comes_from_the_end_time():
    lead = LeadVehicle(x0=50.0, y0=2.5, v=20.0)
    assert isinstance(lead, Plant) and lead.inputs == ()
    for k in range(N_STEPS):
        lead.set_inputs(np.zeros(0))
        lead.do_step(k * DT, DT)
    np.testing.assert_array_equal(lead.get_outputs(), [50.0 + 20.0 * (N_STEPS * DT), 2.5, 20.0])
    lead.reset()
    assert lead.get_outputs()[0] == 50.0


def test_twin_checks_parameters_like_the_fmu():
    with pytest.raises(ScenarioError, match=r"unknown parameter 'vv' \(did you mean 'v'\?\)"):
        KinematicBicycle({"vv": 1.0})
    with pytest.raises(ScenarioError, match="l must be a finite length > 0"):
        KinematicBicycle({"l": 0.0})
    with pytest.raises(ScenarioError, match="did you mean 'lead-vehicle'"):
        load_plant("lead-vehicel", source="s.toml")


def test_a_closed_plant_refuses_to_step_instead_of_crashing(tmp_path):
    from testbench.core.errors import RunError

    plant = FmuPlant(build_fmu("kinematic-bicycle", 3, tmp_path))
    plant.close()
    with pytest.raises(RunError, match="plant 'plant' is closed"):
        plant.do_step(0.0, 0.01)
    with pytest.raises(RunError, match="plant 'plant' is closed"):
        plant.get_outputs()
    with pytest.raises(RunError, match="plant 'plant' is closed"):
        plant.reset()
    plant.close()  # closing twice is harmless


@needs_cc
def test_an_fmu_replaced_at_the_same_path_is_read_anew(fmus, tmp_path):
    """Model descriptions are parsed once per file and process: another FMU written to the
    same path (a rebuild, an export) must be read as itself, not as the one before."""
    from testbench.fmi.description import read_fmu

    path = tmp_path / "plant.fmu"
    path.write_bytes(fmus[3].read_bytes())
    assert read_fmu(path).fmi_major == 3
    path.write_bytes(fmus[2].read_bytes())
    assert read_fmu(path).fmi_major == 2
    path.write_bytes(_edited(fmus[2], tmp_path / "edited.fmu",
                             lambda xml: xml.replace('name="delta"', 'name="steer"')).read_bytes())
    names = {v.name for v in read_fmu(path).description.modelVariables}
    assert "steer" in names and "delta" not in names


@pytest.mark.parametrize("version", [2, 3])
def test_the_fmu_classes_declare_every_function_as_fmpy_does(fmus, version, tmp_path):
    """``testbench.fmi.fmpy_classes`` binds the library without ``inspect`` (a run's start):
    each FMI function must get fmpy's own argument names, argtypes and restype, for
    Co-Simulation and Model Exchange, or a call converts its arguments otherwise."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model, FMU2Slave
    from fmpy.fmi3 import FMU3Model, FMU3Slave

    from testbench.fmi import fmpy_classes

    extract(str(fmus[version]), unzipdir=str(tmp_path))
    md = read_model_description(str(fmus[version]))
    pairs = {2: ((FMU2Slave, fmpy_classes.Fmi2Slave), (FMU2Model, fmpy_classes.Fmi2Model)),
             3: ((FMU3Slave, fmpy_classes.Fmi3Slave), (FMU3Model, fmpy_classes.Fmi3Model))}
    for theirs, ours in pairs[version]:
        part = md.coSimulation if "Slave" in theirs.__name__ else md.modelExchange
        made = [cls(guid=md.guid, unzipDirectory=str(tmp_path),
                    modelIdentifier=part.modelIdentifier) for cls in (theirs, ours)]
        declared = [{name: (f.argnames, f.argtypes, f.restype) for name, f in m._functions.items()}
                    for m in made]
        assert len(declared[0]) > 30 and declared[1] == declared[0]
        assert isinstance(made[1], theirs)
        for m in made:
            m.freeLibrary()


def test_a_builtin_build_is_extracted_once_and_two_live_instances_keep_their_own_state(
        monkeypatch, tmp_path):
    """``testbench.fmi.unpacked``: a built-in build's files are kept beside it for the next
    instance (no extraction then), but two instances alive at once in one process must not
    share one loaded library (its static state): the second gets its own copy. A cache of
    its own: an instance an earlier test of this process keeps alive (a plant pool's) would
    hold the shared cache's kept folder, and rightly send this test's first to a copy."""
    from testbench.fmi import unpacked
    from testbench.fmi.build import cached_fmu

    monkeypatch.setenv("TESTBENCH_CACHE_DIR", str(tmp_path / "cache"))
    path = cached_fmu("kinematic-bicycle", 3)
    FmuPlant.open(path, _bicycle_options()).close()  # makes the kept folder if none yet
    kept = [path.with_name(path.name + ".files")]
    assert (kept[0] / "modelDescription.xml").is_file()

    def no_extraction(*args, **kwargs):
        raise AssertionError("extracted again")

    real_extract = unpacked.extract
    monkeypatch.setattr(unpacked, "extract", no_extraction)
    first = FmuPlant.open(path, _bicycle_options())
    assert Path(first._tmpdir) == kept[0]
    monkeypatch.setattr(unpacked, "extract", real_extract)
    second = FmuPlant.open(path, _bicycle_options())
    assert Path(second._tmpdir) != kept[0] and Path(second._tmpdir).is_dir()
    for plant in (first, second):
        plant.reset()
    start = second.get_outputs()
    for k in range(50):
        first.set_inputs(np.array([0.1]))
        first.do_step(k * DT, DT)
    assert first.get_outputs()[1] > start[1] + 1e-3  # it turned
    np.testing.assert_array_equal(second.get_outputs(), start)  # the other did not move
    second_files = Path(second._tmpdir)
    first.close()
    second.close()
    assert kept[0].is_dir() and not second_files.exists()


def _bicycle_options():
    from testbench.fmi.options import FmuOptions

    return FmuOptions(inputs=("delta",), outputs=("x", "y", "theta"))
