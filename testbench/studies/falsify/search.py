"""The search: an optimiser (nevergrad, ask/tell) and random sampling over the same ranges.

Both methods see the searched ranges as the unit cube (coordinate i is range i, mapped by
the sweep's ``Dimension.sample``: a uniform range linearly, a list of choices in equal
bins) and ask for points a batch at a time; each batch runs on the sweep's executors
(local processes or Dask) and its robustness values are told back in the order they were
asked, so the search is the same whatever order the runs finish in and however many
workers there are. Every evaluation is a row of the results table (the sweep's resumable
Parquet table): a rerun replays the search from its seed, finds each evaluation's row
and runs only what is missing, so it comes to the same answer.

A run that does not complete has no robustness: the optimiser is told the largest
robustness seen so far in its search (no better than the worst point), and it is never a
violation.
"""

from __future__ import annotations

import functools
import math
import random
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from testbench.studies.falsify.objective import Robustness
from testbench.studies.falsify.study import FalsifyStudy
from testbench.studies.sweep.executors import Executor
from testbench.studies.sweep.progress import ProgressBar
from testbench.studies.sweep.study import Point
from testbench.studies.sweep.table import ResultTable
from testbench.studies.sweep.worker import failed_row, run_point


class Sampler(Protocol):
    """Where a method looks next: ask for n points of the unit cube, tell their values."""

    def ask(self, n: int) -> list[list[float]]: ...

    def tell(self, values: list[float]) -> None: ...


class NevergradSampler:
    """A nevergrad optimiser over the unit cube, seeded, ``batch`` asks in flight."""

    def __init__(self, name: str, dimensions: int, budget: int, batch: int, seed: int) -> None:
        import nevergrad as ng

        from testbench.studies.falsify.optimizers import optimizer_registry

        parametrization = ng.p.Array(shape=(dimensions,), lower=0.0, upper=1.0)
        parametrization.random_state = np.random.RandomState(seed)
        self._optimizer = optimizer_registry()[name](
            parametrization=parametrization, budget=budget, num_workers=batch)
        self._asked: list[Any] = []

    def ask(self, n: int) -> list[list[float]]:
        with _quiet():
            self._asked = [self._optimizer.ask() for _ in range(n)]
        return [[float(u) for u in candidate.value] for candidate in self._asked]

    def tell(self, values: list[float]) -> None:
        with _quiet():
            for candidate, value in zip(self._asked, values, strict=True):
                self._optimizer.tell(candidate, value)


@contextmanager
def _quiet() -> Iterator[None]:
    """Without the optimisers' own warnings (cma's about the start point nevergrad gives
    it, nevergrad's about a small budget): they speak to their API's callers, not ours."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


class RandomSampler:
    """Uniform samples of the unit cube, from Python's ``random.Random(seed)`` (a sequence
    Python keeps across versions)."""

    def __init__(self, dimensions: int, seed: int) -> None:
        self._rng = random.Random(seed)
        self._dimensions = dimensions

    def ask(self, n: int) -> list[list[float]]:
        return [[self._rng.random() for _ in range(self._dimensions)] for _ in range(n)]

    def tell(self, values: list[float]) -> None:
        pass


@dataclass
class Evaluation:
    """One run of a search."""

    number: int
    """From 1, in the order the method asked for it."""
    point: Point
    robustness: float | None
    """None: the run did not complete."""
    violated_at: float | None = None

    @property
    def values(self) -> dict[str, Any]:
        """The searched keys' values."""
        return {k: v for k, v in self.point.params.items()
                if k not in ("method", "evaluation", "controller", "plant")}


@dataclass
class Search:
    """What one method found."""

    method: str
    evaluations: list[Evaluation] = field(default_factory=list)

    @property
    def runs(self) -> int:
        return len(self.evaluations)

    @property
    def best(self) -> Evaluation | None:
        """The least robust evaluation (the first of equals)."""
        scored = [e for e in self.evaluations if e.robustness is not None]
        return min(scored, key=lambda e: e.robustness) if scored else None

    @property
    def first_violation(self) -> int | None:
        """Runs to the first violation (the number of the first with robustness < 0)."""
        return next((e.number for e in self.evaluations
                     if e.robustness is not None and e.robustness < 0), None)

    @property
    def failed(self) -> int:
        return sum(e.robustness is None for e in self.evaluations)

    def best_so_far(self) -> list[float]:
        """The least robustness after each run (nan before the first completed run)."""
        best, out = math.inf, []
        for e in self.evaluations:
            if e.robustness is not None:
                best = min(best, e.robustness)
            out.append(best if math.isfinite(best) else math.nan)
        return out


def make_sampler(falsify: FalsifyStudy, method: str) -> Sampler:
    s = falsify.settings
    if method == "random":
        return RandomSampler(len(falsify.dimensions), s.seed)
    return NevergradSampler(method, len(falsify.dimensions), s.budget, s.batch, s.seed)


class Evaluator:
    """Runs points that are not in the table yet on an executor, and returns their rows."""

    def __init__(self, falsify: FalsifyStudy, table: ResultTable, executor: Executor,
                 bar: ProgressBar) -> None:
        self.table = table
        self.executor = executor
        self.bar = bar
        self.run: Callable[[Point], dict[str, Any]] = functools.partial(
            run_point, measure=Robustness(falsify.requirement))
        self.used: set[str] = set()
        self.ran = 0

    def rows(self, points: list[Point]) -> list[dict[str, Any]]:
        todo = [p for p in points if p.point_id not in self.table.rows]
        for point in points:
            self.used.add(point.point_id)
            if point.point_id in self.table.rows:
                self.bar.update(point.label)
        for point, outcome in self.executor.map_unordered(self.run, todo):
            row = outcome if isinstance(outcome, dict) else failed_row(point, outcome)
            self.table.add(row)
            self.ran += 1
            self.bar.update(point.label, failed=not row["completed"])
        return [self.table.rows[p.point_id] for p in points]


def search(falsify: FalsifyStudy, method: str, evaluator: Evaluator) -> Search:
    """One method's search, batch by batch, until the budget (or its first violation)."""
    settings = falsify.settings
    sampler = make_sampler(falsify, method)
    found = Search(method)
    worst = -math.inf
    while found.runs < settings.budget:
        asked = sampler.ask(min(settings.batch, settings.budget - found.runs))
        points = [falsify.point(method, found.runs + i + 1, unit) for i, unit in enumerate(asked)]
        told = []
        for point, row in zip(points, evaluator.rows(points), strict=True):
            value = row.get("robustness") if row.get("completed") else None
            if value is not None and not math.isfinite(value):
                value = None
            found.evaluations.append(Evaluation(found.runs + 1, point, value,
                                                row.get("violated_at")))
            worst = max(worst, value) if value is not None else worst
            told.append(value)
        sampler.tell([v if v is not None else (worst if math.isfinite(worst) else 0.0)
                      for v in told])
        if settings.stop_at_violation and found.first_violation is not None:
            break
    return found
