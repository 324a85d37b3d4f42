"""The paper's claims about its results, each with the measure that tests it and a verdict.

A claim is a function of the runs (``Evidence``) that returns what we measured and whether
the paper's statement holds. Thresholds are part of each claim's stated measure. A claim whose
runs are not in this reproduction (the reduced form runs fewer points) is "not checked".
Claims marked ``structural`` are orderings and facts the reduced form must confirm in CI.
The claims live one module per figure (``claims_fig8`` ... ``claims_table2``); ``CLAIMS``
lists them in the report's order.
"""

from __future__ import annotations

from testbench.studies.reproduce import claims_fig8, claims_fig9, claims_fig10, claims_table2
from testbench.studies.reproduce.evidence import (DIFFERS, HOLDS, NOT_CHECKED, VERDICTS, Claim,
                                                  ClaimResult, Evidence, Metrics, Missing, Outcome)

__all__ = ["CLAIMS", "DIFFERS", "HOLDS", "NOT_CHECKED", "VERDICTS", "Claim", "ClaimResult",
           "Evidence", "Metrics", "Missing", "Outcome", "evaluate"]

CLAIMS: list[Claim] = [*claims_fig8.CLAIMS, *claims_fig9.CLAIMS, *claims_fig10.CLAIMS,
                       *claims_table2.CLAIMS]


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
