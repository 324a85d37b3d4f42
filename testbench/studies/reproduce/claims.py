"""The paper's claims about its results, each with the measure that tests it and a verdict.

A claim is a function of the runs (``Evidence``) that returns what we measured and whether
the paper's statement holds. Thresholds are part of each claim's stated measure. A claim whose
runs are not in this reproduction (the reduced form runs fewer points) is "not checked".
Claims marked ``structural`` are orderings and facts the reduced form must confirm in CI.
The claims live one module per figure (``claims_fig8`` ... ``claims_table2``); ``CLAIMS``
lists them in the report's order, ``BY_TARGET`` by target.
"""

from __future__ import annotations

from testbench.studies.reproduce import (claims_fig8, claims_fig9, claims_fig10, claims_table2,
                                         claims_xs)
from testbench.studies.reproduce.evidence import (DIFFERS, HOLDS, NOT_CHECKED, VERDICTS, Claim,
                                                  ClaimResult, Evidence, Metrics, Missing, Outcome)
from testbench.studies.reproduce.targets import TARGETS

__all__ = ["BY_TARGET", "CLAIMS", "DIFFERS", "HOLDS", "NOT_CHECKED", "VERDICTS", "Claim", "ClaimResult",
           "Evidence", "Metrics", "Missing", "Outcome", "evaluate"]

BY_TARGET: dict[str, list[Claim]] = {"fig8": claims_fig8.CLAIMS, "fig9": claims_fig9.CLAIMS,
                                     "fig10": claims_fig10.CLAIMS + claims_xs.CLAIMS,
                                     "table2": claims_table2.CLAIMS}
"""The claims of each target of ``testbench reproduce`` (Fig. 8 includes the PID against the
MPC, Fig. 10 the x_s sensitivity study, Table II the paper's conclusion)."""
CLAIMS: list[Claim] = [c for target in TARGETS for c in BY_TARGET[target]]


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
