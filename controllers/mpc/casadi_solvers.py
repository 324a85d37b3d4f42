"""The MPC formulations solved by general-purpose solvers through CasADi (``mpc.solver``).

``"ipopt"`` solves any formulation but the mixed-integer one as an NLP (the elliptical
keep-out of eq. (17) as the non-convex NLP it is, the QPs as convex NLPs); ``"bonmin"``
solves the big-M MIQP of eqs. (18)-(22) with real binaries by branch and bound, as the
thesis' YALMIP model did. The problem is the paper's, uncondensed as YALMIP states it:
states z(1..N) tied by eq. (10) as equality constraints, one explicit slack per soft row
and side with weight W (eq. (15)), the binaries as variables. It has the same optimum as
the DAQP formulations (the same cost, limits and keep-out rows; y(1) is fixed by the
measured state in both), so the two solver families answer the same question.

``mpc.rebuild = true`` formulates the problem and creates the solver anew at every call,
as YALMIP does on every call of the thesis' MATLAB (CasADi's symbolic derivatives and
the solver's set-up included in the call); otherwise the problem is built once with the
call's data as parameters and bounds, and each call only solves it.

Only this module imports casadi; ``make_mpc`` loads it when a CasADi solver is chosen.
"""

from __future__ import annotations

import contextlib
import ctypes
import io
import math
import os
import sys
import time
from dataclasses import dataclass
from typing import Any, Iterator

import casadi as ca
import numpy as np

from controllers.mpc.dynamic import dynamic_ymin
from controllers.mpc.elliptical import pass_side
from controllers.mpc.ocp import (SLACK_REPORT, Lead, MpcBlock, Plan, ellipse_polygon,
                                 profile_arrays)
from controllers.mpc.settings import MpcSettings
from testbench.core.errors import ScenarioError

NLP_TOL = 1e-9
"""ipopt's ``tol``, its absolute dual, primal and complementarity tolerances and its bound
relaxation (bonmin's NLPs too): a constraint may be violated by up to twice this (the
relaxation of a bound below 1 plus the violation tolerance). The answers agree with DAQP's to within what this tolerance allows: see
``tests/test_mpc_casadi.py`` for the bound derived from it."""

PARAMETERS = ("x0", "y0", "theta0", "u_prev", "lead_x", "lead_y", "lead_v")
"""The call's data, in the order of the problem's parameter vector; a problem without a
keep-out has only the first four."""

KEEP_OUT = ("mpc-elliptical", "mpc-mixed-integer", "mpc-straight", "mpc-sloped")


@dataclass
class Formulated:
    """One formulation's problem and solver, with where its parts sit in the variables."""

    solver: Any
    """The ``casadi.nlpsol`` Function."""
    n_w: int
    u: slice
    z: slice
    """States z(1..N), column-major (x, y, theta per step)."""
    slacks: np.ndarray
    """Indices of every slack variable."""
    binaries: slice | None
    rows: dict[str, slice]
    """Constraint rows by name: "dynamics", "rate", "keep_out", ..."""
    lbg: np.ndarray
    ubg: np.ndarray
    lbw: np.ndarray
    ubw: np.ndarray
    discrete: list[bool]
    build_time: float


class _Builder:
    """Collects variables, constraint rows and their bounds (a small YALMIP)."""

    def __init__(self) -> None:
        self.w: list[ca.SX] = []
        self.lbw: list[np.ndarray] = []
        self.ubw: list[np.ndarray] = []
        self.discrete: list[bool] = []
        self.g: list[ca.SX] = []
        self.lbg: list[np.ndarray] = []
        self.ubg: list[np.ndarray] = []
        self.rows: dict[str, slice] = {}
        self._nw = 0
        self._ng = 0

    def var(self, name: str, n: int, lo: float, hi: float, discrete: bool = False) -> tuple[ca.SX, slice]:
        v = ca.SX.sym(name, n)
        self.w.append(v)
        self.lbw.append(np.full(n, lo))
        self.ubw.append(np.full(n, hi))
        self.discrete += [discrete] * n
        where = slice(self._nw, self._nw + n)
        self._nw += n
        return v, where

    def rows_of(self, name: str, expr: ca.SX, lo: float, hi: float) -> None:
        n = expr.numel()
        self.g.append(expr)
        self.lbg.append(np.full(n, lo))
        self.ubg.append(np.full(n, hi))
        self.rows[name] = slice(self._ng, self._ng + n)
        self._ng += n


def formulate(formulation: str, s: MpcSettings, solver: str, lead: bool = True) -> Formulated:
    """The uncondensed problem of one formulation and its CasADi solver; ``lead=False``:
    the problem of a call without a lead car, which has no keep-out at all (no rows, no
    slacks, no binaries, no lead parameters), so that no stand-in lead enters it."""
    start = time.perf_counter()
    N, T, v, l = s.N, s.T, s.v, s.l
    with_lead = lead and formulation in KEEP_OUT
    b = _Builder()
    P = ca.SX.sym("p", len(PARAMETERS) if with_lead else 4)
    x0, y0, th0, u_prev = P[0], P[1], P[2], P[3]
    dmax = s.delta_max if s.delta_max is not None else math.inf
    Z, z_at = b.var("z", 3 * N, -math.inf, math.inf)
    U, u_at = b.var("u", N, -dmax, dmax)
    slacks: list[ca.SX] = []
    slack_at: list[slice] = []

    def slack(name: str) -> ca.SX:
        sv, at = b.var(name, N, 0.0, math.inf)
        slacks.append(sv)
        slack_at.append(at)
        return sv

    xk, yk, thk = Z[0::3], Z[1::3], Z[2::3]
    prev = ca.vertcat(x0, y0, th0)
    dyn = []
    for k in range(N):  # eq. (10)
        nxt = ca.vertcat(prev[0] + v * T, prev[1] + v * T * prev[2], prev[2] + v / l * T * U[k])
        dyn.append(Z[3 * k: 3 * k + 3] - nxt)
        prev = Z[3 * k: 3 * k + 3]
    b.rows_of("dynamics", ca.vertcat(*dyn), 0.0, 0.0)
    if s.delta_rate_max is not None:  # eq. (25c), hard; the first step over the call period
        dt = np.full(N, T)
        dt[0] = s.call_period
        b.rows_of("rate", (U - ca.vertcat(u_prev, U[:-1])) / ca.DM(dt),
                  -s.delta_rate_max, s.delta_rate_max)
    if s.y_min is not None:
        b.rows_of("y_min", yk + slack("s_ylo") - s.y_min, 0.0, math.inf)
    if s.y_max is not None:
        b.rows_of("y_max", s.y_max + slack("s_yhi") - yk, 0.0, math.inf)
    if s.theta_max is not None:
        b.rows_of("theta_min", thk + slack("s_thlo") + s.theta_max, 0.0, math.inf)
        b.rows_of("theta_max", s.theta_max + slack("s_thhi") - thk, 0.0, math.inf)
    binaries = _keep_out_rows(b, formulation, s, xk, yk, P, slack) if with_lead else None
    track = s.q * ca.sumsqr(yk - s.y_ref)
    penalty = s.slack_weight * sum((ca.sumsqr(sv) for sv in slacks), ca.SX(0))
    inputs = s.R * ca.sumsqr(U) if s.R != 0.0 else ca.SX(0)  # eq. (11)'s ||u||^2_R
    nlp = {"x": ca.vertcat(*b.w), "p": P,
           "f": track + penalty + inputs + s.r_last * U[N - 1] ** 2,
           "g": ca.vertcat(*b.g)}
    with quiet():
        fn = ca.nlpsol(formulation.replace("-", "_"), solver, nlp, solver_options(solver, b.discrete))
    slack_index = np.concatenate([np.arange(a.start, a.stop) for a in slack_at]) if slack_at \
        else np.zeros(0, dtype=int)
    return Formulated(fn, b._nw, u_at, z_at, slack_index,
                      binaries, b.rows, np.concatenate(b.lbg), np.concatenate(b.ubg),
                      np.concatenate(b.lbw), np.concatenate(b.ubw), b.discrete,
                      time.perf_counter() - start)


def _keep_out_rows(b: _Builder, formulation: str, s: MpcSettings, xk: ca.SX, yk: ca.SX,
                   P: ca.SX, slack) -> slice | None:
    """The keep-out around the lead (its x, y, v the parameters 4-6); returns where the
    mixed-integer's binaries sit (None for the others)."""
    lead_x, lead_y, lead_v = P[4], P[5], P[6]
    xLk = lead_x + lead_v * s.T * ca.DM(np.arange(1, s.N + 1))
    if formulation == "mpc-elliptical":  # eq. (17)
        g = ((xk - xLk) / s.x_safety) ** 2 + ((yk - lead_y) / s.y_s) ** 2 + slack("s_e")
        b.rows_of("keep_out", g, 1.0, math.inf)
        return None
    if formulation == "mpc-mixed-integer":
        return _mixed_integer_rows(b, s, xk, yk, xLk, lead_y, slack)
    b.rows_of("keep_out", yk + slack("s_ko"), -math.inf, math.inf)  # straight, sloped: ymin per call
    return None


def _mixed_integer_rows(b: _Builder, s: MpcSettings, xk: ca.SX, yk: ca.SX, xLk: ca.SX,
                        lead_y: ca.SX, slack) -> slice:
    """Eqs. (19)-(22): three binaries per step, big-M c; returns where the binaries sit."""
    N, c = s.N, s.big_m
    F, at = b.var("f", 3 * N, 0.0, 1.0, discrete=True)
    f1, f2, f3 = F[0::3], F[1::3], F[2::3]
    phi1, phi2 = xLk - s.x_safety, xLk + s.x_safety
    gamma1, gamma2 = s.gamma1_value, lead_y + s.y_s
    b.rows_of("eq20", ca.vertcat(phi1 - xk + c * f1, xk - phi1 + c * f2, xk - phi2 + c * f3),
              0.0, math.inf)
    b.rows_of("eq19", f1 + f2 + f3, 2.0, 2.0)
    s1, s2, s3 = slack("s1"), slack("s2"), slack("s3")
    b.rows_of("keep_out", ca.vertcat(yk - gamma1 + c * f1 + s1, yk - gamma2 + c * f2 + s2,
                                     yk - gamma1 + c * f3 + s3), 0.0, math.inf)
    return at


def solver_options(solver: str, discrete: list[bool]) -> dict[str, Any]:
    """Quiet options with the tolerances of ``NLP_TOL`` (the solver's own defaults otherwise)."""
    # record_time: without it CasADi keeps no t_wall_total, and every call's solve_time is NaN;
    # show_eval_warnings: CasADi's line on stderr for every NaN or inf at a trial point
    # (bonmin's search met 59,000 on one overtake call, half its 12 s); the call's status
    # carries the solver's word instead
    base: dict[str, Any] = {"print_time": False, "record_time": True, "error_on_fail": False,
                            "show_eval_warnings": False}
    tols = {"tol": NLP_TOL, "dual_inf_tol": NLP_TOL, "constr_viol_tol": NLP_TOL,
            "compl_inf_tol": NLP_TOL, "bound_relax_factor": NLP_TOL}
    if solver == "ipopt":
        return {**base, **{f"ipopt.{k}": val for k, val in tols.items()},
                "ipopt.print_level": 0, "ipopt.sb": "yes", "ipopt.max_iter": 3000}
    return {**base, "discrete": discrete, "bonmin.print_level": 0, "bonmin.bb_log_level": 0,
            "bonmin.nlp_log_level": 0, "bonmin.fp_log_level": 0, "bonmin.lp_log_level": 0,
            "bonmin.milp_log_level": 0, "bonmin.oa_log_level": 0, "bonmin.algorithm": "B-BB",
            "bonmin.allowable_gap": 0.0, "bonmin.allowable_fraction_gap": 0.0,
            "bonmin.integer_tolerance": 1e-9, **{f"bonmin.{k}": val for k, val in tols.items()}}


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """Keep the C solvers' own printing (ipopt's banner, bonmin's and Cbc's logs) off the
    run's stdout, at file-descriptor level."""
    if sys.stdout is not None:  # None under pythonw and some embedded interpreters
        sys.stdout.flush()
    try:
        saved = os.dup(1)
    except OSError:  # no real stdout (embedded interpreters): silence Python's only
        with contextlib.redirect_stdout(io.StringIO()):
            yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        with contextlib.redirect_stdout(io.StringIO()):
            yield
    finally:
        with contextlib.suppress(OSError, AttributeError):  # no C runtime to flush
            ctypes.CDLL(None).fflush(None)
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


class CasadiMpc(MpcBlock):
    """One MPC formulation solved by ipopt or bonmin through CasADi, per call or built once."""

    def __init__(self, name: str, settings: MpcSettings, formulation: str,
                 slope_deg: float = 90.0) -> None:
        super().__init__(name, settings)
        self.formulation = formulation
        self.slope_deg = float(slope_deg)
        self.uses_lead = formulation in KEEP_OUT
        if not self.uses_lead:
            self.inputs = ("x", "y", "theta", "delta")
        self._problems: dict[bool, Formulated] = {}
        """Built once (``rebuild`` false), by whether the call has a lead car: with one and
        without (the lead-less one when a call first lacks the lead)."""
        if not settings.rebuild:  # now, so that a solver that cannot be set up fails here
            self._problems[self.uses_lead] = self._formulate(self.uses_lead)

    def _formulate(self, lead: bool) -> Formulated:
        s = self.settings
        try:
            return formulate(self.formulation, s, s.solver, lead)
        except RuntimeError as error:  # CasADi's own: e.g. the plug-in cannot load
            first = str(error).strip().splitlines()[-1] if str(error).strip() else "no message"
            raise ScenarioError(f"mpc setting solver = {s.solver!r}: CasADi cannot set "
                                f"up {self.formulation} ({first}); use solver = 'daqp'") from None

    def _plan(self, t: float, x0: float, y0: float, th0: float, u_prev: float,
              lead: Lead | None) -> Plan:
        s = self.settings
        keep_out = lead is not None and self.uses_lead  # no lead car: no keep-out
        problem = self._problems.get(keep_out)
        built = problem is None
        if problem is None:
            problem = self._formulate(keep_out)
            if not s.rebuild:
                self._problems[keep_out] = problem
        lbg, ubg = problem.lbg, problem.ubg
        p = [x0, y0, th0, u_prev]
        xk = x0 + self.model.kvT
        ymin = None
        if keep_out:
            p += [lead.x, lead.y, lead.v]
            if self.formulation in ("mpc-straight", "mpc-sloped"):
                xLk = lead.x + lead.v * self.model.k * s.T
                ymin = dynamic_ymin(xk, xLk, lead.y + s.y_s, s.x_safety, self.slope_deg)
                lbg = lbg.copy()
                lbg[problem.rows["keep_out"]] = np.where(ymin > -1e29, ymin, -math.inf)
        w0 = self._guess(problem, t, x0, y0, th0, lead)
        with quiet():  # (casadi prints bonmin's log through Python's sys.stdout too)
            sol = problem.solver(x0=w0, p=np.array(p), lbx=problem.lbw, ubx=problem.ubw, lbg=lbg, ubg=ubg)
        stats = problem.solver.stats()
        w = np.array(sol["x"]).ravel()
        u = w[problem.u]
        z = w[problem.z]
        y, th = z[1::3], z[2::3]
        sl = w[problem.slacks]
        scalars = {"build_time": problem.build_time if built else 0.0,
                   "solver_iterations": float(stats.get("iter_count", math.nan) or math.nan)}
        solve_time = float(stats.get("t_wall_total", math.nan) or math.nan)
        if not (stats.get("success") and np.isfinite(w).all()):
            return Plan(u, f"{s.solver}:{stats.get('return_status', 'failed')}", False,
                        solve_time=solve_time, scalars=scalars)
        cost = s.q * float(np.dot(y - s.y_ref, y - s.y_ref)) + s.slack_weight * float(np.dot(sl, sl))
        if s.R != 0.0:
            cost += s.R * float(np.dot(u, u))
        max_slack = float(sl.max()) if sl.size else 0.0
        status = "ok" if max_slack <= SLACK_REPORT else "slack"
        arrays = self._keep_out_arrays(w, problem, xk, ymin, lead) if keep_out else {}
        return Plan(u, status, True, cost=cost, max_slack=max_slack, solve_time=solve_time,
                    iterations=int(stats.get("iter_count", 0) or 0), scalars=scalars,
                    arrays=arrays, y=y, theta=th)

    def _guess(self, problem: Formulated, t: float, x0: float, y0: float, th0: float,
               lead: Lead | None) -> np.ndarray:
        """The shifted previous plan (zeros at first), its states by eq. (10); for the
        ellipse, predicted points on the lead's centre line moved to the side the
        overtake passes (the gradient of eq. (17) vanishes there)."""
        s = self.settings
        m = self.model
        u = self.shifted_plan(t)
        u = np.zeros(s.N) if u is None else u
        y = y0 + m.kvT * th0 + m.Gy @ u
        if self.formulation == "mpc-elliptical" and lead is not None:
            r2 = 1.0 - ((x0 + m.kvT - lead.x_at(m.k * s.T)) / s.x_safety) ** 2
            centre = (r2 > 0.0) & (np.abs(y - lead.y) <= 1e-6)
            y = np.where(centre, lead.y + pass_side(s, lead, y0) * s.y_s * np.sqrt(np.maximum(r2, 0.0)), y)
        w0 = np.zeros(problem.n_w)
        z = np.empty(3 * s.N)
        z[0::3], z[1::3], z[2::3] = x0 + m.kvT, y, th0 + m.Gth @ u
        w0[problem.z] = z
        w0[problem.u] = u
        if problem.binaries is not None:
            w0[problem.binaries] = 2.0 / 3.0
        return np.clip(w0, problem.lbw, problem.ubw)

    def _keep_out_arrays(self, w: np.ndarray, problem: Formulated, xk: np.ndarray,
                         ymin: np.ndarray | None, lead: Lead) -> dict[str, np.ndarray]:
        s = self.settings
        xs = s.x_safety
        if self.formulation == "mpc-elliptical":
            return {"keep_out": ellipse_polygon(lead.x, lead.y, xs, s.y_s)}
        if ymin is not None:
            return {"keep_out_bound": profile_arrays(xk, ymin)}
        if problem.binaries is not None:  # the mode per step: the binary that is 0
            f = np.round(w[problem.binaries]).reshape(s.N, 3)
            return {"modes": (1 + np.argmin(f, axis=1)).astype(float)}
        return {}


