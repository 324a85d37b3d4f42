"""Building the kinematic bicycle FMU: valid FMI 2/3 source+binary FMUs, the cache, errors."""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

import models
from testbench.core.errors import ModelError, ScenarioError
from testbench.fmi.build import (
    NoCompilerError,
    build_fmu,
    cached_fmu,
    find_c_compiler,
    source_hash,
)
from testbench.fmi import build, description
from testbench.fmi.cs_plant import FmuPlant
from testbench.fmi.description import read_fmu
from testbench.assembly.plants import load_plant

pytestmark = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")

SOURCE_DIR = models.BUILTIN_MODELS["kinematic-bicycle"].source_dir


@pytest.fixture(scope="module")
def cache(tmp_path_factory: pytest.TempPathFactory):
    """A private cache directory for this module, so builds never touch ~/.cache."""
    path = tmp_path_factory.mktemp("cache")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("TESTBENCH_CACHE_DIR", str(path))
        yield path


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> dict[int, Path]:
    out = tmp_path_factory.mktemp("built")
    return {v: build_fmu("kinematic-bicycle", v, out) for v in (2, 3)}


@pytest.fixture
def no_compiler(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """A PATH without any compiler (the fault injected: no mock of our own code)."""
    empty = tmp_path / "empty-bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.delenv("CC", raising=False)


def _with_sources(monkeypatch: pytest.MonkeyPatch, source_dir: Path) -> None:
    """Point the built-in model at a copy of its sources."""
    spec = models.BUILTIN_MODELS["kinematic-bicycle"]
    monkeypatch.setitem(models.BUILTIN_MODELS, "kinematic-bicycle",
                        dataclasses.replace(spec, source_dir=source_dir))


@pytest.mark.parametrize("version", [2, 3])
def test_built_fmu_validates_and_carries_sources_and_binary(built, version):
    path = built[version]
    assert validate_fmu(str(path)) == []
    names = set(zipfile.ZipFile(path).namelist())
    platform = fmpy.platform if version == 2 else fmpy.platform_tuple
    assert f"binaries/{platform}/kinematic_bicycle{fmpy.sharedLibraryExtension}" in names
    assert {"modelDescription.xml", "sources/model.c", "sources/model.h",
            "sources/model_api.c", "sources/model_api.h", f"sources/fmi{version}_api.c"} <= names
    assert ("sources/buildDescription.xml" in names) == (version == 3)
    assert "c-code" in fmpy.supported_platforms(str(path))


@pytest.mark.parametrize("version", [2, 3])
def test_simulate_fmu_constant_steering_gives_the_analytic_circle(built, version):
    delta, v, l, y0 = 0.02, 30.0, 4.7, 2.5
    signal = np.array([(0.0, delta), (12.0, delta)], dtype=[("time", float), ("delta", float)])
    result = fmpy.simulate_fmu(str(built[version]), stop_time=12.0, output_interval=0.01,
                               input=signal, output=["x", "y", "theta"])
    t = result["time"]
    radius = l / math.tan(delta)
    theta = v * t / radius
    assert len(t) == 1201
    np.testing.assert_allclose(result["theta"], theta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(result["x"], radius * np.sin(theta), rtol=0, atol=1e-9)
    np.testing.assert_allclose(result["y"], y0 + radius * (1 - np.cos(theta)), rtol=0, atol=1e-9)


def test_cache_hit_does_not_rebuild(cache, monkeypatch, tmp_path):
    first = cached_fmu("kinematic-bicycle", 3)
    stamp = first.stat().st_mtime_ns
    assert first.parent.parent == cache
    # Without any compiler, the cached FMU is still found and left untouched.
    empty = tmp_path / "empty-bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.delenv("CC", raising=False)
    assert cached_fmu("kinematic-bicycle", 3) == first
    assert first.stat().st_mtime_ns == stamp
    assert [p.name for p in first.parent.iterdir() if p.name.startswith(".")] == []


def test_cache_rebuilds_after_a_source_edit(cache, monkeypatch, tmp_path):
    before = cached_fmu("kinematic-bicycle", 2)
    copy = tmp_path / "src"
    shutil.copytree(SOURCE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    with open(copy / "model.c", "a") as handle:
        handle.write("\n/* an edit */\n")
    _with_sources(monkeypatch, copy)
    after = cached_fmu("kinematic-bicycle", 2)
    assert after != before and after.is_file() and before.is_file()


@pytest.mark.parametrize("shared", ["fmi2_api.c", "model_api.h"])
def test_source_hash_covers_the_shared_fmi_layer(monkeypatch, tmp_path, shared):
    before = source_hash("steering-actuator", 2)
    copy = tmp_path / "fmi_common"
    shutil.copytree(models.FMI_COMMON_DIR, copy)
    with open(copy / shared, "a") as handle:
        handle.write("\n/* an edit */\n")
    monkeypatch.setattr(models, "FMI_COMMON_DIR", copy)
    assert source_hash("steering-actuator", 2) != before


def test_no_compiler_raises_one_line_model_error(no_compiler, tmp_path):
    assert find_c_compiler() is None
    with pytest.raises(NoCompilerError) as info:
        build_fmu("kinematic-bicycle", 3, tmp_path)
    assert isinstance(info.value, ModelError)
    assert "no C compiler" in str(info.value) and "\n" not in str(info.value)


def test_no_compiler_falls_back_to_the_python_twin_with_a_notice(no_compiler, monkeypatch,
                                                                tmp_path, capsys):
    monkeypatch.setenv("TESTBENCH_CACHE_DIR", str(tmp_path / "empty-cache"))
    plant = load_plant("kinematic-bicycle", {"v": 25.0})
    assert type(plant).__name__ == "KinematicBicycle"
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no C compiler" in err[0] and "Python twin" in err[0]


def test_prefer_python_forces_the_twin(cache, capsys):
    plant = load_plant("kinematic-bicycle", prefer="python")
    assert type(plant).__name__ == "KinematicBicycle"
    assert capsys.readouterr().err == ""


def test_compiler_error_names_the_file_and_the_first_error(monkeypatch, tmp_path):
    copy = tmp_path / "src"
    shutil.copytree(SOURCE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    text = (copy / "model.c").read_text()
    assert "s[VR_TIME] = t + dt;" in text
    (copy / "model.c").write_text(text.replace("s[VR_TIME] = t + dt;", "s[VR_TIME] = t + dt"))
    _with_sources(monkeypatch, copy)
    with pytest.raises(ModelError) as info:
        build_fmu("kinematic-bicycle", 3, tmp_path / "out")
    message = str(info.value)
    assert "\n" not in message
    assert f"{copy}/model.c:" in message and "error" in message
    assert not (tmp_path / "out" / "kinematic-bicycle-fmi3.fmu").exists()


def test_unknown_model_and_version_are_scenario_errors(tmp_path):
    with pytest.raises(ScenarioError, match="did you mean 'kinematic-bicycle'"):
        build_fmu("kinematic-bicyle", 3, tmp_path)
    with pytest.raises(ScenarioError, match="FMI version 1"):
        build_fmu("kinematic-bicycle", 1, tmp_path)
    with pytest.raises(ScenarioError, match="Python-only"):
        build_fmu("lead-vehicle", 3, tmp_path)


def test_source_fmu_without_binary_can_be_built(built, tmp_path):
    """A third-party source FMU: refused with a hint, then compiled by build_fmu(path)."""
    stripped = tmp_path / "third_party.fmu"
    with zipfile.ZipFile(built[3]) as src, zipfile.ZipFile(stripped, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item))
    with pytest.raises(ModelError, match="no binary for this platform.*testbench fmu build"):
        FmuPlant(stripped)
    out = build_fmu(str(stripped), out_dir=tmp_path / "out")
    assert out == tmp_path / "out" / "third_party.fmu"
    assert validate_fmu(str(out)) == []
    with FmuPlant(out, {"v": 10.0}) as plant:
        plant.set_inputs(np.array([0.0]))
        plant.do_step(0.0, 0.5)
        assert plant.get_outputs()[0] == pytest.approx(5.0, abs=1e-12)


def test_build_is_written_atomically(built):
    """No temporary files are left next to the result."""
    leftovers = [p for p in built[3].parent.iterdir() if p.suffix == ".tmp"]
    assert leftovers == [] and os.path.getsize(built[3]) > 0


def test_cache_rebuilds_after_an_edit_in_place_in_the_same_process(cache, monkeypatch, tmp_path):
    """The source hash is remembered per process (a sweep asks for it at every point): an
    edit of a source the process has already hashed must still build a new FMU."""
    copy = tmp_path / "src"
    shutil.copytree(SOURCE_DIR, copy, ignore=shutil.ignore_patterns("__pycache__"))
    _with_sources(monkeypatch, copy)
    before = cached_fmu("kinematic-bicycle", 2)
    assert cached_fmu("kinematic-bicycle", 2) == before
    with open(copy / "model.h", "a") as handle:
        handle.write("\n/* an edit */\n")
    after = cached_fmu("kinematic-bicycle", 2)
    assert after != before and after.is_file()
    assert after.name.split("-")[-1] == source_hash("kinematic-bicycle", 2)[:16] + ".fmu"


def test_two_source_trees_sharing_the_cache_each_keep_their_stamp(cache, tmp_path,
                                                                   monkeypatch):
    """Two checkouts (or a branch switched back and forth) using one cache: neither may
    make the other hash its sources again (an XML parse and every file read) at each run."""
    trees = [tmp_path / "one", tmp_path / "two"]
    for tree in trees:
        shutil.copytree(SOURCE_DIR, tree, ignore=shutil.ignore_patterns("__pycache__"))
    built = []
    for tree in trees:
        _with_sources(monkeypatch, tree)
        built.append(cached_fmu("kinematic-bicycle", 2))
    build._HASHES.clear()  # the next process

    def refuse(*_):
        raise AssertionError("the sources were hashed again")
    monkeypatch.setattr(build, "source_hash", refuse)
    for tree, fmu in zip(trees, built):
        _with_sources(monkeypatch, tree)
        assert cached_fmu("kinematic-bicycle", 2) == fmu


def test_a_damaged_or_stale_kept_description_or_stamp_is_not_believed(cache):
    """A built FMU's parsed description and its source stamp are kept beside it for the
    next process; garbage there, or a description of another FMU, must not be used."""
    target = cached_fmu("steering-actuator", 3)
    kept = target.with_name(target.name + ".description")
    stamps = target.parent / "steering-actuator-fmi3.stamps"
    assert kept.is_file() and stamps.is_file()
    truth = {v.name for v in read_fmu(target).description.modelVariables}
    other = cached_fmu("kinematic-bicycle", 3)
    for garbage in (b"not a pickle", other.with_name(other.name + ".description").read_bytes()):
        kept.write_bytes(garbage)
        stamps.write_text('["not", "a", "dict"]')
        description._READ.clear()
        build._HASHES.clear()
        assert cached_fmu("steering-actuator", 3) == target
        assert {v.name for v in read_fmu(target).description.modelVariables} == truth
