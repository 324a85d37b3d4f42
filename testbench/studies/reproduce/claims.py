"""The paper's claims about its results, each with the measure that tests it and a verdict.

A claim is a function of the runs (``Evidence``) that returns what we measured and whether
the paper's statement holds. Thresholds are part of each claim's stated measure. A claim whose
runs are not in this reproduction (the reduced form runs fewer points) is "not checked".
Claims marked ``structural`` are orderings and facts the reduced form must confirm in CI.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from testbench.studies.reproduce import measures as m
from testbench.studies.reproduce.studies import (FORMULATION_LABELS, FORMULATIONS, PAPER_TABLE_II,
                                         RATE_LIMIT_HALVED, THETA_LIMIT_HALVED, ReproduceSettings,
                                         TimingRow, fig10, lane_change_mpc, lane_change_pid,
                                         overtake)
from testbench.studies.reproduce.sweep import RunData, RunSpec

HOLDS, DIFFERS, NOT_CHECKED = "holds", "differs", "not checked"
VERDICTS = (HOLDS, DIFFERS, NOT_CHECKED)

LEFT_LANE, RIGHT_LANE, LANE_WIDTH = 7.5, 2.5, 5.0
GAMMA2 = 7.0
"""lead_y + y_s = 2.5 + 4.5 m: the keep-out's upper edge beside the lead car."""
X_S = 58.3
"""Greibe's safety distance at 30 m/s, f = 0.8 (km/h reading, DESIGN.md)."""
SAME_CURVE = 0.05
"""m: two curves closer than this everywhere (1 % of the 5 m lane change) count as identical."""


class Missing(Exception):
    """A run the claim needs is not part of this reproduction."""


@dataclass
class Metrics:
    """The measures of one run (see ``measures.DEFINITIONS``)."""

    key: str
    t50: float | None
    t95: float | None
    settle: float | None
    """Lane change: time after which y stays within 2 % of the change (0.1 m) of the lane."""
    overshoot: float
    excess: float
    reversals: int
    y_max: float
    y_end: float
    compute: float
    calls: int
    clearance: float | None
    collision: bool
    fallbacks: int
    failure: str | None
    theta_max: float = math.nan
    """Largest |theta| (rad)."""
    pass_time: float | None = None
    """Overtake: first time y >= gamma2 - 0.25 m (beside the lead car, clear of it)."""


def lane_change_metrics(run: RunData, target: float = LEFT_LANE) -> Metrics:
    t, y = run.times, run.y
    outside = np.flatnonzero(np.abs(y - target) > 0.02 * abs(target - y[0]))
    if not len(outside):
        settle = 0.0
    elif outside[-1] == len(y) - 1:
        settle = None
    else:
        settle = float(t[outside[-1] + 1])
    s = run.summary
    return Metrics(run.spec.key, m.half_time(t, y, target), m.lane_time(t, y, target, LANE_WIDTH),
                   settle, m.overshoot(y, target), m.excess_variation(y), m.reversals(y),
                   float(y.max()), float(y[-1]), run.compute_time, len(run.wall_times),
                   s.get("min_clearance"), bool(s.get("collision")), int(s.get("fallbacks", 0)),
                   run.failure, float(np.max(np.abs(run.signals["theta"]))))


def overtake_metrics(run: RunData) -> Metrics:
    t, y = run.times, run.y
    s = run.summary
    return Metrics(run.spec.key, m.half_time(t, y, LEFT_LANE), m.lane_time(t, y, LEFT_LANE, LANE_WIDTH),
                   None, m.overshoot(y, LEFT_LANE), m.excess_variation(y, [GAMMA2]), m.reversals(y),
                   float(y.max()), float(y[-1]), run.compute_time, len(run.wall_times),
                   s.get("min_clearance"), bool(s.get("collision")), int(s.get("fallbacks", 0)),
                   run.failure, float(np.max(np.abs(run.signals["theta"]))),
                   m.first_time(t, y >= GAMMA2 - 0.05 * LANE_WIDTH))


class Evidence:
    """The runs of a reproduction and their measures, looked up by what a claim needs."""

    def __init__(self, runs: dict[str, RunData], settings: ReproduceSettings,
                 timing: list[TimingRow] | None = None) -> None:
        self.runs = runs
        self.settings = settings
        self.timing = {row.controller: row for row in timing or []}
        self._cache: dict[str, Metrics] = {}

    def run(self, spec: RunSpec, why: str = "") -> RunData:
        run = self.runs.get(spec.key)
        if run is None:
            form = "the reduced form" if self.settings.reduced else "this reproduction"
            raise Missing(f"{why or spec.key} is not run in {form}")
        return run

    def lane(self, spec: RunSpec, why: str = "") -> Metrics:
        if spec.key not in self._cache:
            self._cache[spec.key] = lane_change_metrics(self.run(spec, why))
        return self._cache[spec.key]

    def over(self, spec: RunSpec, why: str = "") -> Metrics:
        if spec.key not in self._cache:
            self._cache[spec.key] = overtake_metrics(self.run(spec, why))
        return self._cache[spec.key]

    def q(self, q: float) -> Metrics:
        return self.lane(lane_change_mpc(10, 0.1, q), f"q = {q:g}")

    def qs(self) -> list[tuple[float, Metrics]]:
        """Fig. 8's q values that were run, ascending."""
        found = []
        for q in sorted(self.settings.q_values):
            try:
                found.append((q, self.q(q)))
            except Missing:
                pass
        return found

    def horizons(self) -> list[tuple[int, float, Metrics]]:
        """Fig. 9's (N, T) pairs that were run, by ascending T."""
        out = []
        for N, T in sorted(self.settings.horizons, key=lambda p: p[1]):
            try:
                out.append((N, T, self.lane(lane_change_mpc(N, T, 1.0))))
            except Missing:
                pass
        return out

    def pid(self) -> Metrics:
        return self.lane(lane_change_pid(), "the PID lane change")

    def mpc(self) -> Metrics:
        return self.q(1.0)

    def formulation(self, controller: str) -> Metrics:
        return self.over(overtake(controller, self.settings.overtake_duration),
                         FORMULATION_LABELS[controller])

    def curve_distance(self, a: RunSpec, b: RunSpec) -> float:
        return m.curve_distance(self.run(a).y, self.run(b).y)

    def timing_row(self, controller: str) -> TimingRow:
        row = self.timing.get(controller)
        if row is None:
            raise Missing(f"Table II timing of {FORMULATION_LABELS[controller]} is not run")
        return row


@dataclass
class Outcome:
    measured: str
    verdict: str
    reason: str = ""


@dataclass
class Claim:
    """One statement of the paper and how we test it."""

    id: str
    where: str
    """Figure or section of the paper."""
    quote: str
    measure: str
    check: Callable[[Evidence], Outcome]
    structural: bool = False
    """Asserted by the reduced form in CI."""


@dataclass
class ClaimResult:
    claim: Claim
    outcome: Outcome

    @property
    def verdict(self) -> str:
        return self.outcome.verdict


CLAIMS: list[Claim] = []


def claim(id: str, where: str, quote: str, measure: str, structural: bool = False) -> Callable:
    def register(check: Callable[[Evidence], Outcome]) -> Callable[[Evidence], Outcome]:
        CLAIMS.append(Claim(id, where, quote, measure, check, structural))
        return check

    return register


def evaluate(evidence: Evidence, claims: list[Claim] | None = None) -> list[ClaimResult]:
    """Every claim's outcome; a missing run makes it "not checked", never an error."""
    results = []
    for c in claims if claims is not None else CLAIMS:
        try:
            outcome = c.check(evidence)
        except Missing as missing:
            outcome = Outcome("-", NOT_CHECKED, str(missing))
        results.append(ClaimResult(c, outcome))
    return results


def _t(value: float | None) -> str:
    return m.fmt_time(value)


def _verdict(ok: bool, reason: str) -> tuple[str, str]:
    return (HOLDS, "") if ok else (DIFFERS, reason)


Q_INVARIANCE = (
    "With only the hard steering limit (Figs. 8/9) no slack is ever active, so the cost of "
    "eq. (15) is q * sum (y - y_ref)^2 plus a 1e-6 weight on the last input: q scales the "
    "cost and leaves its minimiser unchanged, and every q gives the same plan (our curves differ "
    "by at most {spread:.2g} m). The paper's curves differ, so its problem had a term it does "
    "not state (an input weight R, an active soft constraint whose weight W does not scale "
    "with q), or its solver stopped on absolute tolerances that a small-q cost reaches early."
)


def _q_spread(ev: Evidence) -> float:
    qs = ev.qs()
    if len(qs) < 2:
        raise Missing("fewer than two q values are run")
    base = lane_change_mpc(10, 0.1, qs[0][0])
    return max(ev.curve_distance(base, lane_change_mpc(10, 0.1, q)) for q, _ in qs[1:])


# --- Fig. 8 ------------------------------------------------------------------------------------


@claim("F8-lane", "Fig. 8, sec. V-B", "The controller objective of the simulations is to make the car "
       "change lane, i.e. move from y = 2.5 to y = 7.5.",
       "every Fig. 8 run (each q and PID) reaches the left lane (t95 <= 1.5 s)", structural=True)
def _f8_lane(ev: Evidence) -> Outcome:
    rows = [(f"q = {q:g}", x) for q, x in ev.qs()] + [("PID", ev.pid())]
    text = ", ".join(f"{name}: {_t(x.t95)}" for name, x in rows)
    late = [name for name, x in rows if x.t95 is None or x.failure]
    return Outcome(f"t95 {text}", *_verdict(not late, f"{', '.join(late)} do not reach the lane in 1.5 s"))


@claim("F8-100-10000", "Fig. 8 caption", "The results for Q = 100 and Q = 10000 are almost identical",
       f"curve distance between q = 100 and q = 10000 <= {SAME_CURVE} m")
def _f8_identical(ev: Evidence) -> Outcome:
    ev.q(100.0), ev.q(10000.0)
    d = ev.curve_distance(lane_change_mpc(10, 0.1, 100.0), lane_change_mpc(10, 0.1, 10000.0))
    return Outcome(f"max |dy| = {d:.2g} m", *_verdict(d <= SAME_CURVE, "the curves differ"))


@claim("F8-q1-behind", "Fig. 8 caption", "while the line for Q = 1 can be seen right behind",
       "q = 1 is slower than q = 100 (t95 later) but close (curve distance <= 0.5 m)")
def _f8_behind(ev: Evidence) -> Outcome:
    a, b = ev.q(1.0), ev.q(100.0)
    d = ev.curve_distance(lane_change_mpc(10, 0.1, 1.0), lane_change_mpc(10, 0.1, 100.0))
    behind = a.t95 is not None and b.t95 is not None and a.t95 > b.t95
    measured = f"t95 q=1 {_t(a.t95)}, q=100 {_t(b.t95)}; max |dy| = {d:.2g} m"
    if behind and d <= 0.5:
        return Outcome(measured, HOLDS)
    why = ("q = 1 is not behind: the curves coincide. " + Q_INVARIANCE.format(spread=_q_spread(ev))
           if d <= SAME_CURVE else "q = 1 is not just behind q = 100")
    return Outcome(measured, DIFFERS, why)


@claim("F8-no-impact", "sec. VI-A", "the value of the elements in the diagonal matrix Q does not have "
       "a major impact on the performance on the controller",
       "over the q values run: spread (max - min) of t95 <= 0.1 s and of overshoot <= 0.05 m")
def _f8_no_impact(ev: Evidence) -> Outcome:
    qs = ev.qs()
    if len(qs) < 2:
        raise Missing("fewer than two q values are run")
    times = [x.t95 for _, x in qs]
    if any(t is None for t in times):
        return Outcome("some q never reach the lane", DIFFERS, "a q value misses the lane in 1.5 s")
    dt = max(times) - min(times)
    do = max(x.overshoot for _, x in qs) - min(x.overshoot for _, x in qs)
    return Outcome(f"t95 spread {dt:.2g} s, overshoot spread {do:.2g} m over q = "
                   f"{', '.join(f'{q:g}' for q, _ in qs)}",
                   *_verdict(dt <= 0.1 and do <= 0.05, "q changes the response noticeably"))


@claim("F8-small-slower", "sec. VI-A", "Smaller values makes the lane change slower",
       "t95 of the smallest q later than at q = 1, and t95 non-increasing in q")
def _f8_small_slower(ev: Evidence) -> Outcome:
    qs = ev.qs()
    if len(qs) < 2 or qs[0][0] >= 1.0:
        raise Missing("no q below 1 is run")
    times = [x.t95 if x.t95 is not None else math.inf for _, x in qs]
    slower = times[0] > ev.q(1.0).t95 if ev.q(1.0).t95 is not None else False
    monotone = all(a >= b for a, b in zip(times, times[1:]))
    measured = "t95 " + ", ".join(f"q={q:g}: {_t(x.t95)}" for q, x in qs)
    return Outcome(measured, *_verdict(slower and monotone, Q_INVARIANCE.format(spread=_q_spread(ev))))


@claim("F8-large-oscillatory", "sec. VI-A", "very high values makes it behave quite oscillatory",
       "excess variation of the largest q exceeds that of q = 1 by more than 0.05 m")
def _f8_large_osc(ev: Evidence) -> Outcome:
    qs = ev.qs()
    top_q, top = qs[-1] if qs else (None, None)
    if top_q is None or top_q <= 1.0:
        raise Missing("no q above 1 is run")
    one = ev.q(1.0)
    measured = f"excess variation q={top_q:g}: {top.excess:.3g} m, q=1: {one.excess:.3g} m"
    return Outcome(measured, *_verdict(top.excess > one.excess + 0.05,
                                       Q_INVARIANCE.format(spread=_q_spread(ev))))


@claim("F8-q1-optimal", "sec. VI-A", "With value 1 the controller seems to be optimal",
       "q = 1 has the smallest integral of |y - 7.5| over 0-1.5 s among the q values (ties hold)")
def _f8_q1_optimal(ev: Evidence) -> Outcome:
    qs = ev.qs()
    if len(qs) < 2:
        raise Missing("fewer than two q values are run")
    iae = {}
    for q, _ in qs:
        run = ev.run(lane_change_mpc(10, 0.1, q))
        iae[q] = float(np.sum(np.abs(run.y - LEFT_LANE)[:-1] * np.diff(run.times)))
    best = min(iae.values())
    tie = max(iae.values()) - best <= 1e-6
    measured = "IAE " + ", ".join(f"q={q:g}: {v:.4g} m s" for q, v in iae.items())
    if tie:
        return Outcome(measured + " (all equal)", HOLDS,
                       "trivially: every q gives the same response (see F8-q1-behind)")
    return Outcome(measured, *_verdict(iae[1.0] <= best + 1e-9, "another q tracks better"))


# --- PID against MPC (Figs. 8 and 9) -------------------------------------------------------------


@claim("PID-similar-speed", "sec. VI-A", "the two control methods are very similar in speed",
       "t95 of PID and of MPC (q = 1, N = 10, T = 0.1) within a factor of 1.5")
def _pid_similar(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    if p.t95 is None or q.t95 is None:
        return Outcome(f"t95 PID {_t(p.t95)}, MPC {_t(q.t95)}", DIFFERS, "one of them misses the lane")
    ratio = max(p.t95, q.t95) / min(p.t95, q.t95)
    return Outcome(f"t95 PID {_t(p.t95)}, MPC {_t(q.t95)} (ratio {ratio:.2f})",
                   *_verdict(ratio <= 1.5, "their lane times differ by more than half"))


@claim("PID-faster-start", "sec. VI-A", "PID control is slightly faster in the beginning",
       "the PID's y is ahead of the MPC's (q = 1) on average over the MPC's rise [0, t95(MPC)], "
       "and t95(PID) < t95(MPC)", structural=True)
def _pid_faster(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    yp, yq = ev.run(lane_change_pid()).y, ev.run(lane_change_mpc(10, 0.1, 1.0)).y
    end = int(round((q.t95 or 1.5) / 0.01)) + 1
    lead = float(np.mean(yp[:end] - yq[:end]))
    measured = (f"t50 PID {_t(p.t50)} vs MPC {_t(q.t50)}; t95 {_t(p.t95)} vs {_t(q.t95)}; "
                f"mean lead {lead:+.2f} m")
    ok = lead > 0 and p.t95 is not None and q.t95 is not None and p.t95 < q.t95
    return Outcome(measured, *_verdict(ok, "the PID is not ahead of the MPC"))


@claim("PID-overshoot", "sec. VI-A", "but has a bit more overshoot",
       "overshoot of PID > overshoot of MPC (q = 1, N = 10, T = 0.1)", structural=True)
def _pid_overshoot(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    return Outcome(f"overshoot PID {p.overshoot:.3f} m, MPC {q.overshoot:.3f} m",
                   *_verdict(p.overshoot > q.overshoot, "the MPC overshoots more"))


@claim("PID-acceptable", "sec. VI-A", "the overshoot is within acceptable limits",
       "the PID's y stays below 8.5 m, the road-edge bound of eq. (14c)")
def _pid_acceptable(ev: Evidence) -> Outcome:
    p = ev.pid()
    return Outcome(f"y max {p.y_max:.2f} m", *_verdict(p.y_max <= 8.5, "the PID leaves the eq. (14c) band"))


@claim("lane-in-1s", "sec. VI-A", "driving at 30 m/s the car changes lane in both cases in around "
       "one second",
       "settling time (y stays within 0.1 m, 2 % of the change, of 7.5 m) of PID and MPC (q = 1) "
       "between 0.5 and 1.5 s")
def _one_second(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    measured = (f"settled PID {_t(p.settle)}, MPC {_t(q.settle)} (t95 {_t(p.t95)}, {_t(q.t95)})")
    ok = all(x.settle is not None and 0.5 <= x.settle <= 1.5 for x in (p, q))
    return Outcome(measured, *_verdict(ok, "outside 0.5-1.5 s"))


@claim("PID-cheap", "sec. VI-A", "PID doesn't at all need the same amount of computational power as "
       "MPC does", "compute time of the MPC lane change (q = 1) > 10 x that of the PID")
def _pid_cheap(ev: Evidence) -> Outcome:
    p, q = ev.pid(), ev.mpc()
    ratio = q.compute / max(p.compute, 1e-12)
    return Outcome(f"PID {1e3 * p.compute:.3g} ms, MPC {1e3 * q.compute:.3g} ms (x{ratio:.0f}) for 1.5 s",
                   *_verdict(ratio > 10, "the MPC is about as cheap as the PID"))


# --- Fig. 9 ------------------------------------------------------------------------------------


EULER = ("Our cause: the prediction model eq. (9)/(10) is forward Euler; over one held sample it "
         "misses the (v^2/l) delta T^2 / 2 that the held steering adds to y ({miss:.2g} m per 0.1 rad "
         "at T = {T:g} s), so at large T the MPC over-steers and corrects back.")


@claim("F9-lane", "Fig. 9, sec. V-B", "The controller objective of the simulations is to make the car "
       "change lane", "every Fig. 9 run reaches the left lane (t95 <= 1.5 s)")
def _f9_lane(ev: Evidence) -> Outcome:
    rows = [(f"(N={N}, T={T:g})", x) for N, T, x in ev.horizons()] + [("PID", ev.pid())]
    if len(rows) < 2:
        raise Missing("no (N, T) pair is run")
    late = [name for name, x in rows if x.t95 is None]
    text = ", ".join(f"{name}: {_t(x.t95)}" for name, x in rows)
    largest = max(ev.horizons(), key=lambda r: r[1])
    return Outcome(f"t95 {text}", *_verdict(
        not late, f"{', '.join(late)} not in the lane by 1.5 s (y = {largest[2].y_end:.2f} m at the end, "
        f"oscillating; see F9-large-T)"))


@claim("F9-faster", "sec. VI-A", "MPC can be made faster [...] by having a shorter sampling time",
       "t95 non-decreasing in T over the pairs run, and t95 at the smallest T earlier than at the largest",
       structural=True)
def _f9_faster(ev: Evidence) -> Outcome:
    rows = ev.horizons()
    if len(rows) < 2:
        raise Missing("fewer than two (N, T) pairs are run")
    times = [x.t95 if x.t95 is not None else math.inf for _, _, x in rows]
    ok = all(a <= b for a, b in zip(times, times[1:])) and times[0] < times[-1]
    return Outcome("t95 " + ", ".join(f"T={T:g}: {_t(x.t95)}" for _, T, x in rows),
                   *_verdict(ok, "t95 does not grow with T"))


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
                   *_verdict(ok, "a shorter T is not always more expensive here: each QP is so small "
                                 "that per-call overhead, not N, sets the cost"))


@claim("F9-large-T", "sec. VI-A", "a large sampling time can make the controller behave oscillatory",
       "excess variation at the largest T >= 2 x that at T = 0.1 s and >= 0.25 m (5 % of a lane)",
       structural=True)
def _f9_large_t(ev: Evidence) -> Outcome:
    rows = ev.horizons()
    ref = ev.lane(lane_change_mpc(10, 0.1, 1.0), "(N, T) = (10, 0.1)")
    N, T, top = rows[-1]
    if T <= 0.1:
        raise Missing("no T above 0.1 s is run")
    measured = ", ".join(f"T={t:g}: {x.excess:.3g} m ({x.reversals} reversals)" for _, t, x in rows)
    ok = top.excess >= 2 * ref.excess and top.excess >= 0.25
    outcome = Outcome("excess variation " + measured, *_verdict(ok, "the largest T is not oscillatory"))
    if ok:
        outcome.reason = EULER.format(miss=30.0 ** 2 / 4.7 * 0.1 * T * T / 2, T=T)
    return outcome


@claim("F9-same-distance", "sec. V-B", "The prediction horizon is set so that the actual distance "
       "that is simulated in every step is the same",
       "N * T (the predicted time; times v the distance) equal for every Fig. 9 pair as printed")
def _f9_distance(ev: Evidence) -> Outcome:
    pairs = sorted(ev.settings.horizons, key=lambda p: p[1])
    spans = [N * T for N, T in pairs]
    measured = ", ".join(f"{N} x {T:g} = {N * T:g} s" for N, T in pairs)
    odd = [f"({N}, {T:g})" for N, T in pairs if abs(N * T - 1.0) > 1e-9]
    return Outcome(measured, *_verdict(
        max(spans) - min(spans) < 1e-9,
        f"the paper's own pair {', '.join(odd)} predicts {max(spans):g} s ({30 * max(spans):g} m), "
        f"the others 1 s (30 m); we ran the pairs as printed"))


# --- Fig. 10 -----------------------------------------------------------------------------------


@claim("F10-all-work", "sec. VI-B", "it can be argued that all methods are applicable; they all "
       "perform reasonably well",
       "each formulation: no collision, no failed solve, gets beside the lead car clear of it "
       "(y >= gamma2 - 0.25 m = 6.75 m) and is back within 0.5 m of the right lane at the end",
       structural=True)
def _f10_all(ev: Evidence) -> Outcome:
    rows = [(FORMULATION_LABELS[c], ev.formulation(c)) for c in FORMULATIONS]
    bad = []
    parts = []
    for name, x in rows:
        back = abs(x.y_end - RIGHT_LANE) <= 0.5
        if x.collision or x.fallbacks or x.failure or x.pass_time is None or not back:
            bad.append(name)
        parts.append(f"{name}: clearance {x.clearance:.2f} m, beside at {_t(x.pass_time)}, "
                     f"end y {x.y_end:.2f} m")
    return Outcome("; ".join(parts), *_verdict(not bad, f"{', '.join(bad)} fail"))


@claim("F10-mi-straight", "sec. VI-B", "When comparing the mixed integer constraint and the straight "
       "edge dynamic constraint it is clear that they are nearly identical",
       f"curve distance mixed integer vs straight edge <= {SAME_CURVE} m", structural=True)
def _f10_mi(ev: Evidence) -> Outcome:
    d = ev.curve_distance(overtake("mpc-mixed-integer", ev.settings.overtake_duration),
                          overtake("mpc-straight", ev.settings.overtake_duration))
    outcome = Outcome(f"max |dy| = {d:.2g} m", *_verdict(d <= SAME_CURVE, "the curves differ"))
    if d <= 1e-9:
        outcome.reason = ("identical, not only nearly: at constant speed x(k) does not depend on "
                          "the inputs, so the binaries of eqs. (18)-(20) are fixed by the known x(k) "
                          "and the MIQP is the straight-edge QP")
    return outcome


@claim("F10-some-oscillation", "sec. VI-B", "They exhibit some oscillation when approaching a "
       "constant value", "excess variation of mixed integer and straight edge > 0.25 m, with >= 2 "
       "reversals")
def _f10_some(ev: Evidence) -> Outcome:
    a, b = ev.formulation("mpc-mixed-integer"), ev.formulation("mpc-straight")
    ok = all(x.excess > 0.25 and x.reversals >= 2 for x in (a, b))
    return Outcome(f"mixed integer {a.excess:.3g} m ({a.reversals} reversals), straight "
                   f"{b.excess:.3g} m ({b.reversals})", *_verdict(ok, "they approach monotonically"))


@claim("F10-sloped-less", "sec. VI-B", "by adding the sloped edge to the dynamic constraint that "
       "oscillatory behaviour is decreased",
       "excess variation of sloped edge < that of straight edge - 0.05 m")
def _f10_sloped(ev: Evidence) -> Outcome:
    s, t = ev.formulation("mpc-sloped"), ev.formulation("mpc-straight")
    d = ev.curve_distance(overtake("mpc-sloped", ev.settings.overtake_duration),
                          overtake("mpc-straight", ev.settings.overtake_duration))
    return Outcome(f"sloped {s.excess:.3g} m vs straight {t.excess:.3g} m (curves differ by up to "
                   f"{d:.2g} m)", *_verdict(
                       s.excess < t.excess - 0.05,
                       f"the gap of 50 m is already inside x_s = {X_S} m at t = 0, so eq. (23)'s "
                       f"min(gamma2, gamma2 + S (x_s - |x - xL|)) is gamma2 for the whole approach and "
                       f"the slope acts only on the exit, after the car passed; the oscillation, while "
                       f"y settles onto gamma2 = {GAMMA2} m, is the same for both edges. The paper's "
                       f"difference needs a keep-out whose entry is sloped too (e.g. a larger gap)"))


@claim("F10-elliptical-least", "sec. VI-B", "Of the four constraint formulations the one that exhibits "
       "least oscillatory behaviour is the elliptical constraint formulation",
       "excess variation of elliptical < that of each other formulation", structural=True)
def _f10_ell(ev: Evidence) -> Outcome:
    rows = {c: ev.formulation(c) for c in FORMULATIONS}
    e = rows["mpc-elliptical"]
    ok = all(e.excess < x.excess for c, x in rows.items() if c != "mpc-elliptical")
    return Outcome(", ".join(f"{FORMULATION_LABELS[c]} {x.excess:.3g} m ({x.reversals} rev.)"
                             for c, x in rows.items()),
                   *_verdict(ok, "another formulation oscillates less"))


def _discussion(ev: Evidence, tag: str, extra: str) -> Metrics:
    if not ev.settings.discussion:
        raise Missing("the limit experiments of sec. VI-B are not run in the reduced form")
    spec = next(c.spec for c in fig10(ev.settings).extra if c.spec.key.endswith(tag))
    return ev.over(spec, extra)


@claim("F10-rate-limit", "sec. VI-B", "If the controller exhibited oscillatory behaviour that effect "
       "could be diminished by decreasing the limits on the speed of which the wheel turned, eq. (25c)",
       f"sloped edge with the rate limit halved ({RATE_LIMIT_HALVED} rad/s): excess variation lower "
       f"than with 0.05 rad/s")
def _f10_rate(ev: Evidence) -> Outcome:
    base, slow = ev.formulation("mpc-sloped"), _discussion(ev, f"rate{RATE_LIMIT_HALVED:g}", "rate limit")
    return Outcome(f"{slow.excess:.3g} m ({slow.reversals} rev.) vs {base.excess:.3g} m "
                   f"({base.reversals} rev.); y max {slow.y_max:.2f} vs {base.y_max:.2f} m",
                   *_verdict(slow.excess < base.excess,
                             f"half the rate limit also makes the wheel come back later: the first "
                             f"overshoot grows from {base.y_max:.2f} to {slow.y_max:.2f} m, which "
                             f"outweighs the calmer hold afterwards ({slow.reversals} reversals "
                             f"instead of {base.reversals})"))


@claim("F10-theta-limit", "sec. VI-B", "If the simulation showed that the controller resulted in a "
       "response with a significant overshoot that effect could be decreased by decreasing the "
       "limits on theta", "sloped edge with the heading limit halved (pi/8): y max above gamma2 lower "
       "than with pi/4")
def _f10_theta(ev: Evidence) -> Outcome:
    base, tight = ev.formulation("mpc-sloped"), _discussion(ev, "theta-pi8", "heading limit")
    return Outcome(f"y max {tight.y_max:.3g} m vs {base.y_max:.3g} m; |theta| max "
                   f"{base.theta_max:.3f} rad", *_verdict(
                       tight.y_max < base.y_max - 1e-6,
                       f"with the 0.05 rad/s rate limit the heading peaks at {base.theta_max:.3f} rad, "
                       f"below even the halved limit ({THETA_LIMIT_HALVED:.3f} rad), so the limit "
                       f"never binds; it can only matter with a faster wheel"))


@claim("F10-limits-slower", "sec. VI-B", "both of these changes contribute to making the resulting "
       "overtaking slower", "time to get beside the lead car (y >= 6.75 m) later with each halved limit")
def _f10_slower(ev: Evidence) -> Outcome:
    base = ev.formulation("mpc-sloped")
    rate = _discussion(ev, f"rate{RATE_LIMIT_HALVED:g}", "rate limit")
    theta = _discussion(ev, "theta-pi8", "heading limit")
    later = [x.pass_time is None or (base.pass_time is not None and x.pass_time > base.pass_time)
             for x in (rate, theta)]
    return Outcome(f"beside at {_t(base.pass_time)}; rate halved {_t(rate.pass_time)}, heading "
                   f"halved {_t(theta.pass_time)}", *_verdict(
                       all(later), "the rate limit does slow the overtake; the heading limit does not "
                                   "bind (see F10-theta-limit)" if later[0] else
                                   "the halved rate limit is not slower"))


# --- Table II ------------------------------------------------------------------------------------


SOLVERS = ("The paper's times are YALMIP with bnb (mixed integer), fmincon (elliptical) and a QP "
           "solver on 2018 MATLAB, including YALMIP's per-call model building; ours are the "
           "controller's step() only, with the QP condensed once and DAQP hot-started, the "
           "elliptical NLP as sequential DAQP QPs and the MIQP reduced to one QP (x(k) is known), "
           "all from Python.")


@claim("T2-real-time", "Table II, sec. V-C", "For the MPC to be able to control the vehicle online on "
       "the current computer the calculation time should be less than 12 seconds (elliptical: 20.02 s)",
       "compute time < 12 s for mixed integer and both dynamic constraints, and > 12 s for elliptical, "
       "as in Table II")
def _t2_real_time(ev: Evidence) -> Outcome:
    rows = [ev.timing_row(c) for c in FORMULATIONS]
    measured = ", ".join(f"{r.label} {r.ours:.3g} s" for r in rows)
    ell = ev.timing_row("mpc-elliptical")
    others_ok = all(r.ours < 12.0 for r in rows if r.controller != "mpc-elliptical")
    return Outcome(measured, *_verdict(
        others_ok and ell.ours > 12.0,
        f"every formulation is far faster than real time, the elliptical one too ({ell.ours:.2g} s "
        f"for 12 s). " + SOLVERS))


@claim("T2-elliptical-10x", "sec. VI-B", "It is shown in Table II that it takes more than 10 times as "
       "long to solve the optimization problem with the elliptical constraint as with the dynamic "
       "constraints", "compute time of elliptical / that of the slower dynamic constraint > 10")
def _t2_ten(ev: Evidence) -> Outcome:
    e = ev.timing_row("mpc-elliptical")
    d = max(ev.timing_row("mpc-straight").ours, ev.timing_row("mpc-sloped").ours)
    ratio = e.ours / d
    paper = PAPER_TABLE_II["mpc-elliptical"] / max(PAPER_TABLE_II["mpc-straight"],
                                                    PAPER_TABLE_II["mpc-sloped"])
    s = ev.timing_row("mpc-straight")
    return Outcome(f"x{ratio:.2g} (paper x{paper:.2g})", *_verdict(
        ratio > 10, f"our elliptical NLP is solved by warm-started convex QPs ({e.qp_solves:.0f} QPs, "
                    f"{e.iterations:.0f} active-set iterations over the run, against {s.qp_solves:.0f} "
                    f"and {s.iterations:.0f} for the straight edge), so it costs a small multiple of the "
                    f"QP formulations, not fmincon's general NLP iterations. " + SOLVERS))


def _faster(a: float, b: float) -> bool:
    """a is faster than b beyond timing noise."""
    return a < b * (1.0 - m.TIE)


@claim("T2-qp-fastest", "Table II", "Dynamic, Straight 1.78 s and Dynamic, Sloped 1.85 s are faster "
       "than Mixed Integer 3.22 s", "compute time of both dynamic constraints more than 10 % below "
       "mixed integer")
def _t2_qp(ev: Evidence) -> Outcome:
    mi, s, t = (ev.timing_row(c) for c in ("mpc-mixed-integer", "mpc-sloped", "mpc-straight"))
    ok = _faster(s.ours, mi.ours) and _faster(t.ours, mi.ours)
    return Outcome(f"straight {1e3 * t.ours:.3g} ms, sloped {1e3 * s.ours:.3g} ms, mixed integer "
                   f"{1e3 * mi.ours:.3g} ms; QP iterations {t.iterations:.0f}, {s.iterations:.0f}, "
                   f"{mi.iterations:.0f}", *_verdict(
                       ok, "our mixed-integer controller solves the straight edge's QP (the binaries "
                           "are fixed by the known x(k), see F10-mi-straight: same iterations), so it "
                           "costs the same plus the small work of fixing the binaries; the paper's "
                           "bnb branches over the binaries instead"))


@claim("T2-elliptical-slowest", "Table II", "Elliptical 20.02 s is the slowest formulation",
       "compute time of elliptical more than 10 % above each other formulation")
def _t2_slowest(ev: Evidence) -> Outcome:
    rows = [ev.timing_row(c) for c in FORMULATIONS]
    e = ev.timing_row("mpc-elliptical")
    ok = all(_faster(r.ours, e.ours) for r in rows if r is not e)
    return Outcome(", ".join(f"{r.label} {1e3 * r.ours:.3g} ms" for r in rows),
                   *_verdict(ok, "another formulation is slower. " + SOLVERS))


@claim("T2-straight-sloped", "Table II", "Dynamic, Straight 1.78 s and Dynamic, Sloped 1.85 s take "
       "about the same time", "ratio sloped / straight of the compute times within 0.8-1.25")
def _t2_same(ev: Evidence) -> Outcome:
    s, t = ev.timing_row("mpc-sloped"), ev.timing_row("mpc-straight")
    ratio = s.ours / t.ours
    return Outcome(f"x{ratio:.2f} (paper x{1.85 / 1.78:.2f}); QP iterations {s.iterations:.0f} vs "
                   f"{t.iterations:.0f}", *_verdict(
                       0.8 <= ratio <= 1.25,
                       f"their QPs have the same size; they differ in the active-set iterations DAQP "
                       f"needs ({s.iterations:.0f} sloped, {t.iterations:.0f} straight: the straight edge "
                       f"switches its bound between none and gamma2 as the predicted gap crosses x_s) "
                       f"and in timing noise of a few ms"))


@claim("conclusion-sloped", "sec. VII", "The preferred way to formulate the constraint considering "
       "performance and computational speed is with a sloped edge dynamic constraint",
       "sloped edge: compute time not above mixed integer and elliptical (10 % tolerance), and "
       "excess variation <= straight edge and mixed integer")
def _conclusion(ev: Evidence) -> Outcome:
    s = ev.timing_row("mpc-sloped")
    fast = all(s.ours <= ev.timing_row(c).ours * (1.0 + m.TIE)
               for c in ("mpc-mixed-integer", "mpc-elliptical"))
    x = {c: ev.formulation(c) for c in FORMULATIONS}
    calm = x["mpc-sloped"].excess <= min(x["mpc-straight"].excess, x["mpc-mixed-integer"].excess) + 1e-9
    return Outcome(f"compute {1e3 * s.ours:.3g} ms; excess variation {x['mpc-sloped'].excess:.3g} m",
                   *_verdict(fast and calm, "the sloped edge is not the best trade-off in our runs"))
