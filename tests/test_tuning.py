"""PID tuning with python-control: the loop model matches the block, the design meets its spec."""

import argparse
import math

import control as ct
import numpy as np
import pytest

from controllers.pid import Pid, PidSettings
from testbench.studies import tuning
from testbench.core.errors import ScenarioError


@pytest.fixture(scope="module")
def setup():
    return tuning.LoopSetup.from_scenario("lane-change")


@pytest.fixture(scope="module")
def report():
    return tuning.pid_tuning("lane-change", tradeoff=())


def test_setup_comes_from_the_scenario(setup):
    assert (setup.v, setup.l, setup.Ts, setup.step) == (30.0, 4.7, 0.1, 5.0)
    assert setup.delta_max == pytest.approx(math.pi / 8)


def test_plant_is_eq6_and_its_zoh_is_exact(setup):
    G = tuning.plant_tf(setup.v, setup.l)
    assert complex(G(2j)) == pytest.approx(-(30.0 ** 2 / 4.7) / 4.0)
    Gz = tuning.discrete_plant(setup)
    # ZOH of k/s^2: k Ts^2/2 (z + 1) / (z - 1)^2
    k = setup.plant_gain * setup.Ts ** 2 / 2
    num, den = np.squeeze(Gz.num[0][0]), np.squeeze(Gz.den[0][0])
    np.testing.assert_allclose(num / den[0], [k, k], rtol=1e-12)
    np.testing.assert_allclose(den / den[0], [1.0, -2.0, 1.0], atol=1e-12)


def test_state_space_reproduces_the_pid_block_call_by_call(setup):
    """The loop model is the block: same outputs for the same (r, y) samples, unsaturated."""
    gains = tuning.PidGains(0.13, 0.02, 0.035)
    block = Pid(PidSettings(kc=gains.kc, ki=gains.ki, kd=gains.kd, period=setup.Ts, delta_max=1e9))
    rng = np.random.default_rng(3)
    y = np.cumsum(rng.normal(0.0, 0.1, 40)) + 2.5
    r = np.full_like(y, 7.5)
    expected = [block.step(k * setup.Ts, np.array([y[k], r[k]]))[0] for k in range(len(y))]
    ss = tuning.pid_state_space(gains, setup.Ts)
    t = np.arange(len(y)) * setup.Ts
    # The block's first call has no last y (rate 0): start the model's y_last at y[0].
    response = ct.forced_response(ss, t, np.vstack([r, y]), initial_state=[0.0, y[0]])
    np.testing.assert_allclose(np.ravel(response.outputs), expected, rtol=1e-12, atol=1e-12)


def test_feedback_transfer_function_is_the_state_space_y_path(setup):
    gains = tuning.PAPER_GAINS
    C = tuning.pid_tf(gains, setup.Ts)
    ss = tuning.pid_state_space(gains, setup.Ts)
    for w in (0.3, 3.0, 20.0):
        z = np.exp(1j * w * setup.Ts)
        from_ss = complex(ss(z)[0, 1])  # y -> u
        assert from_ss == pytest.approx(-complex(C(z)), rel=1e-10)


def test_closed_form_design_hits_the_target(setup):
    g = tuning.gains_for_crossover(2.0, 60.0, 0.001, setup)
    margins = tuning.loop_margins(tuning.pid_tf(g, setup.Ts) * tuning.discrete_plant(setup))
    assert margins.phase_margin == pytest.approx(60.0, abs=1e-6)
    assert margins.gain_crossover == pytest.approx(2.0, rel=1e-6)
    assert g.ki == pytest.approx(0.001 * 2.0 * g.kc)


def _hand_margins(L, w_max: float) -> tuple[float, float, float]:
    """(phase margin in degrees, gain crossover in rad/s, upward gain margin) of a loop
    given as a function of w, by root finding on |L| = 1 and on Im L = 0 beyond it (inf
    where the phase never reaches -180 degrees there)."""
    from scipy.optimize import brentq

    grid = np.geomspace(1e-2, w_max, 20001)
    gain = np.abs(L(grid)) - 1.0
    i = int(np.flatnonzero(np.diff(np.sign(gain)) != 0)[-1])
    wgc = brentq(lambda w: abs(L(w)) - 1.0, grid[i], grid[i + 1], xtol=1e-14)
    pm = 180.0 + math.degrees(np.angle(L(wgc)))
    above = grid[grid > wgc]
    crossing = np.flatnonzero((np.diff(np.sign(L(above).imag)) != 0) & (L(above[:-1]).real < 0))
    if not len(crossing):
        return pm, wgc, math.inf
    j = int(crossing[0])
    w180 = brentq(lambda w: L(w).imag, above[j], above[j + 1], xtol=1e-14)
    return pm, wgc, -1.0 / L(w180).real


def _continuous_loop(g, setup):
    """C(jw) G(jw) of the ideal PID and eq. (6): -(k / w^2) (Kc + j (Kd w - Ki / w))."""
    return lambda w: -(setup.plant_gain / w ** 2) * (g.kc + 1j * (g.kd * w - g.ki / w))


def _discrete_loop(g, setup):
    """C(z) G(z) at z = exp(j w Ts): the block's PID (forward-sum integral, backward
    difference of y) and the zero-order hold of k / s^2, k Ts^2 / 2 (z + 1) / (z - 1)^2."""
    Ts, k = setup.Ts, setup.plant_gain

    def L(w):
        z = np.exp(1j * w * Ts)
        C = g.kc + g.ki * Ts * z / (z - 1) + g.kd * (z - 1) / (Ts * z)
        return C * k * Ts ** 2 / 2 * (z + 1) / (z - 1) ** 2
    return L


@pytest.mark.parametrize("which", ["paper", "ours"])
def test_margins_equal_the_hand_computed_frequency_response(report, setup, which):
    """The report's margins against the loop's frequency response written out by hand; the
    paper's gains keep about 64 degrees in continuous time but about 24 in the 0.1 s loop."""
    analysis = getattr(report, which)
    pm, wgc, _ = _hand_margins(_continuous_loop(analysis.gains, setup), 1e3)
    assert analysis.continuous.phase_margin == pytest.approx(pm, abs=1e-6)
    assert analysis.continuous.gain_crossover == pytest.approx(wgc, rel=1e-6)
    pm, wgc, gm = _hand_margins(_discrete_loop(analysis.gains, setup), math.pi / setup.Ts)
    assert analysis.discrete.phase_margin == pytest.approx(pm, abs=1e-6)
    assert analysis.discrete.gain_crossover == pytest.approx(wgc, rel=1e-6)
    assert analysis.discrete.gain_margin == pytest.approx(gm, rel=1e-6)
    if which == "paper":
        assert report.paper.continuous.phase_margin > 60.0 > 30.0 > report.paper.discrete.phase_margin


def test_our_design_meets_its_spec(report, setup):
    ours = report.ours
    assert ours.discrete.phase_margin == pytest.approx(60.0, abs=0.1)
    assert ours.discrete.gain_crossover == pytest.approx(report.tuning.crossover, rel=1e-3)
    assert ours.gains.kc > 0 and ours.gains.kd > 0 and ours.gains.ki > 0
    assert ours.discrete.gain_margin > 2.0
    assert ours.linear.figures.peak_delta <= setup.delta_max
    poles = tuning.closed_loop(ours.gains, setup).poles()
    assert np.all(np.abs(poles) < 1.0)


def test_saturation_separates_the_real_plant_from_the_linear_loop(report):
    ours, paper = report.ours, report.paper
    # Ours never saturates: the plant follows the linear design.
    assert ours.real.figures.saturated_calls == 0
    assert ours.real.figures.overshoot == pytest.approx(ours.linear.figures.overshoot, abs=0.5)
    assert ours.real.figures.rise_time == pytest.approx(ours.linear.figures.rise_time, abs=0.15)
    # The paper's asks for 0.65 rad at once and is clipped to pi/8.
    assert paper.linear.figures.peak_delta > 1.5 * paper.real.figures.peak_delta
    assert paper.real.figures.saturated_calls >= 1
    assert paper.real.figures.peak_delta == pytest.approx(math.pi / 8)


def test_report_text_and_files(report, tmp_path):
    text = tuning.format_report(report)
    for needle in ("Kc (rad/m)", "discrete phase margin", "rise time 10-90 %", "real plant",
                   "0.13", "Simulink"):
        assert needle in text
    tuning.plot_report(report, tmp_path / "p.png")
    tuning.write_csv(report, tmp_path / "p.csv")
    assert (tmp_path / "p.png").stat().st_size > 10_000
    header = (tmp_path / "p.csv").read_text().splitlines()[0].split(",")
    assert "real_ours_y" in header and "linear_paper_delta" in header


def test_given_crossover_and_infeasible_targets():
    setup = tuning.LoopSetup.from_scenario("lane-change")
    result = tuning.tune_pid(setup, tuning.TuningSettings(crossover=1.5))
    assert result.crossover == 1.5
    with pytest.raises(ScenarioError, match="phase margin"):
        tuning.tune_pid(setup, tuning.TuningSettings(crossover=8.0))  # past the PD's phase lead
    with pytest.raises(ScenarioError, match="phase margin"):
        tuning.TuningSettings(phase_margin=95.0).check()


def test_scenario_without_a_step_is_refused():
    with pytest.raises(ScenarioError, match="step"):
        tuning.LoopSetup.from_scenario("overtake")  # y0 = reference.y = 2.5


def test_cli_prints_gains_and_writes_figure(tmp_path, capsys):
    parser = argparse.ArgumentParser(prog="testbench")
    sub = parser.add_subparsers(dest="command", required=True)
    tuning.register(sub)
    args = parser.parse_args(["tune", "pid", "--scenario", "lane-change", "--out", str(tmp_path)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "ours" in out and "paper" in out and "trade-off" in out
    assert (tmp_path / "pid-tuning.png").is_file()
    assert (tmp_path / "runs" / "tune-lane-change-pid-ours.rrd").is_file()
