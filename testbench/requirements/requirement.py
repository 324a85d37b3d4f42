"""What a requirement is and what its verdict says; read from a scenario or the command line."""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from testbench.core.errors import ScenarioError

NAME = re.compile(r"^[A-Za-z0-9_.-]+$")
"""A requirement's name: it becomes an entity path (``requirements/<name>``) and a test case."""

HOLDS_AT = -1e-9
"""A requirement holds when its robustness is >= this. Robustness 0 is the signal exactly at
its limit (``x <= c`` at x = c), which holds (rtamt gives ``<`` and ``<=`` the same
robustness: a limit that must not be touched is written with a margin); and a controller
that works at a limit reaches it only up to floating-point round-off (the MPC at eq. (25c)'s
rate limit: -7e-14 rad/s), which is no violation. Beyond 1e-9 in the signal's unit it is."""


@dataclass(frozen=True)
class Requirement:
    """One named STL formula; ``source`` says where it was written, for error messages."""

    name: str
    formula: str
    source: str = ""

    @property
    def where(self) -> str:
        """What an error message names: the source, else the requirement by its name."""
        return self.source or f"requirement {self.name!r}"


@dataclass(frozen=True, eq=False)
class Verdict:
    """A requirement judged on one trace.

    ``robustness`` is the formula's at t = 0 of the whole trace; ``holds`` says it is
    >= ``HOLDS_AT`` (0 up to round-off). ``t`` and ``rho`` are its robustness over time:
    for a formula ``always[...] phi``, phi's (the margin at each instant, whose minimum over
    the window is the robustness), else the formula's own. ``violated_at`` is the first
    time in that signal where it is below ``HOLDS_AT`` (None: it holds); for a formula
    ``eventually[a:b] phi`` that fails, the time b, when its chance ran out.
    """

    name: str
    formula: str
    robustness: float
    holds: bool
    violated_at: float | None
    t: np.ndarray = field(repr=False)
    rho: np.ndarray = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        """The verdict as JSON values (no arrays)."""
        return {"name": self.name, "formula": self.formula, "robustness": self.robustness,
                "holds": self.holds, "violated_at": self.violated_at}


def parse_requirements(raw: Any, source: str) -> tuple[Requirement, ...]:
    """The ``[[requirements]]`` list of a scenario: tables with ``name`` and ``formula``."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ScenarioError(f"{source}: 'requirements' must be a list of tables "
                            "([[requirements]] with name and formula)")
    found = []
    for i, entry in enumerate(raw):
        where = f"{source}: requirements[{i}]"
        if not isinstance(entry, dict):
            raise ScenarioError(f"{where}: must be a table with name and formula")
        unknown = sorted(set(entry) - {"name", "formula"})
        if unknown:
            raise ScenarioError(f"{where}: unknown key '{unknown[0]}': a requirement has "
                                "name and formula")
        for key in ("name", "formula"):
            if not isinstance(entry.get(key), str) or not entry[key].strip():
                raise ScenarioError(f"{where}: '{key}' must be a non-empty text")
        found.append(Requirement(entry["name"], entry["formula"].strip(),
                                 f"{where} '{entry['name']}'"))
    return _checked_names(found)


def from_command_line(formulas: Iterable[str]) -> tuple[Requirement, ...]:
    """``--require`` formulas, named ``require-1``, ``require-2``, ... in their order."""
    return _checked_names([
        Requirement(f"require-{i}", text.strip(), f"--require {text!r}")
        for i, text in enumerate(formulas, start=1)])


def _checked_names(requirements: Sequence[Requirement]) -> tuple[Requirement, ...]:
    seen: set[str] = set()
    for r in requirements:
        if not NAME.match(r.name):
            raise ScenarioError(f"{r.where}: name {r.name!r}: use letters, digits, '_', '.' "
                                "and '-' (it names a signal of the recording)")
        if r.name in seen:
            raise ScenarioError(f"{r.where}: a second requirement named {r.name!r}")
        if not r.formula:
            raise ScenarioError(f"{r.where}: the formula is empty")
        seen.add(r.name)
    return tuple(requirements)
