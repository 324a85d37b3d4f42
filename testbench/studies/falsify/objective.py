"""What a falsification minimises: one requirement's robustness, measured in the worker.

``Robustness(name)`` is handed to the sweep's ``run_point`` as its ``measure``: called
with the run's result where the run ran (a local process or a Dask worker), it adds the
columns ``robustness`` and ``violated_at`` to the row. A frozen dataclass of a module of
its own, so it pickles to any worker.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from testbench.core.errors import RunError

COLUMNS = {"robustness": "float", "violated_at": "float"}
"""The columns ``Robustness`` adds to a row."""


@dataclass(frozen=True)
class Robustness:
    """The robustness of requirement ``name`` of a run (< 0: violated)."""

    name: str

    def __call__(self, result: Any) -> dict[str, Any]:
        for verdict in result.verdicts:
            if verdict.name == self.name:
                return {"robustness": float(verdict.robustness),
                        "violated_at": verdict.violated_at}
        names = ", ".join(v.name for v in result.verdicts) or "none"
        raise RunError(f"the run has no requirement {self.name!r} (its requirements: {names})")
