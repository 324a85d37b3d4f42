"""The targets of ``testbench reproduce``: the paper's figures and table, all the command
line needs to check its arguments (each target's claims are in ``claims.BY_TARGET``)."""

from __future__ import annotations

from testbench.core.errors import ScenarioError

TARGETS = ("fig8", "fig9", "fig10", "table2")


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
