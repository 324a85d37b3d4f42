"""Falsification study files: a sweep's study with ranges to search instead of samples.

The format shares every key of a sweep's study (``testbench.studies.sweep.study``) but
``[grid]`` and ``[random]``; the searched ranges are in ``[search]`` (as ``[random]``'s,
without ``n`` and ``seed``) and the search's own settings in ``[falsify]``::

    scenario = "overtake"
    controller = "mpc-sloped"              # one controller (default: the scenario's)
    duration = 12.0
    set = ['faults=[{kind = "lead-brake", at = 3.0, decel = 4.0}]']

    [search]                               # keys as for --set; faults.0.at: the first fault's
    "lead.v" = {min = 10.0, max = 28.0}
    "faults.0.decel" = {min = 0.0, max = 9.0}
    "latency" = {choices = ["zero", 0.1]}

    [falsify]
    requirement = "no-collision"           # a requirement of the scenario, by name; or
    # formula = "always (clearance > 0.5)" # one of the study's own
    budget = 200                           # runs per method
    batch = 1                              # runs asked of the optimiser at a time
    seed = 1
    optimizer = "RandomCobyla"             # ours (the default), or a nevergrad optimiser
    stop_at_violation = false              # true: stop at the first run that violates
    baseline = "random"                    # or "none": no random sampling to compare with

Everything the sweep checks before it runs (unknown keys, wrong types, each range's ends
alone on the scenario, the first point in full) is checked here the same way.
"""

from __future__ import annotations

import gc
import hashlib
import json
import sys
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from testbench.config.scenario import load_scenario
from testbench.core.errors import ScenarioError
from testbench.core.suggest import did_you_mean
from testbench.core.tables import fill_dataclass, read_toml
from testbench.studies.sweep.columns import toml_value
from testbench.studies.sweep.study import Dimension, Point, PointChecker, Study, load_study

OWN_REQUIREMENT = "falsify"
"""The name of a requirement the study gives as a formula."""

BASELINES = ("random", "none")


@dataclass
class FalsifySettings:
    """The ``[falsify]`` table: what to falsify and how hard to try."""

    requirement: str = ""
    """A requirement of the scenario, by name (``[[requirements]]``)."""
    formula: str = ""
    """Or a formula of the study's own (then ``requirement`` is its name, default 'falsify')."""
    budget: int = 100
    """Runs per method (the optimiser's, and the random baseline's)."""
    batch: int = 1
    """Runs asked of the optimiser at once and run in parallel: part of the search, so the
    same study gives the same answer on any number of workers. More than 1 needs an
    optimiser that keeps several runs in flight (OnePlusOne, CMA, TwoPointsDE; not the
    default's Cobyla)."""
    seed: int = 0
    optimizer: str = "RandomCobyla"
    """``RandomCobyla`` (``testbench.studies.falsify.optimizers``: random runs, then Cobyla
    from the least robust), or a nevergrad optimiser by its registry name (``OnePlusOne``,
    ``CMA``, ``TwoPointsDE``, ...)."""
    stop_at_violation: bool = False
    """Stop a method at the end of the batch with its first violation, else spend the
    whole budget minimising the robustness."""
    baseline: str = "random"
    """'random': also sample the ranges uniformly on the same budget, to compare; 'none'."""


@dataclass
class FalsifyStudy:
    """A checked falsification study."""

    study: Study
    """The sweep study the points are made by: scenario, controller, fixed overrides, and
    the searched ranges as its random dimensions."""
    settings: FalsifySettings
    requirement: str
    """The name of the requirement whose robustness is minimised."""
    formula: str
    """Its formula (as the scenario or the study gives it)."""

    @property
    def source(self) -> str:
        return self.study.source

    @property
    def dimensions(self) -> tuple[Dimension, ...]:
        """The searched ranges, sorted by key: coordinate i of the unit cube is range i's."""
        return self.study.random

    @property
    def default_out(self) -> Path:
        """``STUDY-falsify/`` beside ``STUDY.toml``."""
        return self.study.directory / f"{Path(self.source).stem}-falsify"

    @property
    def methods(self) -> tuple[str, ...]:
        """The optimiser's name, then ``random`` unless the baseline is off."""
        names = (self.settings.optimizer,)
        return names + ("random",) if self.settings.baseline == "random" else names

    def point(self, method: str, evaluation: int, unit: list[float]) -> Point:
        """Evaluation ``evaluation`` (from 1) of ``method`` at ``unit`` (a point of the unit
        cube): the sweep's point of those values, its id also naming the evaluation, so the
        table holds one row per evaluation and a rerun finds each one again."""
        values = {d.key: d.values[0] for d in self.study.grid}  # the controller, the plant
        values.update({d.key: _plain(d.sample(min(max(u, 0.0), 1.0)))
                       for d, u in zip(self.dimensions, unit, strict=True)})
        point = self.study.point(evaluation - 1, values)
        identity = json.dumps([point.point_id, method, evaluation])
        return replace(point, point_id=hashlib.sha256(identity.encode()).hexdigest()[:16],
                       params={**point.params, "method": method, "evaluation": evaluation},
                       label=f"{method} #{evaluation} {point.label}")

    def parameter_columns(self) -> dict[str, str]:
        """The table's parameter columns: the sweep's, the method and the evaluation."""
        return {"method": "string", "evaluation": "int", **self.study.parameter_columns()}


def load_falsify_study(path: str | Path, options: dict[str, Any] | None = None) -> FalsifyStudy:
    """Read and check a falsification study; every error is one line naming the file.

    ``options``: keys of ``[falsify]`` that replace the file's (the command's --budget...).
    """
    source = str(path)
    file = Path(path)
    if not file.is_file():
        raise ScenarioError(f"study '{source}': no such file")
    data = read_toml(file, source)
    for key in ("grid", "random"):
        if key in data:
            raise ScenarioError(f"{source}: [{key}] belongs to a sweep; a falsification "
                                f"searches the ranges of [search]")
    table = {**data.pop("falsify", {}), **(options or {})}
    settings = fill_dataclass(FalsifySettings, table, source, "falsify.")
    _check_settings(settings, source)
    search = data.pop("search", None)
    if not isinstance(search, dict) or not search:
        raise ScenarioError(f"{source}: no [search] ranges: add some, e.g. "
                            f"\"lead.v\" = {{min = 10.0, max = 28.0}}")
    for key in ("n", "seed"):
        if key in search:
            raise ScenarioError(f"{source}: [search] {key}: the budget and the seed of a "
                                f"falsification are [falsify] budget and seed")
    if "controller" in data:
        if "controllers" in data:
            raise ScenarioError(f"{source}: both controller and controllers: keep controller")
        data["controllers"] = data.pop("controller")
    if isinstance(data.get("controllers"), list):
        raise ScenarioError(f"{source}: controllers = {data['controllers']!r}: a falsification "
                            f"searches for one controller; write controller = \"NAME\"")
    if "controller" in search or "plant" in search:
        raise ScenarioError(f"{source}: [search] cannot choose the controller or the plant: "
                            f"falsify each in a study of its own")
    requirement = settings.requirement or (OWN_REQUIREMENT if settings.formula else "")
    if settings.formula:
        own = [{"name": requirement, "formula": settings.formula}]
        data["set"] = [*data.get("set", []), f"requirements={toml_value(own)}"]
    data["random"] = {"n": 1, **search}
    study = load_study(file, data, sampled="[search]")
    formula = settings.formula or _scenario_formula(study, requirement)
    falsify = FalsifyStudy(study, settings, requirement, formula)
    PointChecker(study).check(falsify.point(settings.optimizer, 1, [0.5] * len(study.random)))
    return falsify


def _check_settings(settings: FalsifySettings, source: str) -> None:
    where = f"{source}: [falsify]"
    if not settings.requirement and not settings.formula:
        raise ScenarioError(f"{where}: name the requirement to falsify (requirement = "
                            f"\"NAME\", one of the scenario's) or give one (formula = "
                            f"\"always (clearance > 0.5)\")")
    for name, value, least in (("budget", settings.budget, 1), ("batch", settings.batch, 1),
                               ("seed", settings.seed, 0)):
        if value < least:
            raise ScenarioError(f"{where} {name} = {value}: need a whole number >= {least}")
    if settings.baseline not in BASELINES:
        raise ScenarioError(f"{where} baseline = {settings.baseline!r}: use 'random' (compare "
                            f"with random sampling on the same budget) or 'none'")
    _check_optimizer(settings, where)


def _check_optimizer(settings: FalsifySettings, where: str) -> None:
    """Refuse a name that is no nevergrad optimiser (with the nearest one), and one that
    cannot keep ``batch`` runs in flight (Cobyla, say)."""
    import nevergrad as ng  # loaded only when a study is read

    from testbench.studies.falsify.optimizers import optimizer_registry

    registry = optimizer_registry()

    name = settings.optimizer
    if name == "random" or name not in registry:
        raise ScenarioError(f"{where} optimizer = {name!r}: not a nevergrad optimiser"
                            f"{did_you_mean(name, registry)} (e.g. RandomCobyla, OnePlusOne, "
                            f"CMA, TwoPointsDE)")
    refused = None
    hook = sys.unraisablehook
    sys.unraisablehook = lambda _: None  # a refused optimiser complains again as it goes
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            registry[name](parametrization=ng.p.Array(shape=(1,)), budget=settings.budget,
                           num_workers=settings.batch)
    except ValueError as error:
        refused = str(error)
    finally:
        gc.collect()
        sys.unraisablehook = hook
    if refused is not None:
        raise ScenarioError(f"{where} optimizer = {name!r}, batch = {settings.batch}: "
                            f"{refused}; use batch = 1, or another optimiser")


def _scenario_formula(study: Study, name: str) -> str:
    """The formula of the scenario's requirement ``name``; an error lists the names."""
    scenario = load_scenario(study.scenario_ref, study.fixed)
    known = {r.name: r.formula for r in scenario.requirements}
    if name not in known:
        listed = ", ".join(known) or "none"
        raise ScenarioError(f"{study.source}: [falsify] requirement = {name!r}: the scenario has "
                            f"no such requirement{did_you_mean(name, known)} (its requirements: "
                            f"{listed}); name one, or give formula = \"...\"")
    return known[name]


def _plain(value: Any) -> Any:
    """A numpy scalar as the Python value it is (``toml_value`` writes Python's repr)."""
    return value.item() if hasattr(value, "item") else value
