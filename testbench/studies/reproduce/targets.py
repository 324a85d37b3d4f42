"""The targets of ``testbench reproduce`` (the paper's figures and table) and which claims
belong to each: all the command line needs to check its arguments."""

from __future__ import annotations

from testbench.core.errors import ScenarioError

TARGETS = ("fig8", "fig9", "fig10", "table2")
CLAIM_TARGETS = {"F8-": "fig8", "PID-": "fig8", "lane-in-1s": "fig8", "F9-": "fig9",
                 "F10-": "fig10", "T2-": "table2", "conclusion-": "table2"}
"""Which target a claim belongs to, by the start of its id."""


def expand_targets(targets: str | list[str] | tuple[str, ...]) -> tuple[str, ...]:
    """``all`` -> every target; checks names."""
    items = [targets] if isinstance(targets, str) else list(targets)
    out: list[str] = []
    for item in items:
        if item == "all":
            out.extend(TARGETS)
        elif item in TARGETS:
            out.append(item)
        else:
            raise ScenarioError(f"reproduce target '{item}': use one of {', '.join(TARGETS)} or all")
    return tuple(t for t in TARGETS if t in out)


def claim_target(claim_id: str) -> str:
    for prefix, target in CLAIM_TARGETS.items():
        if claim_id.startswith(prefix):
            return target
    raise ScenarioError(f"claim {claim_id}: belongs to no target")
