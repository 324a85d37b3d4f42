"""Claims of Table II: the formulations' computation times, and the paper's conclusion (sec. VII)."""

from __future__ import annotations

from testbench.studies.reproduce import measures as m
from testbench.studies.reproduce.evidence import Evidence, Outcome, claim_list, verdict
from testbench.studies.reproduce.studies import FORMULATIONS, PAPER_TABLE_II

CLAIMS, claim = claim_list()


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
    calm = x["mpc-sloped"].excess <= min(x["mpc-straight"].excess, x["mpc-mixed-integer"].excess) + 1e-9
    return Outcome(f"compute {1e3 * s.ours:.3g} ms; excess variation {x['mpc-sloped'].excess:.3g} m",
                   *verdict(fast and calm, "the sloped edge is not the best trade-off in our runs"))
