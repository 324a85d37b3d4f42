"""The paper reproduction: the reduced form's files, data, report and structural claims."""

import argparse
import csv

import numpy as np
import pytest

import testbench
from testbench.studies import reproduce as rp
from testbench.core.errors import ScenarioError
from testbench.recording.reader import read_recording
from testbench.studies.reproduce import claims, measures, studies, sweep


@pytest.fixture(scope="module")
def reduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduction")
    settings = studies.ReproduceSettings.reduced_form(workers=2, progress=False)
    return rp.reproduce("all", out, settings)


def test_every_file_is_written(reduced):
    out = reduced.out
    for name in ("fig8", "fig9", "fig10", "table2", "pid-tuning"):
        assert (out / f"{name}.png").stat().st_size > 10_000, name
        assert (out / f"{name}.csv").is_file(), name
    assert reduced.report.is_file()
    for key, run in reduced.runs.items():
        assert run.recording == out / "runs" / f"{key}.rrd"
        assert run.recording.stat().st_size > 0
        assert (out / "runs" / f"{key}.summary.json").is_file()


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
    assert len(reduced.claims) == len(claims.CLAIMS)
    for result in reduced.claims:
        assert result.verdict in claims.VERDICTS
        assert f"`{result.claim.id}`" in text
        if result.verdict == claims.DIFFERS:
            assert result.outcome.reason, f"{result.claim.id} differs without a reason"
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
    assert verdicts["T2-qp-fastest-tools"] == claims.HOLDS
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
    # Fig. 8: 4 q + PID; Fig. 9: 4 more pairs; Fig. 10 and Table II: 4 x 10 timed; 2 limit runs;
    # Table II with CasADi: 4 runs of 12 s.
    assert len(result.runs) == 5 + 4 + 4 * 10 + 2 + 4
    tools = {r.controller: r for r in result.tools}
    assert all(r.calls == 40 for r in tools.values())
    # measured over the 40 calls (issue 12: bonmin 88.5 s, the ipopt runs 1.25-1.6 s)
    assert tools["mpc-mixed-integer"].ours > 12.0 > max(r.ours for r in tools.values()
                                                        if r.solver == "ipopt")
