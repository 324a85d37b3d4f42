"""Broken FMUs fail well: one line that names the file and the problem and says what to do.

Bad input (an FMU that cannot be used) exits with 2 before the run; an FMU that breaks
during the run exits with 1 and leaves its recording and summary complete up to that tick.
Each case runs through the API (``testbench.run``) and the CLI (``testbench.cli.main`` in
process, which is what ``python -m testbench`` calls; a few also as a real subprocess),
for FMI 2 and FMI 3. The broken FMUs come from ``tests/fmu_corpus.py``.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

import fmu_corpus as corpus
import testbench
from testbench.cli import main
from testbench.core.errors import ModelError, ScenarioError
from testbench.fmi.build import build_fmu, find_c_compiler
from testbench.recording import read_recording, read_texts

pytestmark = pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")

VERSIONS = (2, 3)


class Corpus:
    """The good FMUs of the session and every broken variant, each made once on demand."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.good = {v: build_fmu("kinematic-bicycle", v, root / "good") for v in VERSIONS}
        self._made: dict[tuple[str, int], Path] = {}

    def get(self, name: str, version: int) -> Path:
        key = (name, version)
        if key not in self._made:
            target = self.root / "broken" / f"{name}-fmi{version}.fmu"
            target.parent.mkdir(parents=True, exist_ok=True)
            MAKERS[name](self.good[version], target)
            self._made[key] = target
        return self._made[key]


MAKERS: dict[str, Callable[[Path, Path], Path]] = {
    "text": lambda _good, target: corpus.text_file(target),
    "truncated": corpus.truncated,
    "corrupted": corpus.corrupted,
    "no_model_description": corpus.no_model_description,
    "malformed_xml": corpus.malformed_xml,
    "fmi1": corpus.fmi1,
    "corrupted_binary": corpus.corrupted_binary,
    "model_exchange_only": corpus.model_exchange_only,
    "source_only": corpus.no_binaries,
    "no_binaries_no_sources": lambda good, target: corpus.no_binaries(good, target, False),
    "other_platform": corpus.other_platform,
    "renamed_delta": corpus.renamed_variable,
    "causality_swapped": corpus.causality_swapped,
    "integer_delta": corpus.integer_delta,
    "token_mismatch": corpus.token_mismatch,
    "copy": corpus.copy,
    "discard": corpus.discard_build,
    "nan": corpus.nan_build,
}


@pytest.fixture(scope="session")
def fmu_corpus(tmp_path_factory: pytest.TempPathFactory) -> Corpus:
    if find_c_compiler() is None:
        pytest.skip("needs a C compiler")
    return Corpus(tmp_path_factory.mktemp("fmu-corpus"))


def cli(capsys: pytest.CaptureFixture, *args: str) -> tuple[int, str, str]:
    """``testbench ARGS`` in this process: exit code, stdout, stderr."""
    capsys.readouterr()
    try:
        code = main(list(args))
    except SystemExit as exit_:  # argparse usage errors
        code = exit_.code
    out, err = capsys.readouterr()
    return code, out, err


def one_line(err: str, prefix: str) -> str:
    """The single stderr line, which must start with ``prefix`` (and be no traceback)."""
    assert "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(prefix), err
    return lines[0]


# --- bad FMUs: exit code 2 before the run ------------------------------------------------------

# name -> (error class, words the message must hold, per FMI version where they differ).
# Every message also names the file; the last words are the "what to do".
BEFORE_THE_RUN = {
    "text": (ModelError, ["not an FMU", "zip archive", "check the path"]),
    "truncated": (ModelError, ["damaged FMU", "truncated", "download or export the FMU again"]),
    "corrupted": (ModelError, ["damaged FMU", "modelDescription.xml", "export the FMU again"]),
    "no_model_description": (ModelError, ["no modelDescription.xml", "export the model"]),
    "malformed_xml": (ModelError, ["modelDescription.xml is not valid XML", "line",
                                   "fix the file or export the FMU again"]),
    "fmi1": (ModelError, ["FMI version 1.0 is not supported", "use an FMI 2.0 or 3.0 FMU"]),
    "corrupted_binary": (ModelError, ["damaged FMU", "cannot extract", "export the FMU again"]),
    "source_only": (ModelError, ["no binary for this platform", "carries C sources",
                                 "testbench fmu build {path}"]),
    "no_binaries_no_sources": (ModelError, ["no binary for this platform", "binaries for: none",
                                            "no sources", "export the FMU for this platform"]),
    "other_platform": (ModelError, ["no binary for this platform", "binaries for: win64|x86_64-"
                                    "windows", "export the FMU for this platform"]),
    "renamed_delta": (ScenarioError, ["no FMU variable 'delta' for input signal 'delta'", "steer",
                                      'plant.map.delta = "<variable>"']),
    "causality_swapped": (ModelError, ["FMU variable 'delta'", "has causality 'output'",
                                       "an input needs causality 'input'", "plant.map.delta"]),
    "integer_delta": (ModelError, ["FMU variable 'delta'", "has type Integer|has type Int32",
                                   "signals must be Real|signals must be Float64",
                                   "plant.map.delta"]),
    "token_mismatch": (ModelError, ["cannot instantiate the FMU",
                                    "GUID does not match|instantiationToken does not match",
                                    "export or build it again"]),
}


def check_words(line: str, words: list[str], path: Path) -> None:
    """Each entry of ``words`` ("a|b": either) is in ``line``, and so is the file's path."""
    assert str(path) in line, line
    for word in words:
        options = [w.replace("{path}", str(path)) for w in word.split("|")]
        assert any(o in line for o in options), f"{options} not in: {line}"


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", list(BEFORE_THE_RUN))
def test_bad_fmu_is_one_line_and_exit_code_2(fmu_corpus, capsys, tmp_path, name, version):
    if name == "text" and version == 3:
        pytest.skip("a text file has no FMI version")
    path = fmu_corpus.get(name, version)
    error_class, words = BEFORE_THE_RUN[name]

    with pytest.raises(error_class) as info:  # the API
        testbench.run(str(path), "pid", "lane-change", record=False)
    check_words(str(info.value), words, path)
    assert "\n" not in str(info.value)

    out = tmp_path / "run.rrd"
    code, _, err = cli(capsys, "run", str(path), "--scenario", "lane-change", "--out", str(out))
    assert code == 2, err
    check_words(one_line(err, "testbench: error: "), words, path)
    assert not out.exists(), "nothing is recorded when the run cannot start"


# The archive itself is unusable: inspect says so as one line. The rest are readable FMUs
# that inspect describes, showing what is wrong.
UNREADABLE = ("text", "truncated", "corrupted", "no_model_description", "malformed_xml", "fmi1")
READABLE_SHOWS = {
    "model_exchange_only": ["Model Exchange", "3 states"],
    "source_only": ["binaries      none", "sources       yes"],
    "no_binaries_no_sources": ["binaries      none", "sources       no"],
    "other_platform": [": no)"],
    "renamed_delta": ["steer"],
    "integer_delta": ["delta", "Int"],
    "corrupted_binary": ["Co-Simulation"],
    "token_mismatch": ["Co-Simulation"],
}


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name", [*UNREADABLE, *READABLE_SHOWS])
def test_inspect_a_bad_fmu(fmu_corpus, capsys, name, version):
    if name == "text" and version == 3:
        pytest.skip("a text file has no FMI version")
    path = fmu_corpus.get(name, version)
    code, out, err = cli(capsys, "inspect", str(path))
    if name in UNREADABLE:
        assert code == 2, err
        check_words(one_line(err, "testbench: error: "), BEFORE_THE_RUN[name][1], path)
    else:
        assert code == 0 and err == "", err
        for word in READABLE_SHOWS[name]:
            assert word in out, f"{word!r} not in:\n{out}"


@pytest.mark.parametrize("version", VERSIONS)
def test_the_advice_for_a_source_fmu_works(fmu_corpus, capsys, tmp_path, version):
    """'build one with `testbench fmu build PATH`' -- and then it runs."""
    path = tmp_path / f"source-fmi{version}.fmu"
    corpus.copy(fmu_corpus.get("source_only", version), path)
    code, _, err = cli(capsys, "run", str(path), "--scenario", "lane-change", "--no-record")
    assert code == 2 and f"testbench fmu build {path}" in err
    code, out, err = cli(capsys, "fmu", "build", str(path))
    assert code == 0, err
    code, out, err = cli(capsys, "run", str(path), "--scenario", "lane-change", "--no-record")
    assert code == 0, err


@pytest.mark.parametrize("version", VERSIONS)
def test_a_renamed_variable_is_fixed_by_the_mapping(fmu_corpus, capsys, version):
    path = fmu_corpus.get("renamed_delta", version)
    code, _, err = cli(capsys, "run", str(path), "--scenario", "lane-change", "--no-record",
                       "--map", "delta=steer")
    assert code == 0, err
    code, _, err = cli(capsys, "run", str(path), "--scenario", "lane-change", "--no-record",
                       "--map", "delta=stear")
    assert code == 2
    line = one_line(err, "testbench: error: ")
    check_words(line, ["mapped to FMU variable 'stear', which does not exist",
                       "did you mean 'steer'?"], path)


@pytest.mark.parametrize("version", VERSIONS)
def test_a_mapping_to_a_missing_or_wrong_variable(fmu_corpus, capsys, version):
    path = fmu_corpus.good[version]
    for mapping, words in [
        ("delta=nothere", ["input signal 'delta' is mapped to FMU variable 'nothere', which "
                           "does not exist"]),
        ("delta=v", ["FMU variable 'v' (for input signal 'delta') has causality 'parameter'",
                     "plant.map.delta"]),
        ("y=delta", ["FMU variable 'delta' (for output signal 'y') has causality 'input'"]),
        ("speed=v", ["signal 'speed', which is neither an input"]),
    ]:
        code, _, err = cli(capsys, "run", str(path), "--scenario", "lane-change", "--no-record",
                           "--map", mapping)
        assert code == 2, (mapping, err)
        check_words(one_line(err, "testbench: error: "), words, path)


def test_a_bad_fmu_in_a_real_process(fmu_corpus, tmp_path):
    """The same through ``python -m testbench`` (nothing but the exit code and stderr)."""
    for name in ("truncated", "token_mismatch"):
        path = fmu_corpus.get(name, 3)
        done = subprocess.run([sys.executable, "-m", "testbench", "run", str(path), "--scenario",
                               "lane-change", "--out", str(tmp_path / "r.rrd")],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == 2, done.stderr
        check_words(one_line(done.stderr, "testbench: error: "), BEFORE_THE_RUN[name][1], path)
        done = subprocess.run([sys.executable, "-m", "testbench", "inspect", str(path)],
                              capture_output=True, text=True, timeout=120)
        assert done.returncode == (2 if name in UNREADABLE else 0), done.stderr
        assert "Traceback" not in done.stderr


# --- failures during the run: exit code 1, nothing lost ----------------------------------------

# name -> (corpus FMU, --set overrides, words of the failure, last recorded time)
DURING_THE_RUN = {
    # the real FMU's built-in fault injection: doStep returns error from t = 0.5 s
    "dostep_error": ("copy", ["plant.fail_at_time=0.5"],
                     ["doStep from t = 0.5 s", "status error", "injected failure"], 0.5),
    # patched sources: doStep returns discard from t = 0.5 s
    "dostep_discard": ("discard", ["plant.fail_at_time=0.5"],
                       ["doStep from t = 0.5 s", "status discard"], 0.5),
    # patched sources: doStep returns OK but y is NaN after the step from t = 0.5 s
    "nan_output": ("nan", ["plant.fail_at_time=0.5"],
                   ["t = 0.51 s", "output y of 'plant'", "not finite"], 0.5),
    # the real FMU at v = 1e308: the state overflows in the first step, the FMU says so
    "overflow": ("copy", ["plant.v=1e308"], ["doStep from t = 0 s", "non-finite"], 0.0),
}


def check_kept(out: Path, failure_words: list[str], last_time: float) -> None:
    """The .rrd ends at ``last_time`` with every row before it; the summary says why."""
    summary = json.loads(out.with_name(out.stem + ".summary.json").read_text())
    assert summary["completed"] is False
    for word in failure_words:
        assert word in summary["failure"], summary["failure"]
    assert summary["simulated_time"] == pytest.approx(last_time)
    series = read_recording(out)
    expected = np.round(np.arange(round(last_time / 0.01) + 1) * 0.01, 9)
    for signal in ("x", "y", "theta", "delta"):
        times, values = series[f"signals/{signal}"]
        np.testing.assert_allclose(times, expected, atol=1e-9)
        assert np.all(np.isfinite(values))
    status = read_texts(out)["run/status"][-1][1]
    assert "failed" in status and failure_words[-1] in status


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("case", list(DURING_THE_RUN))
def test_a_failure_during_the_run_keeps_everything_up_to_it(fmu_corpus, capsys, tmp_path,
                                                            case, version):
    name, overrides, words, last_time = DURING_THE_RUN[case]
    path = fmu_corpus.get(name, version)
    sets = [a for o in overrides for a in ("--set", o)]

    api_out = tmp_path / "api.rrd"
    result = testbench.run(str(path), "pid", "lane-change", overrides=overrides, out=api_out)
    assert not result.ok and not result.summary.completed
    for word in words:
        assert word in result.failure, result.failure
    assert result.times[-1] == pytest.approx(last_time)
    assert np.all(np.isfinite(result.signals["y"]))
    check_kept(api_out, words, last_time)

    out = tmp_path / "cli.rrd"
    code, stdout, err = cli(capsys, "run", str(path), "--scenario", "lane-change", "--out",
                            str(out), *sets)
    assert code == 1, err
    line = one_line(err, "testbench: run failed: ")
    for word in words:
        assert word in line, line
    assert "completed" in stdout and "failure" in stdout  # the summary table says so too
    check_kept(out, words, last_time)


def test_a_run_failure_in_a_real_process(fmu_corpus, tmp_path):
    path = fmu_corpus.get("nan", 2)
    out = tmp_path / "nan.rrd"
    done = subprocess.run([sys.executable, "-m", "testbench", "run", str(path), "--scenario",
                           "lane-change", "--out", str(out), "--set", "plant.fail_at_time=0.5"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 1, done.stderr
    one_line(done.stderr, "testbench: run failed: ")
    check_kept(out, DURING_THE_RUN["nan_output"][2], 0.5)


@pytest.mark.parametrize("version", VERSIONS)
def test_the_corpus_fmus_are_otherwise_healthy(fmu_corpus, version):
    """The patched builds fail only where told to: without fail_at_time they run through,
    and agree with the unpatched FMU (so the tests above test the failure, not a bad build)."""
    runs = [testbench.run(str(fmu_corpus.get(name, version)), "pid", "lane-change", record=False)
            for name in ("copy", "discard", "nan")]
    assert all(r.ok for r in runs)
    for other in runs[1:]:
        assert np.array_equal(other.signals["y"], runs[0].signals["y"])


# --- `testbench fmu build` on the broken ones --------------------------------------------------

@pytest.mark.parametrize("name, words", [
    ("text", ["not an FMU"]),
    ("truncated", ["damaged FMU"]),
    ("corrupted", ["damaged FMU"]),
    ("corrupted_binary", ["damaged FMU", "cannot extract"]),
    ("malformed_xml", ["not valid XML"]),
    ("fmi1", ["FMI version 1.0"]),
    ("model_exchange_only", ["no Co-Simulation interface"]),
    ("no_binaries_no_sources", ["no source file list", "cannot be compiled"]),
])
def test_building_a_bad_fmu_is_one_line(fmu_corpus, capsys, tmp_path, name, words):
    path = fmu_corpus.get(name, 3)
    code, _, err = cli(capsys, "fmu", "build", str(path), "--out", str(tmp_path))
    assert code == 2, err
    check_words(one_line(err, "testbench: error: "), words, path)


# --- a Model Exchange-only FMU runs through the master's own integrator -----------------------

@pytest.mark.parametrize("version", [2, 3])
def test_a_model_exchange_only_fmu_runs_and_matches_co_simulation(fmu_corpus, version):
    path = fmu_corpus.get("model_exchange_only", version)
    me = testbench.run(plant=str(path), controller="pid", scenario="lane-change", record=False)
    cs = testbench.run(plant=str(fmu_corpus.good[version]), controller="pid",
                       scenario="lane-change", record=False)
    assert me.ok, me.failure
    np.testing.assert_allclose(me.signals["y"], cs.signals["y"], rtol=0, atol=1e-9)
    with pytest.raises(ModelError, match=r"no Co-Simulation interface.*interface 'me'"):
        testbench.run(plant=str(path), controller="pid", scenario="lane-change", record=False,
                      overrides=['plant.interface="cs"'])
