"""mpc.solver = "ipopt" / "bonmin": the CasADi formulations answer as DAQP's do.

The two families solve the same problem by different algorithms on different
transcriptions (condensed vs uncondensed), so their answers agree only to within what
ipopt's tolerance allows. The bound is derived, not picked: ipopt stops when every
component of its stationarity residual, constraint violation and complementarity is below
``NLP_TOL`` (the module sets the absolute tolerances to it). In the condensed variables u
the stationarity residual of u and of the states z (z = Gz u + data) adds up to a
gradient error |g_j| <= tol (1 + sum_k |Gz_kj| + sum of active soft rows' |a_j|); the
hard rows active at the answer (rate and steering limits) fix u in their span up to their
violation (<= tol, times T for the rate rows), and on the rest the error is H^-1 g with H
the condensed Hessian of the cost and of the penalties of the active soft rows. That gives
DAQP's own round-off (eps |H| |u| in the gradient) adds to it. That gives
a bound on |delta u_j| per call and so on the predicted y = Gy u; closed loop, each
call's first input differs by at most its bound, and the test allows the sum of the
per-call bounds of the predicted y over the run (first-order propagation).
"""

from __future__ import annotations

import numpy as np
import pytest

import testbench
from controllers.mpc import MpcSettings, make_mpc
from controllers.mpc.casadi_solvers import NLP_TOL
from testbench.core.errors import ScenarioError


def replay_inputs(r):
    """The inputs each controller call of a run saw (zero latency)."""
    rec = r.blocks[r.controller]
    sig = r.signals
    ticks = np.searchsorted(r.times, rec.times - 1e-9)
    out = []
    for k in ticks:
        applied = sig["delta"][k - 1] if k > 0 else 0.0
        out.append((float(r.times[k]), np.array([sig["x"][k], sig["y"][k], sig["theta"][k], applied,
                                                 sig["lead_x"][k], sig["lead_y"][k], sig["lead_v"][k]])))
    return out


def input_bound(block, d, inputs, tol):
    """|delta u_j| bound of one call from ipopt's tolerance (see the module docstring)."""
    s = block.settings
    m = block.model
    N = s.N
    u = d.arrays["plan"]
    y = d.arrays["prediction"][1:, 2]
    Gy, Gth = m.Gy, m.Gth
    H = 2 * s.q * Gy.T @ Gy
    H[N - 1, N - 1] += 2 * s.r_last
    soft_rows = []  # (step k, row a_k Gy[k]): soft rows violated at the answer
    if s.y_min is not None:
        soft_rows += [(k, Gy[k]) for k in range(N) if y[k] < s.y_min]
    if s.y_max is not None:
        soft_rows += [(k, Gy[k]) for k in range(N) if y[k] > s.y_max]
    if len(inputs) > 4 and block.name == "mpc-elliptical":
        lx, ly, lv = inputs[4:7]
        xk = inputs[0] + m.kvT
        g = ((xk - lx - lv * m.k * s.T) / s.x_safety) ** 2 + ((y - ly) / s.y_s) ** 2
        for k in np.flatnonzero(g < 1.0):
            # W (1 - g)^2 has curvature 2 W (g'^2 - (1 - g) g'') in y: the a a' below, less
            # the ellipse's own curvature times the slack
            a = 2 * (y[k] - ly) / s.y_s ** 2
            soft_rows.append((k, a * Gy[k]))
            H -= 2 * s.slack_weight * (1.0 - g[k]) * (2 / s.y_s ** 2) * np.outer(Gy[k], Gy[k])
    keep_out = None  # the mixed-integer rows of the selected modes: y >= gamma of the mode
    if block.name == "mpc-mixed-integer" and "modes" in d.arrays:
        keep_out = np.where(d.arrays["modes"] == 2, inputs[5] + s.y_s, s.gamma1_value)
        soft_rows += [(k, Gy[k]) for k in range(N) if y[k] < keep_out[k]]
    for _, a in soft_rows:
        H += 2 * s.slack_weight * np.outer(a, a)
    # the dynamics rows may be violated by 2 tol each: the states drift from Gz u by dy
    dy, dth = np.zeros(N), np.zeros(N)
    ey = eth = 0.0
    for k in range(N):
        ey, eth = ey + m.vT * eth + 2 * tol, eth + 2 * tol
        dy[k], dth[k] = ey, eth
    g_bound = tol * (1 + np.abs(Gy).sum(axis=0) + np.abs(Gth).sum(axis=0)
                     + sum((np.abs(a) for _, a in soft_rows), np.zeros(N)))
    g_bound += 2 * s.q * np.abs(Gy).T @ dy  # the tracking cost's gradient at the drifted y
    for k, a in soft_rows:  # and the penalty's: 2 W (a . Gy[k] scale) * its y drift
        g_bound += 2 * s.slack_weight * np.abs(a) * (np.abs(a).max() / max(np.abs(Gy[k]).max(), 1e-300)) * dy[k]
    # inactive inequality rows: ipopt's complementarity (<= tol) lets each carry a
    # multiplier up to tol / margin, which enters the gradient through the row
    inactive = []  # (gradient in u, margin)
    def ineq(grad, margin):
        if margin > 1e-7:
            inactive.append((np.abs(grad), margin))
    prev_u = np.concatenate(([inputs[3]], u[:-1]))
    for k in range(N):
        if s.delta_max is not None:
            ineq(np.eye(N)[k], s.delta_max - abs(u[k]))
        if s.delta_rate_max is not None:
            dtk = s.call_period if k == 0 else s.T
            row = (np.eye(N)[k] - (np.eye(N)[k - 1] if k else 0)) / dtk
            ineq(row, s.delta_rate_max - abs(u[k] - prev_u[k]) / dtk)
        if s.y_min is not None:
            ineq(Gy[k], y[k] - s.y_min)
        if s.y_max is not None:
            ineq(Gy[k], s.y_max - y[k])
        th = d.arrays["prediction"][1:, 3]
        if s.theta_max is not None:
            ineq(Gth[k], s.theta_max - abs(th[k]))
    if keep_out is not None:
        for k in range(N):
            ineq(Gy[k], y[k] - keep_out[k])
    if len(inputs) > 4 and block.name == "mpc-elliptical":
        for k in np.flatnonzero(g >= 1.0):
            ineq(np.abs(2 * (y[k] - ly) / s.y_s ** 2) * Gy[k], g[k] - 1.0)
    for grad, margin in inactive:
        g_bound += tol / margin * grad
    # hard rows active at the answer: |u| = delta_max, |u_k - u_k-1| = rate * T
    hard, viol = [], []
    prev = np.concatenate(([inputs[3]], u[:-1]))
    dt = np.full(N, s.T)
    dt[0] = s.call_period
    for k in range(N):
        if s.delta_max is not None and abs(abs(u[k]) - s.delta_max) < 1e-7:
            hard.append(np.eye(N)[k]); viol.append(2 * tol)
        if s.delta_rate_max is not None and abs(abs(u[k] - prev[k]) - s.delta_rate_max * dt[k]) < 1e-7:
            row = np.eye(N)[k] - (np.eye(N)[k - 1] if k else 0)
            hard.append(row); viol.append(2 * tol * dt[k])
    # delta u = (I - M H) A+ e + M g, with M = Z (Z' H Z)^-1 Z' on the null space Z of the
    # active hard rows A, e their violation and g the gradient error
    A = np.array(hard) if hard else np.zeros((0, N))
    _, sv, vt = np.linalg.svd(A) if hard else (None, np.zeros(0), np.eye(N))
    Z = vt[int(np.sum(sv > 1e-12)):].T
    M = Z @ np.linalg.inv(Z.T @ H @ Z) @ Z.T if Z.shape[1] else np.zeros((N, N))
    particular = np.abs((np.eye(N) - M @ H) @ np.linalg.pinv(A)) @ np.array(viol) if hard else 0.0
    # DAQP's own answer is exact up to round-off: a backward error of eps |H| |u| in the
    # gradient of its QP (the standard bound of a linear solve)
    roundoff = np.finfo(float).eps * (np.abs(M) @ (np.abs(H) @ np.abs(u)))
    return particular + np.abs(M) @ g_bound + roundoff


@pytest.mark.parametrize("controller", ["mpc-elliptical", "mpc-straight"])
def test_ipopt_answers_as_daqp_within_its_tolerance(controller):
    # DAQP's sequential QPs for the ellipse stop when the inputs move by < sqp_tol: run
    # them to their fixed point (the exact NLP answer) so only ipopt's tolerance is left
    tight = ["mpc.sqp_tol=1e-15", "mpc.sqp_max_iter=500"]
    daqp = testbench.run(controller=controller, scenario="overtake", record=False, overrides=tight)
    ipopt = testbench.run(controller=controller, scenario="overtake", record=False,
                          overrides=["mpc.solver=ipopt"])
    assert daqp.ok and ipopt.ok
    s = daqp.scenario.mpc_settings
    block_d = make_mpc(controller, s)
    block_i = make_mpc(controller, ipopt.scenario.mpc_settings)
    y_bounds = []
    for t, inputs in replay_inputs(daqp):
        block_d.step(t, inputs)
        block_i.step(t, inputs)
        dd, di = block_d.diagnostics, block_i.diagnostics
        assert di.status in ("ok", "slack"), di.status
        du = input_bound(block_d, dd, inputs, NLP_TOL)
        dy = np.abs(block_d.model.Gy) @ du
        # the applied input, and the predicted path (u(N-1) enters only r_last: not compared)
        assert abs(di.arrays["plan"][0] - dd.arrays["plan"][0]) <= du[0], t
        err = np.abs(di.arrays["prediction"][1:, 2] - dd.arrays["prediction"][1:, 2])
        assert np.all(err <= dy), (t, np.c_[err, dy])
        y_bounds.append(dy.max())
    # closed loop: each call's first input within its bound, propagated to first order
    gap = np.max(np.abs(np.array(ipopt.signals["y"]) - np.array(daqp.signals["y"])))
    assert gap <= sum(y_bounds), (gap, sum(y_bounds))
    assert ipopt.summary.to_dict()["collision"] is False


@pytest.mark.parametrize("calls", [
    (0, 2),  # t = 0 and 0.6 s
    pytest.param((0, 1, 2, 3), marks=pytest.mark.slow),  # + 0.3 s: bonmin's 6 s call
])
def test_bonmin_finds_the_exact_mixed_integer_optimum(calls):
    """bonmin's branch and bound on the big-M MIQP and the DAQP reduction to one QP agree
    on calls of the overtake: the same binaries, and the applied input and the predicted
    path within the bound derived from the NLP tolerance (bonmin solves its NLPs with ipopt
    at NLP_TOL). The call at 0.3 s costs bonmin ~6 s (some 59,000 constraint evaluations,
    many at NaN trial points), a call ~2 s otherwise: it runs with ``-m slow``."""
    r = testbench.run(controller="mpc-mixed-integer", scenario="overtake", record=False, duration=1.0)
    s = r.scenario.mpc_settings
    exact = make_mpc("mpc-mixed-integer", s)
    settings = MpcSettings(**{**s.__dict__, "solver": "bonmin"})
    bonmin = make_mpc("mpc-mixed-integer", settings)
    replayed = replay_inputs(r)
    for t, inputs in (replayed[i] for i in calls):
        exact.step(t, inputs)
        bonmin.step(t, inputs)
        de, db = exact.diagnostics, bonmin.diagnostics
        assert db.status in ("ok", "slack"), db.status
        assert np.array_equal(db.arrays["modes"], de.arrays["modes"])  # the same binaries
        # with the binaries fixed, bonmin's last NLP is ipopt's: the same derived bound
        du = input_bound(exact, de, inputs, NLP_TOL)
        assert abs(db.arrays["plan"][0] - de.arrays["plan"][0]) <= du[0], t
        err = np.abs(db.arrays["prediction"][1:, 2] - de.arrays["prediction"][1:, 2])
        assert np.all(err <= np.abs(exact.model.Gy) @ du), (t, err)


@pytest.mark.parametrize("controller, solver, word", [
    ("mpc-mixed-integer", "ipopt", "relax the binaries"),
    ("mpc-sloped", "bonmin", "use solver = 'daqp' or 'ipopt'"),
])
def test_a_solver_that_does_not_fit_is_one_line_exit_2(controller, solver, word, tmp_path):
    import subprocess
    import sys
    p = subprocess.run([sys.executable, "-m", "testbench", "run", "overtake", "--ctrl", controller,
                        "--set", f"mpc.solver={solver}", "--no-record"], capture_output=True, text=True,
                       cwd=tmp_path)
    assert p.returncode == 2, p.stderr
    assert word in p.stderr and "Traceback" not in p.stderr


def test_unknown_solver_is_a_scenario_error():
    with pytest.raises(ScenarioError, match="solver = 'gurobi'.*'daqp', 'ipopt', 'bonmin'"):
        make_mpc("mpc-sloped", MpcSettings(solver="gurobi"))


@pytest.mark.parametrize("controller", ["mpc-sloped", "mpc-elliptical", "mpc-mixed-integer"])
def test_daqp_rebuilt_every_call_answers_as_built_once(controller):
    """mpc.rebuild with DAQP condenses and sets the QP up anew per call (no hot start): the
    same QPs, so the same answers up to round-off; every call starts cold, so the active-set
    solver takes more iterations (what it costs in time is a benchmark's, bench_mpc.py)."""
    once = testbench.run(controller=controller, scenario="overtake", record=False)
    every = testbench.run(controller=controller, scenario="overtake", record=False,
                          overrides=["mpc.rebuild=true"])
    # two exact solves of one QP differ by round-off, amplified by the condition of its
    # Hessian (cold vs hot start take different active-set paths): eps cond(H) |y|
    H = make_mpc(controller, once.scenario.mpc_settings).qp.H
    bound = np.finfo(float).eps * np.linalg.cond(H) * np.max(np.abs(once.signals["y"]))
    np.testing.assert_allclose(every.signals["y"], once.signals["y"], rtol=0, atol=bound)
    cold, hot = (r.blocks[controller].scalars["iterations"].sum() for r in (every, once))
    assert cold > hot  # no hot start from the previous call's active set


def test_the_readme_solver_commands_run(tmp_path):
    """README "Controllers", Solvers: every command shown, as written, in a fresh folder."""
    import shlex
    import subprocess
    import sys
    from pathlib import Path

    readme = (Path(__file__).parents[1] / "README.md").read_text()
    part = readme.split("**Solvers.**", 1)[1].split("## ", 1)[0]
    commands = [line.split("#")[0].strip() for line in part.splitlines()
                if line.startswith("    testbench run")]
    assert len(commands) == 3
    for command in commands:
        argv = shlex.split(command)[1:]
        p = subprocess.run([sys.executable, "-m", "testbench", *argv], capture_output=True,
                           text=True, cwd=tmp_path)
        assert p.returncode == 0, (command, p.stderr)
        assert "completed             yes" in p.stdout and "fallbacks             0" in p.stdout, command
        assert "NLP0012I" not in p.stdout  # bonmin's own log stays off the output


@pytest.mark.parametrize("controller", ["mpc-straight", "mpc-sloped", "mpc-elliptical",
                                        "mpc-mixed-integer"])
def test_without_a_lead_measurement_the_casadi_solvers_plan_without_the_keep_out(controller):
    """A call whose lead-car inputs are missing (NaN) plans with no keep-out region, as DAQP
    does: a solved plan, not a fallback, and the same first input."""
    solver = "bonmin" if controller == "mpc-mixed-integer" else "ipopt"
    inputs = np.array([0.0, 2.5, 0.0, 0.0, np.nan, np.nan, np.nan])
    daqp = make_mpc(controller, MpcSettings(y_ref=7.5))
    casadi = make_mpc(controller, MpcSettings(y_ref=7.5, solver=solver))
    for block in (daqp, casadi):
        block.reset()
    expected, got = daqp.step(0.0, inputs), casadi.step(0.0, inputs)
    assert casadi.diagnostics.status in ("ok", "slack"), casadi.diagnostics.status
    assert got[0] == pytest.approx(expected[0], abs=1e-5)
