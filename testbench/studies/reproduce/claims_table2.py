"""Claims of Table II: the formulations' computation times, and the paper's conclusion (sec. VII)."""

from __future__ import annotations

from testbench.studies.reproduce import measures as m
from testbench.studies.reproduce.evidence import (IDENTICAL, Evidence, Missing, Outcome, claim_list,
                                                  tie, verdict)
from testbench.studies.reproduce.studies import FORMULATIONS, PAPER_TABLE_II

CLAIMS, claim = claim_list()


# --- Table II ------------------------------------------------------------------------------------


SOLVERS = ("The paper's times are YALMIP with bnb (mixed integer), fmincon (elliptical) and a QP "
           "solver on 2018 MATLAB, including YALMIP's per-call model building; ours are the "
           "controller's step() only, with the QP condensed once and DAQP hot-started, the "
           "elliptical NLP as sequential DAQP QPs and the MIQP reduced to one QP (x(k) is known), "
           "all from Python. The *-tools claims measure the thesis' kind of tools (ipopt, bonmin, "
           "rebuilt per call).")


@claim("T2-real-time", "Table II, sec. V-C", "For the MPC to be able to control the vehicle online on "
       "the current computer the calculation time should be less than 12 seconds (elliptical: 20.02 s)",
       "compute time < 12 s for mixed integer and both dynamic constraints, and > 12 s for elliptical, "
       "as in Table II")
def _t2_real_time(ev: Evidence) -> Outcome:
    rows = [ev.timing_row(c) for c in FORMULATIONS]
    measured = ", ".join(f"{r.label} {r.ours:.3g} s" for r in rows)
    ell = ev.timing_row("mpc-elliptical")
    others_ok = all(r.ours < 12.0 for r in rows if r.controller != "mpc-elliptical")
    return Outcome(measured, *verdict(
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
    return Outcome(f"x{ratio:.2g} (paper x{paper:.2g})", *verdict(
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
                   f"{mi.iterations:.0f}", *verdict(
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
                   *verdict(ok, "another formulation is slower. " + SOLVERS))


@claim("T2-straight-sloped", "Table II", "Dynamic, Straight 1.78 s and Dynamic, Sloped 1.85 s take "
       "about the same time", "ratio sloped / straight of the compute times within 0.8-1.25")
def _t2_same(ev: Evidence) -> Outcome:
    s, t = ev.timing_row("mpc-sloped"), ev.timing_row("mpc-straight")
    ratio = s.ours / t.ours
    return Outcome(f"x{ratio:.2f} (paper x{1.85 / 1.78:.2f}); QP iterations {s.iterations:.0f} vs "
                   f"{t.iterations:.0f}", *verdict(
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
    sloped, other = x["mpc-sloped"].excess, min(x["mpc-straight"].excess,
                                                x["mpc-mixed-integer"].excess)
    measured = f"compute {1e3 * s.ours:.3g} ms; excess variation {sloped:.3g} m"
    if fast and abs(sloped - other) <= IDENTICAL:
        return tie(measured, f"the sloped edge oscillates exactly as the straight edge "
                             f"({other:.3g} m): in 12 s the start gap lies inside x_s and the "
                             f"slope only acts on the exit, so its advantage is not shown")
    return Outcome(measured, *verdict(fast and sloped < other,
                                      "the sloped edge is not the best trade-off in our runs"))


# --- Table II with the general-purpose solvers (ipopt, bonmin through CasADi) ----------------


TOOLS = ("measured with ipopt (dynamic edges, elliptical) and bonmin (mixed integer, real binaries) "
         "through CasADi, the problem formulated and handed to the solver anew at every call as "
         "YALMIP does; times of the 40 calls of the 12 s overtake")


def _rows(ev: Evidence, tools: bool) -> dict[str, object]:
    get = ev.tools_row if tools else ev.timing_row
    return {c: get(c) for c in FORMULATIONS}


def _ordering_real_time(r) -> bool:
    return all(r[c].ours < 12.0 for c in FORMULATIONS if c != "mpc-elliptical") and \
        r["mpc-elliptical"].ours > 12.0


def _ordering_ten(r) -> bool:
    return r["mpc-elliptical"].ours / max(r["mpc-straight"].ours, r["mpc-sloped"].ours) > 10


def _ordering_qp(r) -> bool:
    mi = r["mpc-mixed-integer"].ours
    return _faster(r["mpc-straight"].ours, mi) and _faster(r["mpc-sloped"].ours, mi)


def _ordering_slowest(r) -> bool:
    e = r["mpc-elliptical"].ours
    return all(_faster(r[c].ours, e) for c in FORMULATIONS if c != "mpc-elliptical")


def _ordering_same(r) -> bool:
    return 0.8 <= r["mpc-sloped"].ours / r["mpc-straight"].ours <= 1.25


ORDERINGS = (
    ("T2-real-time", "all but elliptical below 12 s, elliptical above", _ordering_real_time),
    ("T2-elliptical-10x", "elliptical > 10 x the slower dynamic edge", _ordering_ten),
    ("T2-qp-fastest", "both dynamic edges > 10 % faster than mixed integer", _ordering_qp),
    ("T2-elliptical-slowest", "elliptical > 10 % slower than every other", _ordering_slowest),
    ("T2-straight-sloped", "sloped / straight within 0.8-1.25", _ordering_same),
)
"""Table II's orderings, as the claims above measure them, on any family's rows."""


def tool_orderings(ev: Evidence) -> list[tuple[str, str, bool | None, bool | None]]:
    """(claim id, ordering, holds with DAQP, holds with CasADi) per ordering; None = not run."""
    out = []
    for cid, text, check in ORDERINGS:
        found = []
        for tools in (False, True):
            try:
                found.append(check(_rows(ev, tools)))
            except Missing:
                found.append(None)
        out.append((cid, text, found[0], found[1]))
    return out


def _times(r) -> str:
    return ", ".join(f"{r[c].label} {r[c].ours:.3g} s" for c in FORMULATIONS)


def _tools_claim(cid: str, quote: str, measure: str, check, why_not: str) -> None:
    """Register claim ``cid`` measured on the CasADi family, saying whether DAQP agrees."""
    def outcome(ev: Evidence) -> Outcome:
        r = _rows(ev, True)
        ok = check(r)
        try:
            same = check(_rows(ev, False)) == ok
            note = ("; same verdict with DAQP" if same else
                    "; DAQP gives the other verdict: this ordering depends on the tools")
        except Missing:
            note = ""
        return Outcome(_times(r) + note, *verdict(ok, why_not))

    claim(f"{cid}-tools", "Table II (CasADi)", quote, f"{measure}; {TOOLS}")(outcome)


_QUOTES = {c.id: c.quote for c in CLAIMS}
_tools_claim("T2-real-time", _QUOTES["T2-real-time"], "each formulation's time against 12 s",
             _ordering_real_time, "bonmin's branch and bound takes about 2 s per call (88 s for the "
             "run; the thesis' bnb 3.22 s), and ipopt solves the ellipse in about the time of a QP")
_tools_claim("T2-elliptical-10x", _QUOTES["T2-elliptical-10x"],
             "elliptical / the slower dynamic edge > 10", _ordering_ten,
             "ipopt solves the elliptical NLP in a few iterations, like the QPs it also solves here; "
             "the per-call cost is CasADi's building of the problem, the same for all")
_tools_claim("T2-qp-fastest", _QUOTES["T2-qp-fastest"], "both dynamic edges > 10 % faster than "
             "mixed integer", _ordering_qp, "")
_tools_claim("T2-elliptical-slowest", _QUOTES["T2-elliptical-slowest"],
             "elliptical > 10 % slower than every other", _ordering_slowest,
             "bonmin on the MIQP is by far the slowest")
_tools_claim("T2-straight-sloped", _QUOTES["T2-straight-sloped"], "sloped / straight within 0.8-1.25",
             _ordering_same, "the two ipopt runs differ in iterations and in timing noise")
