"""The paper reproduction: the reduced form's files, data, report and structural claims."""

import argparse
import csv
import dataclasses
import importlib
import re

import numpy as np
import pytest

import testbench
from controllers.safety import KMH, MPS
from testbench.studies import reproduce as rp
from testbench.core.errors import ScenarioError
from testbench.recording.reader import read_recording
from testbench.studies.reproduce import claims, measures, sensitivity, studies, sweep

import golden_verdicts as golden


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    # In this process: a pool of 2 costs 9 s more CPU here (each worker imports the project
    # and CasADi anew) beside the suite's own workers; test_parallel_runs_equal_serial_runs
    # shows that the pool gives the same runs.
    settings = studies.ReproduceSettings.reduced_form(workers=1, progress=False)
    return rp.reproduce("all", out, settings)


def test_every_file_is_written_and_holds_its_runs(reduced):
    """Each figure is a drawn image; each run's recording and summary read back as that run."""
    import json

    import matplotlib.image

    out = reduced.out
    for name in ("fig8", "fig9", "fig10", "table2", "pid-tuning"):
        image = matplotlib.image.imread(out / f"{name}.png")
        assert image.shape[0] > 200 and image.shape[1] > 200 and image.std() > 0.01, name
        with (out / f"{name}.csv").open(newline="") as f:
            assert len(list(csv.DictReader(f))) >= 4, name
    assert reduced.report.is_file()
    for key, run in reduced.runs.items():
        assert run.recording == out / "runs" / f"{key}.rrd"
        times, y = read_recording(run.recording)["signals/y"]
        np.testing.assert_allclose(times, run.times, atol=1e-9)
        np.testing.assert_array_equal(y, run.y)
        summary = json.loads((out / "runs" / f"{key}.summary.json").read_text())
        assert summary == run.summary and summary["final_y"] == run.y[-1], key


def test_both_readings_have_their_figures_and_the_report_says_which_reproduces(reduced):
    out = reduced.out
    for name in ("fig8-R1", "fig9-R1"):
        assert (out / f"{name}.png").stat().st_size > 10_000, name
    r1 = studies.read_columns(out / "fig8-R1.csv")
    direct = testbench.run(controller="mpc", scenario="lane-change", record=False,
                           overrides=["mpc.q=0.01", "mpc.R=1"])
    np.testing.assert_array_equal(r1["y_q0.01"], direct.signals["y"])
    assert not np.array_equal(r1["y_q0.01"], studies.read_columns(out / "fig8.csv")["y_q0.01"])
    text = reduced.report.read_text()
    section = text.split("## Which reading of the cost reproduces the paper")[1].split("\n## ")[0]
    assert "| `F8-small-slower` | not shown | holds | R = 1 |" in section
    assert "| `F9-same-distance` | paper inconsistent | paper inconsistent | neither (paper inconsistent) |" in section
    assert "t95 = 1.56 s in a 4 s run" in text
    assert "a 0.0001 weight on the last input (mpc.r_last)" in text and "1e-6 weight" not in text


def test_csv_equals_what_testbench_run_gives(reduced):
    fig8 = studies.read_columns(reduced.out / "fig8.csv")
    direct = testbench.run(controller="mpc", scenario="lane-change", record=False,
                           overrides=["mpc.N=10", "mpc.T=0.1", "mpc.q=1.0"])
    np.testing.assert_array_equal(fig8["time"], direct.times)
    np.testing.assert_array_equal(fig8["y_q1"], direct.signals["y"])
    pid = testbench.run(controller="pid", scenario="lane-change", record=False)
    np.testing.assert_array_equal(fig8["y_pid"], pid.signals["y"])
    fig10 = studies.read_columns(reduced.out / "fig10.csv")
    sloped = testbench.run(controller="mpc-sloped", scenario="overtake", record=False)
    np.testing.assert_array_equal(fig10["y_sloped"], sloped.signals["y"])


def test_a_curve_can_be_opened_from_its_recording(reduced):
    fig9 = studies.read_columns(reduced.out / "fig9.csv")
    times, y = read_recording(reduced.out / "runs" / "lane-change-mpc-N4-T0.5-q1.rrd")["signals/y"]
    np.testing.assert_allclose(times, fig9["time"], atol=1e-9)
    np.testing.assert_array_equal(y, fig9["y_N4_T0.5"])


def test_report_lists_every_claim_with_a_verdict(reduced):
    text = reduced.report.read_text()
    # Figs. 8 and 9 are judged once per reading of the cost (R = 0 and R = 1)
    per_reading = len(claims.BY_TARGET["fig8"]) + len(claims.BY_TARGET["fig9"])
    assert len(reduced.claims) == len(claims.CLAIMS) + per_reading
    table = text.split("## Claims")[1].split("\n## ")[0]
    rows = {line.split("`")[1]: line for line in table.splitlines() if line.startswith("| ")
            and "`" in line}
    for result in reduced.claims:
        assert result.verdict in claims.VERDICTS
        # the claim's row: its figures, then the verdict it got (the golden one where pinned)
        cells = rows[result.key].split(" | ")
        assert cells[-1].startswith(f"**{result.verdict}**"), cells[-1]
        expected = golden.GOLDEN[result.key][0]
        assert expected is None or cells[-1].startswith(f"**{expected}**"), result.key
        if result.verdict not in (claims.HOLDS, claims.NOT_CHECKED):
            assert result.outcome.reason, f"{result.key} is {result.verdict} without a reason"
    for heading in ("## Claims", "## Measures", "## Table II", "## PID tuning", "fig8.png"):
        assert heading in text
    assert "**holds**" in text and "**differs**" in text


def test_structural_claims_hold(reduced):
    structural = [r for r in reduced.claims if r.claim.structural]
    assert len(structural) >= 6
    failing = {r.claim.id: r.outcome for r in structural if r.verdict != claims.HOLDS}
    assert not failing


def test_lane_reached_and_no_collision(reduced):
    ev = claims.Evidence(reduced.runs, studies.ReproduceSettings.reduced_form())
    assert ev.pid().t95 is not None and ev.mpc().t95 is not None
    for controller in studies.FORMULATIONS:
        x = ev.formulation(controller)
        assert not x.collision and x.clearance > 0.5
        assert x.pass_time is not None and abs(x.y_end - 2.5) <= 0.5


def test_orderings(reduced):
    ev = claims.Evidence(reduced.runs, studies.ReproduceSettings.reduced_form())
    assert ev.pid().overshoot > ev.mpc().overshoot
    large_t = ev.lane(studies.lane_change_mpc(4, 0.5, 1.0))
    assert large_t.excess > 2 * ev.mpc().excess
    osc = {c: ev.formulation(c).excess for c in studies.FORMULATIONS}
    assert min(osc, key=osc.get) == "mpc-elliptical"


def test_table2_has_ours_beside_the_papers(reduced):
    rows = {r.controller: r for r in reduced.timing}
    assert set(rows) == set(studies.FORMULATIONS)
    for controller, row in rows.items():
        assert row.paper == studies.PAPER_TABLE_II[controller]
        assert len(row.samples) == 3 and row.ours == min(row.samples) > 0
        assert row.ratio == pytest.approx(row.ours / row.paper)
    with (reduced.out / "table2.csv").open(newline="") as f:
        table = list(csv.DictReader(f))
    assert [r["constraint_type"] for r in table] == [rows[c].label for c in studies.FORMULATIONS]
    for r in table:
        assert float(r["ratio_ours_to_paper"]) == pytest.approx(rows[r["controller"]].ratio)


def test_xs_sensitivity_reports_fig10_under_both_readings(reduced):
    """Fig. 10 with x_s read with v in km/h (58.3 m) and in m/s (4.5 m), gaps 50 and 100 m."""
    by_id = {r.claim.id: r for r in reduced.claims}
    verdicts = {i: by_id[i].verdict for i in ("XS-commence", "XS-mps-fig10", "XS-gap100-fig10",
                                              "XS-mps-gap100-fig10")}
    assert verdicts == {"XS-commence": claims.HOLDS, "XS-mps-fig10": claims.HOLDS,
                        "XS-gap100-fig10": claims.HOLDS, "XS-mps-gap100-fig10": claims.DIFFERS}
    assert "elliptical oscillates least: no" in by_id["XS-mps-gap100-fig10"].outcome.reason
    ev = claims.Evidence(reduced.runs, studies.ReproduceSettings.reduced_form())
    long_gap = sensitivity.formulations(ev, sensitivity.variant(KMH, 100.0))
    assert long_gap["mpc-sloped"].excess == pytest.approx(1.68, abs=0.01)
    assert long_gap["mpc-straight"].excess == pytest.approx(1.90, abs=0.01)
    mps = sensitivity.formulations(ev, sensitivity.variant(MPS, 50.0))
    assert mps.variant.x_s == pytest.approx(4.5)
    assert [mps[c].excess for c in ("mpc-elliptical", "mpc-sloped", "mpc-straight")] == [
        pytest.approx(2.58, abs=0.01), pytest.approx(2.66, abs=0.01), pytest.approx(3.64, abs=0.01)]
    # x_s reaches the controller: the overtake starts 53.8 m of gap later with the shorter x_s
    mps_long = sensitivity.formulations(ev, sensitivity.variant(MPS, 100.0))
    assert long_gap["mpc-straight"].commence_gap - mps_long["mpc-straight"].commence_gap == (
        pytest.approx(58.32 - 4.5, abs=0.5))
    # the files: a CSV equal to the runs' y, a PNG, the section with the ambiguity
    data = studies.read_columns(reduced.out / "xs-sensitivity.csv")
    run = reduced.runs[sensitivity.variant(MPS, 100.0).spec("mpc-sloped", ev.settings).key]
    np.testing.assert_array_equal(data["y_xs_mps_gap100_sloped"][:len(run.y)], run.y)
    assert len(data["time_xs_mps_gap100"]) == len(run.times) and run.times[-1] == pytest.approx(17.0)
    assert (reduced.out / "xs-sensitivity.png").is_file()
    text = reduced.report.read_text()
    assert "## Sensitivity: the reading of eq. (1) and the start gap" in text
    assert "This distance xs will determine when the controller will commence the overtaking" in text


def test_table2_with_casadi_solvers_says_which_orderings_depend_on_the_tools(reduced):
    rows = {r.controller: r for r in reduced.tools}
    assert {c: r.solver for c, r in rows.items()} == {
        "mpc-mixed-integer": "bonmin", "mpc-elliptical": "ipopt", "mpc-straight": "ipopt",
        "mpc-sloped": "ipopt"}
    for controller, row in rows.items():
        run = reduced.runs[f"overtake-{controller}-{row.solver}-rebuild"]
        assert run.summary["fallbacks"] == 0 and run.failure is None
        assert row.ours == pytest.approx(float(np.median(run.wall_times)) * 40)
        assert set(run.statuses) <= {"ok", "slack"}
    # bonmin's branch and bound is far slower per call than ipopt on any formulation
    assert rows["mpc-mixed-integer"].ours > 10 * max(rows[c].ours for c in rows if c != "mpc-mixed-integer")
    verdicts = {r.claim.id: r.verdict for r in reduced.claims}
    # (which QP formulation is fastest under ipopt is a ratio near 1.4: timing noise, not asserted)
    assert verdicts["T2-elliptical-slowest-tools"] == claims.DIFFERS
    assert verdicts["T2-elliptical-10x-tools"] == claims.DIFFERS
    assert verdicts["T2-real-time-tools"] == claims.DIFFERS
    text = reduced.report.read_text()
    assert "### Table II with the thesis' kind of tools" in text
    assert "| Mixed Integer (bonmin) | bonmin | 3.22 |" in text
    assert "depends on the tools |" in text
    with (reduced.out / "table2-tools.csv").open(newline="") as f:
        table = list(csv.DictReader(f))
    assert [r["solver"] for r in table] == ["bonmin", "ipopt", "ipopt", "ipopt"]


def test_parallel_runs_equal_serial_runs(tmp_path):
    specs = [studies.lane_change_mpc(10, 0.1, 1.0), studies.lane_change_pid(),
             studies.overtake("mpc-straight", 4.0)]
    serial = sweep.run_sweep(specs, None, workers=1, progress=False)
    parallel = sweep.run_sweep(specs, tmp_path, workers=2, progress=False)
    assert list(serial) == list(parallel) == [s.key for s in specs]
    for key in serial:
        for name, values in serial[key].signals.items():
            np.testing.assert_array_equal(values, parallel[key].signals[name], err_msg=f"{key} {name}")


def test_a_key_names_one_run():
    a = sweep.RunSpec("k", "pid", "lane-change")
    assert sweep.unique_specs([a, a]) == [a]
    with pytest.raises(ScenarioError, match="both named"):
        sweep.unique_specs([a, sweep.RunSpec("k", "mpc", "lane-change")])


def test_a_failing_run_names_itself():
    bad = sweep.RunSpec("bad", "pid", "lane-change", ("pid.kc=true",))
    with pytest.raises(testbench.RunError, match="run 'bad'"):
        sweep.run_sweep([bad], None, workers=1, progress=False)


def test_measures():
    t = np.linspace(0.0, 10.0, 1001)
    assert measures.reversals(np.sin(t)) == 3
    assert measures.reversals(t) == 0
    assert measures.reversals(1e-3 * np.sin(t)) == 0  # below the 1 cm dead band
    assert measures.excess_variation(np.array([0.0, 1.0, 0.8, 1.0])) == pytest.approx(0.4)
    assert measures.excess_variation(np.array([2.5, 8.0, 7.0, 2.5]), [7.0]) == pytest.approx(2.0)
    y = np.array([2.5, 5.0, 7.3, 7.5])
    assert measures.lane_time(np.arange(4.0), y, 7.5) == 2.0
    assert measures.half_time(np.arange(4.0), y, 7.5) == 1.0
    assert measures.lane_time(np.arange(4.0), y, 20.0) is None


def test_targets_and_cli(tmp_path, capsys):
    assert rp.expand_targets("all") == rp.TARGETS
    with pytest.raises(ScenarioError, match="target"):
        rp.expand_targets("fig11")
    parser = argparse.ArgumentParser(prog="testbench")
    sub = parser.add_subparsers(dest="command", required=True)
    rp.register(sub)
    args = parser.parse_args(["reproduce", "fig9", "--out", str(tmp_path), "--reduced",
                              "--workers", "1", "--no-progress"])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "F9-large-T" in out and "report:" in out
    assert (tmp_path / "fig9.png").is_file() and not (tmp_path / "fig8.png").exists()
    text = (tmp_path / "report.md").read_text()
    assert "`F9-faster`" in text and "`F8-lane`" not in text


@pytest.mark.slow
def test_full_form_checks_every_claim(tmp_path):
    result = rp.reproduce("all", tmp_path, studies.ReproduceSettings(progress=False))
    assert all(r.verdict != claims.NOT_CHECKED for r in result.claims)
    assert all(r.verdict == claims.HOLDS for r in result.claims if r.claim.structural)
    # Under each of the two readings of the cost (R = 0, 1): Fig. 8's 4 q, Fig. 9's 4 more pairs
    # and its largest-T pair run 4 s; the PID once; Fig. 10 and Table II: 4 x 10 timed; 2 limit runs;
    # the x_s sensitivity: 3 variants x 4 formulations; Table II with CasADi: 4 runs of 12 s.
    assert len(result.runs) == 2 * (4 + 4 + 1) + 1 + 4 * 10 + 2 + 3 * 4 + 4
    tools = {r.controller: r for r in result.tools}
    assert all(r.calls == 40 for r in tools.values())
    # measured over the 40 calls (issue 12: bonmin 88.5 s, the ipopt runs 1.25-1.6 s)
    assert tools["mpc-mixed-integer"].ours > 12.0 > max(r.ours for r in tools.values()
                                                        if r.solver == "ipopt")


# --- golden verdicts: every claim of the reduced form, with its figures ------------------------

NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _figures(text: str) -> list[float]:
    return [float(x) for x in NUMBER.findall(text)]


def test_every_claim_has_its_golden_verdict_and_figures(reduced):
    """An inverted condition in any claim flips a verdict here; a new claim must be added."""
    got = {r.key: r for r in reduced.claims}
    missing = [f"'{k}': ({r.verdict!r}, {_figures(r.outcome.measured)})  # measured: "
               f"{r.outcome.measured}" for k, r in got.items() if k not in golden.GOLDEN]
    assert not missing, ("claims without an expected verdict; add to GOLDEN in "
                         "tests/golden_verdicts.py:\n" + "\n".join(missing))
    stale = sorted(set(golden.GOLDEN) - set(got))
    assert not stale, f"GOLDEN lists claims the reduced form no longer has: {stale}"
    wrong = []
    for key, (verdict, figures) in golden.GOLDEN.items():
        r = got[key]
        if verdict is not None and r.verdict != verdict:
            wrong.append(f"{key}: {r.verdict!r}, expected {verdict!r} ({r.outcome.measured}; "
                         f"{r.outcome.reason[:120]})")
        if figures is not None and _figures(r.outcome.measured) != pytest.approx(
                figures, **golden.FIGURE_TOLERANCE):
            wrong.append(f"{key}: figures {_figures(r.outcome.measured)}, expected {figures}")
    assert not wrong, "\n".join(wrong)


def test_table2_verdicts_on_the_papers_own_times(reduced):
    """The timing claims judged on Table II's printed times: deterministic, unlike ours."""
    rows = [studies.TimingRow(c, studies.TABLE_II_LABELS[c], p, p, [p], 40, 800.0, 40.0)
            for c, p in studies.PAPER_TABLE_II.items()]
    ev = claims.Evidence(reduced.runs, studies.ReproduceSettings.reduced_form(), rows)
    got = {r.key: r.verdict for r in claims.evaluate(ev, claims.BY_TARGET["table2"])}
    assert got == golden.PAPER_TIMING_GOLDEN


def test_wall_time_claims_on_fixed_times(reduced):
    """PID-cheap and F9-cost judged on fixed per-call times; PID made dearer flips PID-cheap."""
    def fixed(mpc: float, pid: float) -> dict:
        return {k: dataclasses.replace(r, wall_times=np.full(len(r.wall_times), pid if "pid" in k else mpc))
                for k, r in reduced.runs.items()}

    settings = studies.ReproduceSettings.reduced_form()
    timed = {key.split("@")[0] for key in golden.FIXED_WALL_TIME_GOLDEN}
    got = {r.key: r.verdict for r in claims.evaluate_targets(fixed(1e-4, 1e-6), settings, [],
                                                             ("fig8", "fig9"))
           if r.claim.id in timed}
    assert got == golden.FIXED_WALL_TIME_GOLDEN
    dear = claims.evaluate_targets(fixed(1e-4, 1e-4), settings, [], ("fig8",))
    assert {r.verdict for r in dear if r.claim.id == "PID-cheap"} == {claims.DIFFERS}


def test_a_tie_is_not_shown_never_holds(reduced):
    """Under R = 0 every q gives the same curve: each q comparison is "not shown", with why."""
    for r in reduced.claims:
        if r.reading == 0.0 and r.claim.id.startswith("F8-") and r.claim.id != "F8-lane":
            assert r.verdict == claims.NOT_SHOWN, r.key
            assert "q scales the cost" in r.outcome.reason or "same response" in r.outcome.reason


CLAIM_MODULES = ("claims_fig8", "claims_fig9", "claims_fig10", "claims_table2", "claims_xs")


def _evaluated(reduced, timing, tools, wall=None):
    """Every claim's verdict, on the reduced runs (with their wall times made ``wall``)."""
    runs = reduced.runs if wall is None else {
        k: dataclasses.replace(r, wall_times=np.full(len(r.wall_times), wall(k)))
        for k, r in reduced.runs.items()}
    settings = studies.ReproduceSettings.reduced_form()
    return {r.key: r.verdict for r in claims.evaluate_targets(runs, settings, timing, rp.TARGETS,
                                                              tools)}


def test_a_claim_with_its_condition_inverted_flips_an_asserted_verdict(reduced, monkeypatch):
    """Each claim that reaches a verdict (holds or differs) is pinned: by GOLDEN, else on
    fixed per-call times (Figs. 8/9), on the paper's own times (Table II, both families) or
    on those with the sloped edge made slow (the conclusion, a tie on the paper's times).
    Inverting every condition at once must flip each of these verdicts."""
    paper = [studies.TimingRow(c, studies.TABLE_II_LABELS[c], p, p, [p], 40, 800.0, 40.0)
             for c, p in studies.PAPER_TABLE_II.items()]
    fixed = lambda key: 1e-6 if "pid" in key else 1e-4  # noqa: E731 - as the test above
    # the paper's times with the sloped edge 10 x slower: no longer the preferred one
    slow_sloped = [dataclasses.replace(r, ours=10 * r.ours) if r.controller == "mpc-sloped"
                   else r for r in paper]
    inputs = [(reduced.timing, reduced.tools, None), ([], [], fixed), (paper, paper, None),
              (slow_sloped, [], None)]
    expected = [{k: v for k, (v, _) in golden.GOLDEN.items() if v is not None},
                golden.FIXED_WALL_TIME_GOLDEN,
                {**golden.PAPER_TIMING_GOLDEN, **golden.PAPER_TIMING_TOOLS_GOLDEN},
                {"conclusion-sloped": claims.DIFFERS}]
    for args, want in zip(inputs, expected):
        got = _evaluated(reduced, *args)
        assert {k: got[k] for k in want} == want
    for name in CLAIM_MODULES:
        monkeypatch.setattr(importlib.import_module(f"testbench.studies.reproduce.{name}"),
                            "verdict",
                            lambda ok, reason: (claims.DIFFERS, reason) if ok else (claims.HOLDS, ""))
    pinned = set()
    for args, want in zip(inputs, expected):
        got = _evaluated(reduced, *args)
        for key, verdict in want.items():
            if verdict in (claims.HOLDS, claims.DIFFERS):
                assert got[key] != verdict, f"{key}: inverting its condition goes unnoticed"
                pinned.add(key.split("@")[0])
    reaching = {r.claim.id for r in reduced.claims if r.verdict in (claims.HOLDS, claims.DIFFERS)}
    assert reaching <= pinned, f"claims whose verdict nothing asserts: {sorted(reaching - pinned)}"
