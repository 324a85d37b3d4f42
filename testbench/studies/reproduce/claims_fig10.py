"""Claims of Fig. 10: the four overtaking formulations and the limit experiments (sec. VI-B)."""

from __future__ import annotations

from testbench.studies.reproduce.evidence import (HOLDS, SAME_CURVE, STUDY, Evidence, Metrics,
                                                  Missing, Outcome, claim_list, fmt, verdict)
from testbench.studies.reproduce.studies import (FORMULATION_LABELS, FORMULATIONS,
                                                 RATE_LIMIT_HALVED, THETA_LIMIT_HALVED, fig10,
                                                 overtake)

CLAIMS, claim = claim_list()

SOME_OSCILLATION = 0.25
"""m of excess variation above which a formulation "exhibits some oscillation" (F10-some-oscillation)."""
LESS_OSCILLATION = 0.05
"""m by which one oscillation measure must be below another to count as less (not a tie)."""


# --- the orderings of Fig. 10, shared with the x_s sensitivity study (``sensitivity.py``) ------


def same_curve(distance: float) -> bool:
    """F10-mi-straight: two curves "nearly identical"."""
    return distance <= SAME_CURVE


def some_oscillation(*rows: Metrics) -> bool:
    """F10-some-oscillation: each oscillates measurably, with at least two reversals."""
    return all(x.excess > SOME_OSCILLATION and x.reversals >= 2 for x in rows)


def sloped_less(sloped: Metrics, straight: Metrics) -> bool:
    """F10-sloped-less: the sloped edge oscillates less than the straight edge."""
    return sloped.excess < straight.excess - LESS_OSCILLATION


def elliptical_least(rows: dict[str, Metrics]) -> bool:
    """F10-elliptical-least: the elliptical oscillates less than each other formulation."""
    e = rows["mpc-elliptical"]
    return all(e.excess < x.excess for c, x in rows.items() if c != "mpc-elliptical")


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
        back = abs(x.y_end - STUDY.right_lane) <= 0.5
        if x.collision or x.fallbacks or x.failure or x.pass_time is None or not back:
            bad.append(name)
        parts.append(f"{name}: clearance {x.clearance:.2f} m, beside at {fmt(x.pass_time)}, "
                     f"end y {x.y_end:.2f} m")
    return Outcome("; ".join(parts), *verdict(not bad, f"{', '.join(bad)} fail"))


@claim("F10-mi-straight", "sec. VI-B", "When comparing the mixed integer constraint and the straight "
       "edge dynamic constraint it is clear that they are nearly identical",
       f"curve distance mixed integer vs straight edge <= {SAME_CURVE} m", structural=True)
def _f10_mi(ev: Evidence) -> Outcome:
    d = ev.curve_distance(overtake("mpc-mixed-integer", ev.settings.overtake_duration),
                          overtake("mpc-straight", ev.settings.overtake_duration))
    outcome = Outcome(f"max |dy| = {d:.2g} m", *verdict(same_curve(d), "the curves differ"))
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
    ok = some_oscillation(a, b)
    return Outcome(f"mixed integer {a.excess:.3g} m ({a.reversals} reversals), straight "
                   f"{b.excess:.3g} m ({b.reversals})", *verdict(ok, "they approach monotonically"))


@claim("F10-sloped-less", "sec. VI-B", "by adding the sloped edge to the dynamic constraint that "
       "oscillatory behaviour is decreased",
       "excess variation of sloped edge < that of straight edge - 0.05 m")
def _f10_sloped(ev: Evidence) -> Outcome:
    s, t = ev.formulation("mpc-sloped"), ev.formulation("mpc-straight")
    d = ev.curve_distance(overtake("mpc-sloped", ev.settings.overtake_duration),
                          overtake("mpc-straight", ev.settings.overtake_duration))
    return Outcome(f"sloped {s.excess:.3g} m vs straight {t.excess:.3g} m (curves differ by up to "
                   f"{d:.2g} m)", *verdict(
                       sloped_less(s, t),
                       f"the gap of 50 m is already inside x_s = {STUDY.x_s:.1f} m at t = 0, so eq. (23)'s "
                       f"min(gamma2, gamma2 + S (x_s - |x - xL|)) is gamma2 for the whole approach and "
                       f"the slope acts only on the exit, after the car passed; the oscillation, while "
                       f"y settles onto gamma2 = {STUDY.gamma2} m, is the same for both edges. The paper's "
                       f"difference needs a keep-out whose entry is sloped too: with a 100 m gap it holds "
                       f"(XS-gap100-fig10)"))


@claim("F10-elliptical-least", "sec. VI-B", "Of the four constraint formulations the one that exhibits "
       "least oscillatory behaviour is the elliptical constraint formulation",
       "excess variation of elliptical < that of each other formulation", structural=True)
def _f10_ell(ev: Evidence) -> Outcome:
    rows = {c: ev.formulation(c) for c in FORMULATIONS}
    ok = elliptical_least(rows)
    return Outcome(", ".join(f"{FORMULATION_LABELS[c]} {x.excess:.3g} m ({x.reversals} rev.)"
                             for c, x in rows.items()),
                   *verdict(ok, "another formulation oscillates less"))


def _discussion(ev: Evidence, tag: str, extra: str) -> Metrics:
    if not ev.settings.discussion:
        raise Missing("the limit experiments of sec. VI-B are not run in the reduced form")
    spec = next(c.spec for c in fig10(ev.settings).extra if c.spec.key.endswith(tag))
    return ev.over(spec, extra)


@claim("F10-rate-limit", "sec. VI-B", "If the controller exhibited oscillatory behaviour that effect "
       "could be diminished by decreasing the limits on the speed of which the wheel turned, eq. (25c)",
       f"sloped edge with the rate limit halved ({RATE_LIMIT_HALVED} rad/s): oscillation after the "
       f"first peak lower by > {LESS_OSCILLATION} m than with 0.05 rad/s (the first overshoot, a "
       f"separate effect, is reported beside it)")
def _f10_rate(ev: Evidence) -> Outcome:
    base, slow = ev.formulation("mpc-sloped"), _discussion(ev, f"rate{RATE_LIMIT_HALVED:g}", "rate limit")
    outcome = Outcome(f"oscillation after the first peak {slow.after_peak:.3g} m ({slow.reversals} "
                      f"reversals) vs {base.after_peak:.3g} m ({base.reversals}); first overshoot to "
                      f"y = {slow.peak_y:.2f} m at {fmt(slow.peak_time)} vs {base.peak_y:.2f} m at "
                      f"{fmt(base.peak_time)}; excess variation {slow.excess:.3g} vs {base.excess:.3g} m",
                      *verdict(slow.after_peak < base.after_peak - LESS_OSCILLATION,
                               "the slower wheel does not calm the hold after the first peak"))
    if outcome.verdict == HOLDS and slow.peak_y > base.peak_y:
        outcome.reason = ("the hold after the first peak is calmer; the first overshoot grows, as the "
                          "wheel also comes back later (the excess variation, which adds both, "
                          f"{'rises' if slow.excess > base.excess else 'falls'})")
    return outcome


@claim("F10-theta-limit", "sec. VI-B", "If the simulation showed that the controller resulted in a "
       "response with a significant overshoot that effect could be decreased by decreasing the "
       "limits on theta", "sloped edge with the heading limit halved (pi/8): y max above gamma2 lower "
       "than with pi/4")
def _f10_theta(ev: Evidence) -> Outcome:
    base, tight = ev.formulation("mpc-sloped"), _discussion(ev, "theta-pi8", "heading limit")
    return Outcome(f"y max {tight.y_max:.3g} m vs {base.y_max:.3g} m; |theta| max "
                   f"{base.theta_max:.3f} rad", *verdict(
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
    return Outcome(f"beside at {fmt(base.pass_time)}; rate halved {fmt(rate.pass_time)}, heading "
                   f"halved {fmt(theta.pass_time)}", *verdict(
                       all(later), "the rate limit does slow the overtake; the heading limit does not "
                                   "bind (see F10-theta-limit)" if later[0] else
                                   "the halved rate limit is not slower"))
