"""Claims of Fig. 8 (the q sweep of the lane change) and the PID against the MPC (sec. VI-A).

Every claim is judged under each reading of the cost (``Evidence.R``); a comparison that is a
tie because q has no effect (R = 0) is "not shown", never "holds"."""

from __future__ import annotations

import math

import numpy as np

from testbench.studies.reproduce import measures as m
from testbench.studies.reproduce.evidence import (DIFFERS, IDENTICAL, SAME_CURVE, STUDY, Evidence,
                                                  Missing, Outcome, claim_list, fmt, tie, verdict)
from testbench.studies.reproduce.studies import lane_change_pid

CLAIMS, claim = claim_list()


Q_INVARIANCE = (
    "With only the hard steering limit (Figs. 8/9) no slack is ever active, so under eq. (12) as "
    "printed (R = 0) the cost of eq. (15) is q * sum (y - y_ref)^2 plus a {r_last:g} weight on the "
    "last input (mpc.r_last): q scales the cost and leaves its minimiser unchanged, and every q "
    "gives the same plan (our curves differ by at most {spread:.2g} m). The paper's curves differ, "
    "so its problem had a term eq. (12) does not state: eq. (11)'s input weight ||u||^2_R (see the "
    "R = 1 reading), an active soft constraint, or a solver that stopped early at small q."
)

NO_IMPACT_FACTOR = 1.5
"""t95 within this factor counts as "no major impact" (the rule of PID-similar-speed)."""


def _q_spread(ev: Evidence) -> float:
    """Largest curve distance between the q values run: 0 when q has no effect."""
    qs = ev.qs()
    if len(qs) < 2:
        raise Missing("fewer than two q values are run")
    base = ev.lane_spec(10, 0.1, qs[0][0])
    return max(ev.curve_distance(base, ev.lane_spec(10, 0.1, q)) for q, _ in qs[1:])


def _q_has_no_effect(ev: Evidence) -> str:
    """The reason of a "not shown" when every q gives the same curve, else ""."""
    spread = _q_spread(ev)
    if spread > IDENTICAL:
        return ""
    return Q_INVARIANCE.format(r_last=STUDY.r_last, spread=spread)


# --- Fig. 8 ------------------------------------------------------------------------------------


@claim("F8-lane", "Fig. 8, sec. V-B", "The controller objective of the simulations is to make the car "
       "change lane, i.e. move from y = 2.5 to y = 7.5.",
       "every Fig. 8 run (each q and PID) reaches the left lane (t95 <= 1.5 s)", structural=True)
def _f8_lane(ev: Evidence) -> Outcome:
    rows = [(f"q = {q:g}", x) for q, x in ev.qs()] + [("PID", ev.pid())]
    text = ", ".join(f"{name}: {fmt(x.t95)}" for name, x in rows)
    late = [name for name, x in rows if x.t95 is None or x.failure]
    return Outcome(f"t95 {text}", *verdict(not late, f"{', '.join(late)} do not reach the lane in 1.5 s"))


@claim("F8-100-10000", "Fig. 8 caption", "The results for Q = 100 and Q = 10000 are almost identical",
       f"curve distance between q = 100 and q = 10000 <= {SAME_CURVE} m, while q changes the response "
       f"(the q curves are not all identical: else not shown)")
def _f8_identical(ev: Evidence) -> Outcome:
    ev.q(100.0), ev.q(10000.0)
    d = ev.curve_distance(ev.lane_spec(10, 0.1, 100.0), ev.lane_spec(10, 0.1, 10000.0))
    measured = f"max |dy| = {d:.2g} m"
    if no_effect := _q_has_no_effect(ev):
        return tie(measured, "identical by construction: " + no_effect)
    return Outcome(measured, *verdict(d <= SAME_CURVE, "the curves differ"))


@claim("F8-q1-behind", "Fig. 8 caption", "while the line for Q = 1 can be seen right behind",
       "q = 1 behind q = 100 (y of q = 100 ahead on average over q = 1's rise [0, t95]) but close "
       "(curve distance <= 0.5 m); identical curves are not shown")
def _f8_behind(ev: Evidence) -> Outcome:
    a, b = ev.q(1.0), ev.q(100.0)
    y1, y100 = ev.run(ev.lane_spec(10, 0.1, 1.0)).y, ev.run(ev.lane_spec(10, 0.1, 100.0)).y
    d = m.curve_distance(y1, y100)
    end = int(round((a.t95 or STUDY.lane_duration) / STUDY.base_step)) + 1
    lag = float(np.mean(y100[:end] - y1[:end]))
    measured = f"q = 100 ahead of q = 1 by {lag:+.2g} m on average; max |dy| = {d:.2g} m"
    if d <= IDENTICAL:
        return tie(measured, "the curves coincide. " + Q_INVARIANCE.format(r_last=STUDY.r_last, spread=d))
    return Outcome(measured, *verdict(lag > 0 and d <= 0.5, "q = 1 is not just behind q = 100"))


@claim("F8-no-impact", "sec. VI-A", "the value of the elements in the diagonal matrix Q does not have "
       "a major impact on the performance on the controller",
       f"while q changes the response (else not shown): every q reaches the lane, t95 of all q within a "
       f"factor of {NO_IMPACT_FACTOR} (the rule of PID-similar-speed), overshoot spread <= 0.1 m "
       f"(2 % of the change)")
def _f8_no_impact(ev: Evidence) -> Outcome:
    qs = ev.qs()
    if len(qs) < 2:
        raise Missing("fewer than two q values are run")
    times = [x.t95 for _, x in qs]
    if any(t is None for t in times):
        return Outcome("some q never reach the lane", DIFFERS, "a q value misses the lane in 1.5 s")
    ratio = max(times) / min(times)
    do = max(x.overshoot for _, x in qs) - min(x.overshoot for _, x in qs)
    measured = (f"t95 ratio {ratio:.3g}, overshoot spread {do:.2g} m over q = "
                f"{', '.join(f'{q:g}' for q, _ in qs)}")
    if no_effect := _q_has_no_effect(ev):
        return tie(measured, "no impact by construction: " + no_effect)
    return Outcome(measured, *verdict(ratio <= NO_IMPACT_FACTOR and do <= 0.1,
                                      "q changes the response noticeably"))


@claim("F8-small-slower", "sec. VI-A", "Smaller values makes the lane change slower",
       "t95 of the smallest q later than at q = 1, and t95 non-increasing in q; equal times are not shown")
def _f8_small_slower(ev: Evidence) -> Outcome:
    qs = ev.qs()
    if len(qs) < 2 or qs[0][0] >= 1.0:
        raise Missing("no q below 1 is run")
    times = [x.t95 if x.t95 is not None else math.inf for _, x in qs]
    one = ev.q(1.0).t95
    measured = "t95 " + ", ".join(f"q={q:g}: {fmt(x.t95)}" for q, x in qs)
    if no_effect := _q_has_no_effect(ev):
        return tie(measured, no_effect)
    slower = one is not None and times[0] > one
    monotone = all(a >= b for a, b in zip(times, times[1:]))
    return Outcome(measured, *verdict(slower and monotone, "a smaller q is not slower"))


@claim("F8-large-oscillatory", "sec. VI-A", "very high values makes it behave quite oscillatory",
       "excess variation of the largest q exceeds that of q = 1 by more than 0.05 m; equal is not shown")
def _f8_large_osc(ev: Evidence) -> Outcome:
    qs = ev.qs()
    top_q, top = qs[-1] if qs else (None, None)
    if top_q is None or top_q <= 1.0:
        raise Missing("no q above 1 is run")
    one = ev.q(1.0)
    measured = f"excess variation q={top_q:g}: {top.excess:.3g} m, q=1: {one.excess:.3g} m"
    if no_effect := _q_has_no_effect(ev):
        return tie(measured, no_effect)
    return Outcome(measured, *verdict(top.excess > one.excess + 0.05, "the largest q is not oscillatory"))


@claim("F8-q1-optimal", "sec. VI-A", "With value 1 the controller seems to be optimal",
       "q = 1 has the smallest integral of |y - 7.5| over 0-1.5 s among the q values (1e-6 m s "
       "tolerance); all equal is not shown")
def _f8_q1_optimal(ev: Evidence) -> Outcome:
    qs = ev.qs()
    if len(qs) < 2:
        raise Missing("fewer than two q values are run")
    iae = {}
    for q, _ in qs:
        run = ev.run(ev.lane_spec(10, 0.1, q))
        iae[q] = float(np.sum(np.abs(run.y - STUDY.left_lane)[:-1] * np.diff(run.times)))
    best = min(iae.values())
    measured = "IAE " + ", ".join(f"q={q:g}: {v:.4g} m s" for q, v in iae.items())
    if max(iae.values()) - best <= 1e-6:
        return tie(measured + " (all equal)", "every q gives the same response (see F8-q1-behind)")
    return Outcome(measured, *verdict(iae[1.0] <= best + 1e-6, "another q tracks better"))


# --- PID against MPC (Figs. 8 and 9) -------------------------------------------------------------


@claim("PID-similar-speed", "sec. VI-A", "the two control methods are very similar in speed",
       "t95 of PID and of MPC (q = 1, N = 10, T = 0.1) within a factor of 1.5")
def _pid_similar(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    if p.t95 is None or q.t95 is None:
        return Outcome(f"t95 PID {fmt(p.t95)}, MPC {fmt(q.t95)}", DIFFERS, "one of them misses the lane")
    ratio = max(p.t95, q.t95) / min(p.t95, q.t95)
    return Outcome(f"t95 PID {fmt(p.t95)}, MPC {fmt(q.t95)} (ratio {ratio:.2f})",
                   *verdict(ratio <= 1.5, "their lane times differ by more than half"))


@claim("PID-faster-start", "sec. VI-A", "PID control is slightly faster in the beginning",
       "the PID's y is ahead of the MPC's (q = 1) on average over the MPC's rise [0, t95(MPC)], "
       "and t95(PID) < t95(MPC)", structural=True)
def _pid_faster(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    yp, yq = ev.run(lane_change_pid()).y, ev.run(ev.lane_spec(10, 0.1, 1.0)).y
    end = int(round((q.t95 or STUDY.lane_duration) / STUDY.base_step)) + 1
    lead = float(np.mean(yp[:end] - yq[:end]))
    measured = (f"t50 PID {fmt(p.t50)} vs MPC {fmt(q.t50)}; t95 {fmt(p.t95)} vs {fmt(q.t95)}; "
                f"mean lead {lead:+.2f} m")
    ok = lead > 0 and p.t95 is not None and q.t95 is not None and p.t95 < q.t95
    return Outcome(measured, *verdict(ok, "the PID is not ahead of the MPC"))


@claim("PID-overshoot", "sec. VI-A", "but has a bit more overshoot",
       "overshoot of PID > overshoot of MPC (q = 1, N = 10, T = 0.1)", structural=True)
def _pid_overshoot(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    return Outcome(f"overshoot PID {p.overshoot:.3f} m, MPC {q.overshoot:.3f} m",
                   *verdict(p.overshoot > q.overshoot, "the MPC overshoots more"))


@claim("PID-acceptable", "sec. VI-A", "the overshoot is within acceptable limits",
       "the PID's y stays below 8.5 m, the road-edge bound of eq. (14c)")
def _pid_acceptable(ev: Evidence) -> Outcome:
    p = ev.pid()
    return Outcome(f"y max {p.y_max:.2f} m", *verdict(p.y_max <= 8.5, "the PID leaves the eq. (14c) band"))


@claim("lane-in-1s", "sec. VI-A", "driving at 30 m/s the car changes lane in both cases in around "
       "one second",
       "settling time (y stays within 0.1 m, 2 % of the change, of 7.5 m) of PID and MPC (q = 1) "
       "between 0.5 and 1.5 s")
def _one_second(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    measured = (f"settled PID {fmt(p.settle)}, MPC {fmt(q.settle)} (t95 {fmt(p.t95)}, {fmt(q.t95)})")
    ok = all(x.settle is not None and 0.5 <= x.settle <= 1.5 for x in (p, q))
    return Outcome(measured, *verdict(ok, "outside 0.5-1.5 s"))


@claim("PID-cheap", "sec. VI-A", "PID doesn't at all need the same amount of computational power as "
       "MPC does", "compute time of the MPC lane change (q = 1) > 10 x that of the PID")
def _pid_cheap(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    ratio = q.compute / max(p.compute, 1e-12)
    return Outcome(f"PID {1e3 * p.compute:.3g} ms, MPC {1e3 * q.compute:.3g} ms (x{ratio:.0f}) for 1.5 s",
                   *verdict(ratio > 10, "the MPC is about as cheap as the PID"))
