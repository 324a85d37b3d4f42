"""Claims on the reading of eq. (1): what x_s does, and Fig. 10's orderings under each reading.

The study (``sensitivity.py``) runs Fig. 10 with x_s read with v in km/h (58.3 m, the
default) and in m/s (4.5 m), each with the paper's 50 m start gap and a 100 m one.
"""

from __future__ import annotations

from collections.abc import Callable

from controllers.safety import KMH, MPS
from testbench.studies.reproduce.evidence import HOLDS, Evidence, Outcome, claim_list, fmt, verdict
from testbench.studies.reproduce.sensitivity import (AFTER_PEAK, LONG_GAP, ORDERINGS, START_GAP,
                                                     Variant, failing, formulations,
                                                     short_of_gamma2, variant)
from testbench.studies.reproduce.studies import FORMULATION_LABELS

CLAIMS, claim = claim_list()

QUOTE_XS = "This distance xs will determine when the controller will commence the overtaking"
COMMENCE_SHARE = 0.25
"""XS-commence: the shift of the gap at commencement may differ from the shift of x_s by this share."""
DYNAMIC = ("mpc-straight", "mpc-sloped")
"""The formulations whose keep-out starts at x_s ahead of the lead car (eqs. (22)-(23))."""


@claim("XS-commence", "sec. I-A, eq. (1)", QUOTE_XS,
       f"with a {LONG_GAP:g} m start gap (larger than either reading of x_s), straight and sloped "
       f"edge: the gap at which y leaves the lane (0.05 m) moves with x_s: by "
       f"{variant(KMH, LONG_GAP).x_s:.1f} - {variant(MPS, LONG_GAP).x_s:.1f} = "
       f"{variant(KMH, LONG_GAP).x_s - variant(MPS, LONG_GAP).x_s:.1f} m +- {COMMENCE_SHARE:.0%} "
       f"between the km/h and the m/s reading")
def _commence(ev: Evidence) -> Outcome:
    kmh, mps = formulations(ev, variant(KMH, LONG_GAP)), formulations(ev, variant(MPS, LONG_GAP))
    fig10 = formulations(ev, variant(KMH, START_GAP))
    paper = fig10["mpc-straight"]
    shift = kmh.variant.x_s - mps.variant.x_s
    parts, ok = [], True
    for c in DYNAMIC:
        a, b = kmh[c].commence_gap, mps[c].commence_gap
        if a is None or b is None:
            ok = False
            parts.append(f"{FORMULATION_LABELS[c]}: does not start")
            continue
        ok = ok and abs((a - b) - shift) <= COMMENCE_SHARE * shift
        parts.append(f"{FORMULATION_LABELS[c]}: at a gap of {a:.1f} m (x_s {kmh.variant.x_s:.1f} m) "
                     f"vs {b:.1f} m (x_s {mps.variant.x_s:.1f} m), {a - b:.1f} m apart")
    outcome = Outcome("; ".join(parts) + f" (x_s {shift:.1f} m apart)",
                      *verdict(ok, "the start of the overtake does not follow x_s"))
    if outcome.verdict == HOLDS:
        outcome.reason = (f"the car starts about {kmh['mpc-straight'].commence_gap - kmh.variant.x_s:.0f} m "
                          f"before the gap reaches x_s (the horizon looks ahead); but at Fig. 10's "
                          f"{START_GAP:g} m gap with x_s = {fig10.variant.x_s:.1f} m it starts at once "
                          f"({fmt(paper.commence_time)}): the paper's start gap fits the sentence only "
                          f"with v in m/s")
    return outcome


def _orderings(v: Variant) -> Callable[[Evidence], Outcome]:
    """The check of "Fig. 10's orderings all hold under ``v``"."""

    def check(ev: Evidence) -> Outcome:
        f = formulations(ev, v)
        bad = failing(f)
        measured = "; ".join(f"{o.claim.removeprefix('F10-')}: {o.measured(f)}" for o in ORDERINGS)
        outcome = Outcome(measured, *verdict(not bad, "; ".join(f"{o.text}: no" for o in bad)))
        caveats = [f"by the oscillation after the first peak, {o.text.split(',')[0]} does not hold "
                   f"({o.measured(f)})" for o in AFTER_PEAK if not o.holds(f)] + short_of_gamma2(f)
        if caveats:
            outcome.reason = "; ".join(filter(None, [outcome.reason, *caveats]))
        return outcome
    return check


for _v, _id in ((variant(MPS, START_GAP), "XS-mps-fig10"), (variant(KMH, LONG_GAP), "XS-gap100-fig10"),
                (variant(MPS, LONG_GAP), "XS-mps-gap100-fig10")):
    claim(_id, "sec. I-A, eq. (1); sec. VI-B",
          f"{QUOTE_XS}; and Fig. 10's orderings (mixed integer = straight edge, both oscillate, the "
          f"sloped edge less, the elliptical least)",
          f"the four Fig. 10 orderings, each as its F10 claim measures it, re-run with {_v.label}: "
          f"all hold")(_orderings(_v))
