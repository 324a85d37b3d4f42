"""MPC figures: per-call latency of every formulation, the 12 s overtake's total controller
time against the thesis' Table II, and the solution quality against reference solvers.

Run: python benchmarks/bench_mpc.py [--repeats N] [--no-check] [--alternatives] [--casadi]

Per-call latency is the scheduler's wall time of one ``step`` (Python included), gathered
over ``--repeats`` closed-loop runs through ``testbench.run`` on one core. Two settings:
the overtake of Fig. 10 (N = 15, T = 0.3) and the lane change of Figs. 8/9 (N = 10,
T = 0.1; the overtaking formulations run the overtake scenario with that horizon).

Goals (issue 3, this machine, one core): straight and sloped median <= 0.2 ms and p95 <=
0.4 ms; elliptical median <= 1 ms; mixed-integer median <= 0.8 ms with optimal answers;
each formulation's 12 s total below 1 % of its Table II figure.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))  # the MPC oracle

from _stats import machine, pin_to_one_core, stats  # noqa: E402

import testbench  # noqa: E402
from controllers.mpc import MpcSettings, make_mpc  # noqa: E402
from oracles import mpc_reference as ref  # noqa: E402

OVERTAKERS = ("mpc-mixed-integer", "mpc-elliptical", "mpc-straight", "mpc-sloped")
TABLE_II = {  # s, the thesis' MATLAB/Yalmip figures for the 12 s overtake
    "mpc-mixed-integer": 3.22,
    "mpc-elliptical": 20.02,
    "mpc-straight": 1.78,
    "mpc-sloped": 1.85,
}
GOALS_MS = {  # (median, p95) goals per call in the overtake; None = no goal
    "mpc-straight": (0.2, 0.4),
    "mpc-sloped": (0.2, 0.4),
    "mpc-elliptical": (1.0, None),
    "mpc-mixed-integer": (0.8, None),
}
LANE_CHANGE = ["mpc.N=10", "mpc.T=0.1"]


def runs(controller: str, scenario: str, overrides: list[str], repeats: int):
    """``repeats`` closed-loop runs (after one warm-up); their controller records."""
    testbench.run(controller=controller, scenario=scenario, record=False, overrides=overrides)
    out = []
    for _ in range(repeats):
        r = testbench.run(controller=controller, scenario=scenario, record=False,
                          overrides=overrides)
        if not r.ok:
            raise SystemExit(f"{controller} in {scenario} failed: {r.failure}")
        out.append(r)
    return out


def call_inputs(r) -> list[tuple[float, np.ndarray]]:
    """The inputs each controller call saw, rebuilt from the run's signals (zero latency:
    the delta on the bus just before a call is the one applied)."""
    rec = r.blocks[r.controller]
    sig = r.signals
    ticks = np.searchsorted(r.times, rec.times - 1e-9)
    out = []
    for k in ticks:
        applied = sig["delta"][k - 1] if k > 0 else 0.0
        lead = [sig[n][k] for n in ("lead_x", "lead_y", "lead_v")] if "lead_x" in sig else []
        out.append((float(r.times[k]), np.array([sig["x"][k], sig["y"][k], sig["theta"][k],
                                                 applied, *lead])))
    return out


def quality(r, every: int) -> tuple[float, float, int, float]:
    """Replay a run's calls and compare every ``every``-th answer with the reference
    solver: (max relative cost difference, max |delta(k) difference|, calls checked, and
    for the MIQP the smallest relative margin by which bonmin's binary pattern, solved
    exactly, costs more than ours (>= 0: ours is optimal; bonmin's own cost may undercut
    by its ~1e-8 constraint tolerance))."""
    name = r.controller
    s = run_settings(r)
    block = make_mpc(name, s)
    worst_rel = worst_du = 0.0
    margin = np.inf
    checked = 0
    recorded = r.blocks[name].scalars["cost"]
    for i, (t, inputs) in enumerate(call_inputs(r)):
        block.step(t, inputs[: len(block.inputs)])
        d = block.diagnostics
        if not np.isclose(d.scalars["cost"], recorded[i], rtol=1e-9, atol=1e-9):
            raise SystemExit(f"{name}: replay differs from the run at call {i}")
        if i % every:
            continue
        lead = tuple(inputs[4:7]) if len(inputs) > 4 else None
        prob = ref.Problem(*inputs[:4], lead)
        if name == "mpc-elliptical":
            rr = ref.solve_nlp(name, s, prob, u_guess=d.arrays["plan"])
        elif name == "mpc-mixed-integer":
            rr = ref.solve_miqp_bonmin(s, prob, u_guess=d.arrays["plan"])
            modes = 1 + np.argmin(np.round(rr.binaries), axis=0)
            exact = ref.solve_qp(name, s, prob, modes=modes)
            margin = min(margin, (exact.cost - d.scalars["cost"]) / max(1.0, abs(exact.cost)))
        else:
            rr = ref.solve_qp(name, s, prob)
        worst_rel = max(worst_rel, abs(d.scalars["cost"] - rr.cost) / max(1.0, abs(rr.cost)))
        worst_du = max(worst_du, abs(d.arrays["plan"][0] - rr.u[0]))
        checked += 1
    return worst_rel, worst_du, checked, margin


def alternatives(r_ell, r_mi) -> None:
    """Per-call times of the general-purpose CasADi solvers on the same calls (solve only,
    construction excluded), for the record of why the formulations use their own solvers."""
    import time

    import casadi as ca

    def per_call(r, name, plugin, opts, every=1):
        s = run_settings(r)
        block = make_mpc(name, s)
        times, rel, ok = [], 0.0, 0
        for i, (t, inputs) in enumerate(call_inputs(r)):
            warm = block.shifted_plan(t)
            block.step(t, inputs)
            if i % every:
                continue
            prob = ref.Problem(*inputs[:4], tuple(inputs[4:7]))
            nlp, bounds, layout = ref.build(name, s, prob)
            extra = {"discrete": layout["discrete"]} if plugin == "bonmin" else {}
            with ref._quiet():
                solver = ca.nlpsol("alt", plugin, nlp, {**opts, **extra})
            w0 = ref._initial_guess(s, prob, warm, nlp["x"].numel(), bounds)
            start = time.perf_counter()
            with ref._quiet():
                sol = solver(x0=w0, **bounds)
            times.append(time.perf_counter() - start)
            if solver.stats().get("success"):
                ok += 1
                mine = block.diagnostics.scalars["cost"]
                rel = max(rel, abs(float(layout["cost"](sol["x"])) - mine) / max(1.0, abs(mine)))
        med, p95, mx = stats(np.array(times), 1e3)
        print(f"{name:<19} {plugin:<22} calls {len(times):3d}  median {med:8.2f}  p95 {p95:8.2f}"
              f"  max {mx:8.2f} ms; converged {ok}/{len(times)}; max relative cost "
              f"difference to ours {rel:.1e}")

    quiet = {"print_time": False, "error_on_fail": False}
    ipopt = {**quiet, "ipopt.print_level": 0, "ipopt.sb": "yes"}
    per_call(r_ell, "mpc-elliptical", "ipopt", ipopt)
    per_call(r_ell, "mpc-elliptical", "sqpmethod", {
        **quiet, "qpsol": "daqp", "convexify_strategy": "eigen-clip", "print_header": False,
        "print_iteration": False, "print_status": False, "qpsol_options": {"error_on_fail": False}})
    per_call(r_mi, "mpc-mixed-integer", "bonmin", {
        **quiet, "bonmin.print_level": 0, "bonmin.bb_log_level": 0, "bonmin.nlp_log_level": 0},
        every=8)


CASADI_CASES = (  # (formulation, solver, duration of the run in s)
    ("mpc-straight", "ipopt", 12.0),
    ("mpc-sloped", "ipopt", 12.0),
    ("mpc-elliptical", "ipopt", 12.0),
    ("mpc-mixed-integer", "bonmin", 3.0),  # ~2 s per call: the first 10 calls only
)


def casadi_latency() -> None:
    """Per-call latency of the product's ``mpc.solver = ipopt / bonmin`` (through CasADi),
    built once and rebuilt every call (``mpc.rebuild``, as YALMIP), in closed loop."""
    for name, solver, duration in CASADI_CASES:
        for rebuild in (False, True):
            overrides = [f"mpc.solver={solver}", f"mpc.rebuild={str(rebuild).lower()}"]
            r = testbench.run(controller=name, scenario="overtake", record=False,
                              overrides=overrides, duration=duration)
            if not r.ok:
                raise SystemExit(f"{name} with {solver} failed: {r.failure}")
            wall = r.blocks[name].wall_times
            med, p95, mx = stats(wall, 1e3)
            total40 = float(np.median(wall)) * 40
            print(f"{name:<19} {solver:<6} {'rebuilt' if rebuild else 'once':<8} calls {wall.size:3d}"
                  f"  median {med:8.2f}  p95 {p95:8.2f}  max {mx:8.2f} ms;  40 calls ~{total40:7.2f} s"
                  f"  (Table II {TABLE_II[name]:.2f} s)")


def run_settings(r) -> MpcSettings:
    """The MpcSettings the run's controller had (the scenario's typed [mpc] table)."""
    return r.scenario.mpc_settings


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=10)
    ap.add_argument("--no-check", action="store_true", help="skip the reference-solver check")
    ap.add_argument("--alternatives", action="store_true",
                    help="also time ipopt, sqpmethod+daqp and bonmin on the same calls")
    ap.add_argument("--casadi", action="store_true",
                    help="also time mpc.solver = ipopt / bonmin, built once and rebuilt per call")
    args = ap.parse_args()
    where = machine()
    pin_to_one_core()
    print(f"# bench_mpc: {where}; pinned to one core")
    print("# per-call latency (ms): scheduler wall time of step(); solver = DAQP's own time")
    verdicts = []
    results = {}
    for label, cases in (
        ("overtake N=15 T=0.3", [(n, "overtake", []) for n in OVERTAKERS]
         + [("mpc", "lane-change", ["mpc.N=15", "mpc.T=0.3"])]),
        ("lane-change N=10 T=0.1", [("mpc", "lane-change", [])]
         + [(n, "overtake", LANE_CHANGE) for n in OVERTAKERS]),
    ):
        print(f"\n## {label}")
        for name, scenario, overrides in cases:
            rs = runs(name, scenario, overrides, args.repeats)
            wall = np.concatenate([r.blocks[name].wall_times for r in rs])
            solve = np.concatenate([r.blocks[name].scalars["solve_time"] for r in rs])
            med, p95, mx = stats(wall, 1e3)
            smed, _, _ = stats(solve, 1e3)
            print(f"{name:<19} {scenario:<12} calls {wall.size:5d}  median {med:7.3f}  "
                  f"p95 {p95:7.3f}  max {mx:7.3f}  (solver median {smed:6.3f})")
            if label.startswith("overtake") and name in GOALS_MS:
                results[name] = rs
                goal_med, goal_p95 = GOALS_MS[name]
                ok = med <= goal_med and (goal_p95 is None or p95 <= goal_p95)
                verdicts.append(f"{name}: median {med:.3f} ms (goal {goal_med})"
                                + (f", p95 {p95:.3f} ms (goal {goal_p95})" if goal_p95 else "")
                                + (" OK" if ok else " MISSED"))

    print("\n## 12 s overtake: total controller time vs the thesis' Table II")
    for name in OVERTAKERS:
        totals = np.array([r.blocks[name].wall_times.sum() for r in results[name]])
        total = float(np.median(totals))
        ratio = total / TABLE_II[name]
        print(f"{name:<19} total {total * 1e3:8.2f} ms (median of {totals.size})  "
              f"Table II {TABLE_II[name]:6.2f} s  ratio {ratio:.2e} = {100 * ratio:.3f} %  "
              f"({1 / ratio:,.0f}x faster)")
        verdicts.append(f"{name}: 12 s total {100 * ratio:.3f} % of Table II (goal < 1 %)"
                        + (" OK" if ratio < 0.01 else " MISSED"))

    if not args.no_check:
        print("\n## solution quality: replayed calls against the reference solvers")
        print("# QPs: qpOASES on the uncondensed problem; elliptical: ipopt started at the "
              "answer (a KKT point stays put); mixed-integer: bonmin on the full MIQP")
        for name in OVERTAKERS:
            every = 8 if name == "mpc-mixed-integer" else 2
            rel, du, n, margin = quality(results[name][0], every)
            extra = (f"; bonmin's binaries solved exactly: cost margin over ours {margin:+.1e}"
                     f" ({'optimal' if margin >= -1e-9 else 'NOT OPTIMAL'} to 1e-9)"
                     if np.isfinite(margin) else "")
            print(f"{name:<19} {n:3d} calls: max relative cost difference {rel:.1e}, "
                  f"max |delta(k) difference| {du:.1e} rad{extra}")

    if args.alternatives:
        print("\n## general-purpose solvers on the same calls (warm start: the shifted plan)")
        alternatives(results["mpc-elliptical"][0], results["mpc-mixed-integer"][0])

    if args.casadi:
        print("\n## mpc.solver = ipopt / bonmin (CasADi), per-call wall time of step()")
        casadi_latency()

    print("\n## goals")
    for v in verdicts:
        print(v)


if __name__ == "__main__":
    main()
