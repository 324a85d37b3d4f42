"""Claims of Fig. 9: the (N, T) sweep of the lane change (sec. VI-A), under each reading of
the cost (``Evidence.R``). What the paper's own window or settings decide is reported as such
("artefact of the window", "paper inconsistent"), not as a reproduction failure."""

from __future__ import annotations

import math

from testbench.core.vehicle import STUDY_SPEED
from testbench.studies.reproduce.evidence import (DIFFERS, HOLDS, PAPER_INCONSISTENT, STUDY,
                                                  WINDOW_ARTEFACT, Evidence, Missing, Outcome,
                                                  claim_list, fmt, verdict)
from testbench.studies.reproduce.studies import LONG_LANE_CHANGE

CLAIMS, claim = claim_list()


# --- Fig. 9 ------------------------------------------------------------------------------------


EULER = ("Our cause: the prediction model eq. (9)/(10) is forward Euler; over one held sample it "
         "misses the (v^2/l) delta T^2 / 2 that the held steering adds to y ({miss:.2g} m per 0.1 rad "
         "at T = {T:g} s), so at large T the MPC over-steers and corrects back.")


@claim("F9-lane", "Fig. 9, sec. V-B", "The controller objective of the simulations is to make the car "
       "change lane", "every Fig. 9 run reaches the left lane (t95 <= 1.5 s); a run that reaches it "
       f"only after the paper's 1.5 s window (t95 in a {LONG_LANE_CHANGE:g} s run) is an artefact of "
       "the window")
def _f9_lane(ev: Evidence) -> Outcome:
    rows = [(f"(N={N}, T={T:g})", x) for N, T, x in ev.horizons()] + [("PID", ev.pid())]
    if len(rows) < 2:
        raise Missing("no (N, T) pair is run")
    late = [(N, T) for N, T, x in ev.horizons() if x.t95 is None]
    text = ", ".join(f"{name}: {fmt(x.t95)}" for name, x in rows)
    if not late and ev.pid().t95 is not None:
        return Outcome(f"t95 {text}", HOLDS)
    longer = []
    for N, T in late:
        try:
            longer.append((N, T, ev.lane(ev.lane_spec(N, T, 1.0, LONG_LANE_CHANGE))))
        except Missing:
            pass
    names = ", ".join(f"(N={N}, T={T:g})" for N, T in late)
    if ev.pid().t95 is not None and len(longer) == len(late) and all(x.t95 is not None for *_, x in longer):
        beyond = ", ".join(f"(N={N}, T={T:g}) t95 = {fmt(x.t95)} in a {LONG_LANE_CHANGE:g} s run"
                           for N, T, x in longer)
        return Outcome(f"t95 {text}; {beyond}", WINDOW_ARTEFACT,
                       f"{names} reach the lane just after the paper's 1.5 s plot window ({beyond}, "
                       f"oscillating; see F9-large-T): the window, not the controller, ends them early")
    return Outcome(f"t95 {text}", DIFFERS, f"{names} do not reach the lane, even in a "
                   f"{LONG_LANE_CHANGE:g} s run")


@claim("F9-faster", "sec. VI-A", "MPC can be made faster [...] by having a shorter sampling time",
       "t95 non-decreasing in T over the pairs run, and t95 at the smallest T earlier than at the largest",
       structural=True)
def _f9_faster(ev: Evidence) -> Outcome:
    rows = ev.horizons()
    if len(rows) < 2:
        raise Missing("fewer than two (N, T) pairs are run")
    times = [x.t95 if x.t95 is not None else math.inf for _, _, x in rows]
    ok = all(a <= b for a, b in zip(times, times[1:])) and times[0] < times[-1]
    return Outcome("t95 " + ", ".join(f"T={T:g}: {fmt(x.t95)}" for _, T, x in rows),
                   *verdict(ok, "t95 does not grow with T"))


@claim("F9-cost", "sec. VI-A", "at the expense of computational speed",
       "compute time of the 1.5 s run decreasing in T over the pairs run")
def _f9_cost(ev: Evidence) -> Outcome:
    rows = ev.horizons()
    if len(rows) < 2:
        raise Missing("fewer than two (N, T) pairs are run")
    costs = [x.compute for _, _, x in rows]
    ok = all(a > b for a, b in zip(costs, costs[1:]))
    return Outcome("compute " + ", ".join(f"(N={N}, T={T:g}): {1e3 * x.compute:.3g} ms ({x.calls} calls)"
                                          for N, T, x in rows),
                   *verdict(ok, "a shorter T is not always more expensive here: each QP is so small "
                                 "that per-call overhead, not N, sets the cost"))


@claim("F9-large-T", "sec. VI-A", "a large sampling time can make the controller behave oscillatory",
       "excess variation at the largest T >= 2 x that at T = 0.1 s and >= 0.25 m (5 % of a lane)",
       structural=True)
def _f9_large_t(ev: Evidence) -> Outcome:
    rows = ev.horizons()
    ref = ev.lane(ev.lane_spec(10, 0.1, 1.0), "(N, T) = (10, 0.1)")
    N, T, top = rows[-1]
    if T <= 0.1:
        raise Missing("no T above 0.1 s is run")
    measured = ", ".join(f"T={t:g}: {x.excess:.3g} m ({x.reversals} reversals)" for _, t, x in rows)
    ok = top.excess >= 2 * ref.excess and top.excess >= 0.25
    outcome = Outcome("excess variation " + measured, *verdict(ok, "the largest T is not oscillatory"))
    if ok:
        outcome.reason = EULER.format(miss=STUDY.plant_gain * 0.1 * T * T / 2, T=T)
    return outcome


@claim("F9-same-distance", "sec. V-B", "The prediction horizon is set so that the actual distance "
       "that is simulated in every step is the same",
       "N * T (the predicted time; times v the distance) equal for every Fig. 9 pair as printed; "
       "pairs the paper prints against its own sentence make it paper inconsistent")
def _f9_distance(ev: Evidence) -> Outcome:
    pairs = sorted(ev.settings.horizons, key=lambda p: p[1])
    spans = [N * T for N, T in pairs]
    measured = ", ".join(f"{N} x {T:g} = {N * T:g} s" for N, T in pairs)
    odd = [f"({N}, {T:g})" for N, T in pairs if abs(N * T - 1.0) > 1e-9]
    if max(spans) - min(spans) < 1e-9:
        return Outcome(measured, HOLDS)
    return Outcome(measured, PAPER_INCONSISTENT, (
        f"the paper's own pair {', '.join(odd)} predicts {max(spans):g} s ({STUDY_SPEED * max(spans):g} m), "
        f"the others 1 s (30 m), against its own sentence; we ran the pairs as printed"))
