"""Plain transcriptions of the paper's problems in CasADi, for tests and benchmarks only.

Independent of the condensed DAQP solvers: the states are decision variables tied by the
dynamics of eq. (10) as equality constraints, every slack of eqs. (14)-(24) is an explicit
variable with its own W s^2 (separate slacks for the lower and upper side of each box, as
the paper's m slacks per step), and the binaries of eqs. (18)-(22) are variables. Solved
with qpOASES (QPs, and the MIQP with binaries fixed), ipopt (the elliptical NLP) or bonmin
(the MIQP). Slow (milliseconds to seconds per problem); never used inside a run.
"""

from __future__ import annotations

import contextlib
import itertools
import math
import os
import sys
from dataclasses import dataclass, field

import ctypes

import casadi as ca
import numpy as np

from controllers.mpc.settings import MpcSettings


@dataclass
class Problem:
    """One call's data: the measured state, the applied input and the lead (or None)."""

    x: float
    y: float
    theta: float
    delta_applied: float
    lead: tuple[float, float, float] | None = None  # (lead_x, lead_y, lead_v)


@dataclass
class RefResult:
    """A reference solution: inputs, eq. (15) cost (without r_last), and solver facts."""

    u: np.ndarray
    cost: float
    success: bool
    objective: float
    max_violation: float
    binaries: np.ndarray | None = None
    stats: dict = field(default_factory=dict)


def _predicted_x(s: MpcSettings, x0: float) -> np.ndarray:
    """x(1..N) of eq. (10) with u = 0 (x does not depend on u)."""
    x = [x0]
    for _ in range(s.N):
        x.append(x[-1] + s.v * s.T)
    return np.array(x[1:])


def _ymin(s: MpcSettings, xk: np.ndarray, xLk: np.ndarray, gamma2: float, slope_deg: float,
          x_s: float) -> np.ndarray:
    """Eq. (23) written out again (rather than imported), with the straight edge for 90 deg."""
    out = np.empty(xk.size)
    for i, (x, xl) in enumerate(zip(xk, xLk)):
        dist = abs(x - xl)
        if slope_deg >= 90.0:
            out[i] = gamma2 if dist <= x_s else -np.inf
        else:
            out[i] = min(gamma2, gamma2 + math.tan(math.radians(slope_deg)) * (x_s - dist))
    return out


def build(formulation: str, s: MpcSettings, prob: Problem):
    """The NLP dict and bounds of one call; returns (nlp, bounds, layout)."""
    N, T, v, l = s.N, s.T, s.v, s.l
    W = s.slack_weight
    x_s = s.x_safety
    Z = ca.SX.sym("z", 3, N)  # z(1..N)
    U = ca.SX.sym("u", N)
    w = [ca.vec(Z), U]
    lbw = [-np.inf * np.ones(3 * N), -np.inf * np.ones(N)]
    ubw = [np.inf * np.ones(3 * N), np.inf * np.ones(N)]
    if s.delta_max is not None:
        lbw[1] = -s.delta_max * np.ones(N)
        ubw[1] = s.delta_max * np.ones(N)
    discrete = [False] * (4 * N)
    g, lbg, ubg = [], [], []
    slacks = []

    def slack(name: str) -> ca.SX:
        sv = ca.SX.sym(name, N)
        w.append(sv)
        lbw.append(np.zeros(N))
        ubw.append(np.inf * np.ones(N))
        discrete.extend([False] * N)
        slacks.append(sv)
        return sv

    A = np.array([[1, 0, 0], [0, 1, v * T], [0, 0, 1]])
    B = np.array([0, 0, v / l * T])
    K = np.array([v * T, 0, 0])
    z = ca.DM([prob.x, prob.y, prob.theta])
    for k in range(N):
        znext = ca.mtimes(ca.DM(A), z) + ca.DM(B) * U[k] + ca.DM(K)
        g.append(Z[:, k] - znext)
        lbg.append(np.zeros(3))
        ubg.append(np.zeros(3))
        z = Z[:, k]
    if s.delta_rate_max is not None:
        u_prev = prob.delta_applied
        if s.delta_max is not None:
            u_prev = min(max(u_prev, -s.delta_max), s.delta_max)
        prev = ca.vertcat(u_prev, U[:-1])
        dt = np.full(N, T)
        dt[0] = s.call_period  # the applied input has been held for one call period
        g.append((U - prev) / ca.DM(dt))
        lbg.append(-s.delta_rate_max * np.ones(N))
        ubg.append(s.delta_rate_max * np.ones(N))
    yk = Z[1, :].T
    thk = Z[2, :].T
    xk = Z[0, :].T
    if s.y_min is not None:
        sl = slack("s_ylo")
        g.append(yk + sl - s.y_min)
        lbg.append(np.zeros(N))
        ubg.append(np.inf * np.ones(N))
    if s.y_max is not None:
        su = slack("s_yhi")
        g.append(s.y_max + su - yk)
        lbg.append(np.zeros(N))
        ubg.append(np.inf * np.ones(N))
    if s.theta_max is not None:
        tl = slack("s_thlo")
        tu = slack("s_thhi")
        g.append(thk + tl + s.theta_max)
        g.append(s.theta_max + tu - thk)
        lbg += [np.zeros(N), np.zeros(N)]
        ubg += [np.inf * np.ones(N), np.inf * np.ones(N)]
    bin_start = None
    if formulation != "mpc" and prob.lead is not None:
        lx, ly, lv = prob.lead
        xLk = lx + lv * T * np.arange(1, N + 1)
        gamma2 = ly + s.y_s
        if formulation in ("mpc-straight", "mpc-sloped"):
            slope = 90.0 if formulation == "mpc-straight" else s.slope_deg
            ymin = _ymin(s, _predicted_x(s, prob.x), xLk, gamma2, slope, x_s)
            sk = slack("s_ko")
            finite = np.isfinite(ymin)
            g.append(yk + sk - ca.DM(np.where(finite, ymin, 0.0)))
            lbg.append(np.zeros(N))
            ubg.append(np.where(finite, np.inf, np.inf))
            # rows without a bound: make them free
            lbg[-1] = np.where(finite, 0.0, -np.inf)
        elif formulation == "mpc-elliptical":
            se = slack("s_e")
            g.append(((xk - ca.DM(xLk)) / x_s) ** 2 + ((yk - ly) / s.y_s) ** 2 + se)
            lbg.append(np.ones(N))
            ubg.append(np.inf * np.ones(N))
        elif formulation == "mpc-mixed-integer":
            c = s.big_m
            gamma1 = s.gamma1_value
            F = ca.SX.sym("f", 3, N)
            bin_start = sum(len(b) for b in lbw)
            w.append(ca.vec(F))
            lbw.append(np.zeros(3 * N))
            ubw.append(np.ones(3 * N))
            discrete.extend([True] * (3 * N))
            phi1 = ca.DM(xLk - x_s)
            phi2 = ca.DM(xLk + x_s)
            f1, f2, f3 = F[0, :].T, F[1, :].T, F[2, :].T
            g += [phi1 - xk + c * f1, xk - phi1 + c * f2, xk - phi2 + c * f3]  # eq. (20)
            lbg += [np.zeros(N)] * 3
            ubg += [np.inf * np.ones(N)] * 3
            g.append(f1 + f2 + f3)  # eq. (19)
            lbg.append(2 * np.ones(N))
            ubg.append(2 * np.ones(N))
            s1, s2, s3 = slack("s1"), slack("s2"), slack("s3")
            g += [yk - gamma1 + c * f1 + s1, yk - gamma2 + c * f2 + s2, yk - gamma1 + c * f3 + s3]
            lbg += [np.zeros(N)] * 3
            ubg += [np.inf * np.ones(N)] * 3
        else:
            raise ValueError(f"unknown formulation {formulation}")
    track = s.q * ca.sumsqr(yk - s.y_ref)
    pen = sum((W * ca.sumsqr(sv) for sv in slacks), ca.SX(0))
    if s.R != 0.0:  # eq. (11)'s input term
        track = track + s.R * ca.sumsqr(U)
    J = track + pen + s.r_last * U[N - 1] ** 2
    nlp = {"x": ca.vertcat(*w), "f": J, "g": ca.vertcat(*g)}
    bounds = {"lbx": np.concatenate(lbw), "ubx": np.concatenate(ubw),
              "lbg": np.concatenate(lbg), "ubg": np.concatenate(ubg)}
    cost_fn = ca.Function("cost", [nlp["x"]], [track + pen])
    layout = {"N": N, "u": slice(3 * N, 4 * N), "discrete": discrete, "cost": cost_fn,
              "g": ca.Function("g", [nlp["x"]], [nlp["g"]]),
              "n_bin_start": bin_start}
    return nlp, bounds, layout


@contextlib.contextmanager
def _quiet():
    """Silence the C libraries' own printing (qpOASES' banner, bonmin's log) at fd level."""
    sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no real stdout (embedded interpreters): nothing to silence
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        _flush_c_stdout()  # what the C code buffered goes to /dev/null, not to the caller
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def _flush_c_stdout() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C runtime to flush (non-POSIX): best effort
        pass


def _violation(layout, bounds, wopt: np.ndarray) -> float:
    gval = np.array(layout["g"](wopt)).ravel()
    viol = np.maximum(bounds["lbg"] - gval, 0.0)
    viol = np.maximum(viol, gval - bounds["ubg"])
    bx = np.maximum(bounds["lbx"] - wopt, 0.0)
    bx = np.maximum(bx, wopt - bounds["ubx"])
    return float(max(viol.max(initial=0.0), bx.max(initial=0.0)))


def _result(layout, bounds, sol, solver) -> RefResult:
    wopt = np.array(sol["x"]).ravel()
    stats = solver.stats()
    u = wopt[layout["u"]]
    bins = None
    if layout["n_bin_start"] is not None:
        start = layout["n_bin_start"]
        bins = wopt[start: start + 3 * layout["N"]].reshape(layout["N"], 3).T
    return RefResult(u=u, cost=float(layout["cost"](wopt)), success=bool(stats.get("success", False)),
                     objective=float(sol["f"]), max_violation=_violation(layout, bounds, wopt),
                     binaries=bins, stats={"return_status": stats.get("return_status"),
                                           "t_wall_total": stats.get("t_wall_total")})


def _fix_modes(bounds: dict, start: int, N: int, modes) -> None:
    """Fix the binaries to the modes 1/2/3 per step (mode i: f_i = 0, the others 1)."""
    fixed = np.ones((N, 3))
    fixed[np.arange(N), np.asarray(modes, dtype=int) - 1] = 0.0
    bounds["lbx"][start: start + 3 * N] = fixed.ravel()
    bounds["ubx"][start: start + 3 * N] = fixed.ravel()


def solve_qp(formulation: str, s: MpcSettings, prob: Problem, modes: np.ndarray | None = None) -> RefResult:
    """A QP formulation (or the MIQP with its modes 1/2/3 per step fixed) by qpOASES."""
    nlp, bounds, layout = build(formulation, s, prob)
    if modes is not None:
        _fix_modes(bounds, layout["n_bin_start"], s.N, modes)
    with _quiet():
        solver = ca.qpsol("ref", "qpoases", nlp, {"printLevel": "none", "error_on_fail": False})
        sol = solver(**bounds)
    return _result(layout, bounds, sol, solver)


def solve_nlp(formulation: str, s: MpcSettings, prob: Problem, u_guess: np.ndarray | None = None) -> RefResult:
    """The elliptical NLP by ipopt from the inputs u_guess (states simulated from them)."""
    nlp, bounds, layout = build(formulation, s, prob)
    w0 = _initial_guess(s, prob, u_guess, nlp["x"].numel(), bounds)
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.tol": 1e-12,
            "ipopt.constr_viol_tol": 1e-10, "ipopt.sb": "yes", "error_on_fail": False,
            "ipopt.max_iter": 3000}
    with _quiet():
        solver = ca.nlpsol("ref", "ipopt", nlp, opts)
        sol = solver(x0=w0, **bounds)
    return _result(layout, bounds, sol, solver)


def solve_miqp_bonmin(s: MpcSettings, prob: Problem, u_guess: np.ndarray | None = None) -> RefResult:
    """The big-M MIQP of eqs. (18)-(22) by bonmin (branch and bound)."""
    nlp, bounds, layout = build("mpc-mixed-integer", s, prob)
    w0 = _initial_guess(s, prob, u_guess, nlp["x"].numel(), bounds)
    opts = {"discrete": layout["discrete"], "print_time": False, "error_on_fail": False,
            "bonmin.print_level": 0, "bonmin.bb_log_level": 0, "bonmin.nlp_log_level": 0,
            "bonmin.algorithm": "B-BB", "bonmin.allowable_gap": 0.0,
            "bonmin.allowable_fraction_gap": 0.0, "bonmin.integer_tolerance": 1e-9,
            "bonmin.tol": 1e-10}
    with _quiet():
        solver = ca.nlpsol("ref", "bonmin", nlp, opts)
        sol = solver(x0=w0, **bounds)
    return _result(layout, bounds, sol, solver)


def solve_miqp_enumerate(s: MpcSettings, prob: Problem) -> tuple[RefResult, tuple[int, ...]]:
    """The MIQP by trying all 3^N binary patterns (one qpOASES QP each): small N only.

    A pattern that eq. (20) excludes shows up as a failed or constraint-violating QP.
    """
    nlp, bounds, layout = build("mpc-mixed-integer", s, prob)
    with _quiet():
        solver = ca.qpsol("ref", "qpoases", nlp, {"printLevel": "none", "error_on_fail": False})
    best: RefResult | None = None
    best_modes: tuple[int, ...] = ()
    for modes in itertools.product((1, 2, 3), repeat=s.N):
        _fix_modes(bounds, layout["n_bin_start"], s.N, modes)
        with _quiet():
            sol = solver(**bounds)
        r = _result(layout, bounds, sol, solver)
        if not r.success or r.max_violation > 1e-6:
            continue
        if best is None or r.objective < best.objective:
            best, best_modes = r, modes
    if best is None:
        raise RuntimeError("no binary pattern satisfies eq. (20)")
    return best, best_modes


def _initial_guess(s: MpcSettings, prob: Problem, u_guess, n: int, bounds) -> np.ndarray:
    """States simulated by eq. (10) from the guessed inputs; slacks at their needed value."""
    u = np.zeros(s.N) if u_guess is None else np.asarray(u_guess, dtype=float)
    z = np.array([prob.x, prob.y, prob.theta])
    Z = []
    for k in range(s.N):
        z = np.array([z[0] + s.v * s.T, z[1] + s.v * s.T * z[2], z[2] + s.v / s.l * s.T * u[k]])
        Z.append(z)
    w0 = np.zeros(n)
    w0[: 3 * s.N] = np.array(Z).ravel()
    w0[3 * s.N: 4 * s.N] = u
    return np.clip(w0, bounds["lbx"], bounds["ubx"])
