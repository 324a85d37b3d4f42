"""``testbench falsify``: the real command on small budgets, its outputs read back.

The failing case is the study's: the paper's PID under a measurement delay of y collides
(delay about 0.09-0.13 s); the search gets the delay and the lead car's speed.
"""

from __future__ import annotations

import json
import tomllib

import matplotlib.image
import pyarrow.parquet as pq
import pytest

import testbench
from testbench.cli import main
from testbench.studies.falsify import FalsifyOptions, falsify, load_falsify_study
from testbench.studies.falsify.outputs import to_toml

DELAY_STUDY = """\
scenario = "overtake"
controller = "pid"
set = ['faults=[{kind = "delay", signal = "y", delay = 0.0}]']

[search]
"faults.0.delay" = {min = 0.0, max = 0.12}
"lead.v" = {min = 15.0, max = 25.0}

[falsify]
requirement = "no-collision"
budget = 12
batch = 4
optimizer = "OnePlusOne"
seed = 3
stop_at_violation = true
"""


def write(tmp_path, text=DELAY_STUDY, name="delay.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_falsify_finds_the_collision_and_the_scenario_it_writes_replays_it_exactly(
        tmp_path, capsys):
    study = write(tmp_path)
    out = tmp_path / "out"
    assert main(["falsify", str(study), "--workers", "2", "--out", str(out)]) == 3  # falsified
    printed = capsys.readouterr().out
    figures = json.loads((out / "result.json").read_text())
    cma = figures["methods"]["OnePlusOne"]
    assert cma["first_violation"] is not None and cma["best_robustness"] < 0
    assert cma["runs"] <= 12 and cma["runs"] % 4 == 0  # stopped at the end of that batch
    worst = figures["worst"]
    assert worst["robustness"] < 0 and worst["replays_exactly"] is True
    assert "replay: robustness" in printed and "(the same)" in printed

    # The geometry agrees, independently of the STL monitor: the cars' outlines overlap.
    again = testbench.run(None, "pid", "overtake", record=False, overrides=[
        'faults=[{kind = "delay", signal = "y", delay = 0.0}]',
        *(f"{k}={v!r}" for k, v in worst["values"].items())])
    assert again.summary.collision is True

    # `testbench run --scenario WORST.toml` gives the same robustness to the last digit.
    replay = tmp_path / "replay.rrd"
    assert main(["run", "--scenario", str(out / "worst.toml"), "--out", str(replay)]) == 3
    summary = json.loads(replay.with_suffix(".summary.json").read_text())
    replayed = {r["name"]: r["robustness"] for r in summary["requirements"]}
    assert replayed["no-collision"] == worst["robustness"]

    # The recording of the worst point, the plot, and one table row per evaluation.
    assert (out / "worst.rrd").stat().st_size > 0
    assert matplotlib.image.imread(out / "convergence.png").ndim == 3
    rows = pq.read_table(out / "evaluations.parquet").to_pylist()
    assert len(rows) == cma["runs"] + figures["methods"]["random"]["runs"]
    assert {r["method"] for r in rows} == {"OnePlusOne", "random"}
    for row in rows:  # every point inside its ranges
        assert 0.0 <= row["faults.0.delay"] <= 0.12 and 15.0 <= row["lead.v"] <= 25.0
        assert row["robustness"] == row["robustness.no-collision"]


def test_a_rerun_takes_the_evaluations_from_the_table_and_comes_to_the_same_answer(tmp_path):
    study = load_falsify_study(write(tmp_path, DELAY_STUDY.replace(
        "stop_at_violation = true", "stop_at_violation = false").replace("budget = 12",
                                                                          "budget = 8")))
    options = FalsifyOptions(workers=0, out=tmp_path / "out", replay=False, progress=False)
    first = falsify(study, options)
    assert first.ran == 16 and [s.runs for s in first.searches] == [8, 8]  # the whole budget

    table = tmp_path / "out" / "evaluations.parquet"
    rows = pq.read_table(table)
    pq.write_table(rows.slice(0, 11), table)  # an interrupted search: 5 evaluations lost
    second = falsify(study, options)
    assert second.ran == 5

    def answer(result):
        return [[(e.number, e.values, e.robustness) for e in s.evaluations]
                for s in result.searches]

    assert answer(second) == answer(first)
    assert falsify(study, options).ran == 0


def test_best_so_far_never_rises_and_the_plot_marks_the_first_violation(tmp_path):
    result = falsify(load_falsify_study(write(tmp_path)),
                     FalsifyOptions(workers=0, out=tmp_path / "out", replay=False,
                                    progress=False))
    for search in result.searches:
        best = search.best_so_far()
        assert all(b <= a for a, b in zip(best, best[1:]))
        if search.first_violation is not None:
            assert best[search.first_violation - 1] < 0
            assert all(b >= 0 for b in best[: search.first_violation - 1])


@pytest.mark.parametrize("change, message", [
    (('optimizer = "OnePlusOne"', 'optimizer = "CMAA"'), "not a nevergrad optimiser (did you mean 'CMA'?)"),
    (('requirement = "no-collision"', 'requirement = "no-colision"'),
     "no such requirement (did you mean 'no-collision'?)"),
    (("[search]", "[grid]\n\"lead.gap\" = [30.0]\n[search]"), "[grid] belongs to a sweep"),
    (('"lead.v" = {min = 15.0, max = 25.0}', '"lead.vv" = {min = 15.0, max = 25.0}'),
     "[search] lead.vv"),
    (("budget = 12", "budget = 0"), "[falsify] budget = 0: need a whole number >= 1"),
    (('controller = "pid"', 'controller = ["pid", "mpc"]'), "one controller"),
])
def test_a_bad_study_is_one_line_and_exit_2(tmp_path, capsys, change, message):
    study = write(tmp_path, DELAY_STUDY.replace(*change))
    assert main(["falsify", str(study), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and str(study) in err


def test_a_formula_of_the_study_is_the_requirement_and_goes_into_the_worst_scenario(tmp_path):
    text = DELAY_STUDY.replace('requirement = "no-collision"',
                               'formula = "always (clearance > 0.5)"')
    result = falsify(load_falsify_study(write(tmp_path, text)),
                     FalsifyOptions(workers=0, out=tmp_path / "out", progress=False))
    assert result.study.requirement == "falsify" and result.falsified
    written = tomllib.loads(result.scenario.read_text())
    assert written["requirements"] == [{"name": "falsify",
                                        "formula": "always (clearance > 0.5)"}]
    assert written["controller"] == "pid"
    assert result.replay_robustness == result.worst.robustness < 0


def test_set_picks_an_entry_of_a_list_of_tables_by_its_index(tmp_path, capsys):
    spec = testbench.config.scenario.load_scenario("overtake", [
        'faults=[{kind = "delay", signal = "y", delay = 0.0}]', "faults.0.delay=0.13"])
    assert spec.faults[0].delay == 0.13
    assert main(["run", "--set", 'faults=[{kind = "delay", signal = "y"}]',
                 "--set", "faults.1.delay=0.1", "--no-record"]) == 2
    assert ("'faults' is a list of 1 table(s): pick one by its index, faults.0 to faults.0"
            in capsys.readouterr().err)


def test_scenario_tables_are_written_as_toml_that_reads_back_the_same():
    data = {"name": "a b", "duration": 12.0, "small": 1e-300, "third": 1 / 3, "flag": True,
            "plant": {"v": 30.0, "map": {"y": "pos_y"}, "actuator": {"tau": 0.1}},
            "faults": [{"kind": "noise", "std": 0.05, "seed": 1}, {"kind": "bias"}],
            "requirements": [{"name": "x y", "formula": 'always ("a" > 0)'}],
            "system": {"components": [{"name": "lead", "parameters": {"x0": 50}}]},
            "dotted.key": [1, 2]}
    assert tomllib.loads(to_toml(data)) == data


def test_dask_and_this_process_search_the_same_points_to_the_same_robustness(tmp_path):
    study = load_falsify_study(write(tmp_path), {"budget": 4, "baseline": "none",
                                                 "stop_at_violation": False})
    answers = []
    for name, options in (("inline", {"workers": 0}), ("dask", {"dask": "local", "workers": 1})):
        result = falsify(study, FalsifyOptions(out=tmp_path / name, replay=False,
                                               progress=False, **options))
        answers.append([(e.values, e.robustness) for e in result.searches[0].evaluations])
    assert answers[0] == answers[1] and len(answers[0]) == 4


def test_an_optimiser_that_runs_one_at_a_time_is_refused_with_a_batch(tmp_path, capsys):
    study = write(tmp_path, DELAY_STUDY.replace('"OnePlusOne"', '"Cobyla"'))
    assert main(["falsify", str(study), "--workers", "0"]) == 2
    err = capsys.readouterr().err.strip()
    assert "optimizer = 'Cobyla', batch = 4" in err and "use batch = 1" in err
    assert len(err.splitlines()) == 1


def test_the_default_optimiser_starts_cobyla_from_the_least_robust_of_its_seeded_random_runs(
        tmp_path):
    text = DELAY_STUDY.replace('batch = 4\noptimizer = "OnePlusOne"\n', "")
    study_file = write(tmp_path, text)

    def evaluations(seed):
        study = load_falsify_study(study_file, {"seed": seed, "budget": 14, "baseline": "none",
                                                "stop_at_violation": False})
        assert (study.settings.optimizer, study.settings.batch) == ("RandomCobyla", 1)
        result = falsify(study, FalsifyOptions(workers=0, out=tmp_path / f"out{seed}",
                                               replay=False, progress=False))
        return [(e.values, e.robustness) for e in result.searches[0].evaluations]

    first = evaluations(1)
    assert evaluations(1) == first  # the same seed, the same search
    assert evaluations(2)[0][0] != first[0][0]  # another seed, another start (Cobyla's is fixed)
    least = min(robustness for _, robustness in first[:10])
    assert first[10] in [e for e in first[:10] if e[1] == least]  # Cobyla starts at the least
    assert first[11][0] != first[10][0]  # robust random run (of equals, any), then moves
