"""The paper's claims about its results, each with the measure that tests it and a verdict.

A claim is a function of the runs (``Evidence``) that returns what we measured and whether
the paper's statement holds. Thresholds are part of each claim's stated measure. A claim whose
runs are not in this reproduction (the reduced form runs fewer points) is "not checked".
A tie is "not shown", never "holds"; what the paper's own window or settings decide is
"artefact of the window" or "paper inconsistent". The claims of Figs. 8/9 are judged once per
reading of the cost (``evaluate_targets``; ``ClaimResult.key`` names the reading, ``F8-lane@R1``).
Claims marked ``structural`` are orderings and facts the reduced form must confirm in CI; the
expected verdict of every claim of the reduced form is in ``tests/golden_verdicts.py``.
The claims live one module per figure (``claims_fig8`` ... ``claims_table2``); ``CLAIMS``
lists them in the report's order, ``BY_TARGET`` by target.
"""

from __future__ import annotations

from testbench.studies.reproduce import (claims_fig8, claims_fig9, claims_fig10, claims_table2,
                                         claims_xs)
from testbench.studies.reproduce.evidence import (DIFFERS, HOLDS, NOT_CHECKED, NOT_SHOWN,
                                                  PAPER_INCONSISTENT, VERDICTS, WINDOW_ARTEFACT,
                                                  Claim, ClaimResult, Evidence, Metrics, Missing,
                                                  Outcome)
from testbench.studies.reproduce.studies import ReproduceSettings, TimingRow
from testbench.studies.reproduce.sweep import RunData
from testbench.studies.reproduce.targets import TARGETS

__all__ = ["BY_TARGET", "CLAIMS", "DIFFERS", "HOLDS", "NOT_CHECKED", "NOT_SHOWN", "PAPER_INCONSISTENT",
           "READ_UNDER_R", "VERDICTS", "WINDOW_ARTEFACT", "Claim", "ClaimResult", "Evidence",
           "Metrics", "Missing", "Outcome", "evaluate", "evaluate_targets"]

BY_TARGET: dict[str, list[Claim]] = {"fig8": claims_fig8.CLAIMS, "fig9": claims_fig9.CLAIMS,
                                     "fig10": claims_fig10.CLAIMS + claims_xs.CLAIMS,
                                     "table2": claims_table2.CLAIMS}
"""The claims of each target of ``testbench reproduce`` (Fig. 8 includes the PID against the
MPC, Fig. 10 the x_s sensitivity study, Table II the paper's conclusion)."""
CLAIMS: list[Claim] = [c for target in TARGETS for c in BY_TARGET[target]]


READ_UNDER_R = ("fig8", "fig9")
"""The targets whose claims are judged under each reading of the cost (``settings.readings``)."""


def evaluate(evidence: Evidence, claims: list[Claim] | None = None,
             reading: float | None = None) -> list[ClaimResult]:
    """Every claim's outcome; a missing run makes it "not checked", never an error."""
    results = []
    for c in claims if claims is not None else CLAIMS:
        try:
            outcome = c.check(evidence)
        except Missing as missing:
            outcome = Outcome("-", NOT_CHECKED, str(missing))
        results.append(ClaimResult(c, outcome, reading))
    return results


def evaluate_targets(runs: dict[str, RunData], settings: ReproduceSettings, timing: list[TimingRow],
                     targets: tuple[str, ...], tools: list[TimingRow] | None = None
                     ) -> list[ClaimResult]:
    """The claims of the targets, those of Figs. 8/9 once per reading (R of eq. (11));
    ``tools``: Table II with the CasADi solvers."""
    results = []
    for target in targets:
        if target in READ_UNDER_R:
            for R in settings.readings:
                results += evaluate(Evidence(runs, settings, timing, R, tools), BY_TARGET[target],
                                    R)
        else:
            results += evaluate(Evidence(runs, settings, timing, tools=tools), BY_TARGET[target])
    return results
