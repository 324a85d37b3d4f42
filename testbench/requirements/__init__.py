"""Requirements: Signal Temporal Logic formulas over a run's signals, judged on its trace.

A requirement is a name and an STL formula (``always (clearance > 0.5)``) from a scenario's
``[[requirements]]`` or ``--require``. ``check`` parses every formula before the run (a
malformed one, or one that names an unknown signal, is a ``ScenarioError``);
``evaluate`` turns the run's signals into one ``Verdict`` each: the robustness (how far
from violation, in the signal's own unit), whether it holds, and when it was first
violated. The monitor is rtamt, imported only when there is something to check.
"""

from testbench.requirements.requirement import (Requirement, Verdict, from_command_line,
                                                parse_requirements)
from testbench.requirements.stl import check, evaluate, signals_of

__all__ = ["Requirement", "Verdict", "check", "evaluate", "from_command_line",
           "parse_requirements", "signals_of"]
