"""Study files: which runs a sweep is made of, checked before any of them starts.

A study names a scenario and the scenario fields to vary; every point of the study is one
closed-loop run of that scenario with a few ``--set`` overrides. The format (all keys but
``scenario`` optional)::

    scenario = "overtake"                  # built-in name, or a file beside the study
    name = "friction and lead speed"       # title of the report (default: the file name)
    description = "..."
    duration = 12.0                        # s, as --duration
    controllers = ["pid", "mpc-sloped"]    # swept like any field (default: the scenario's)
    plant = "kinematic-bicycle"            # a name or .fmu path, or a list to sweep
    set = ["mpc.N=15"]                     # fixed overrides, as --set

    [grid]                                 # cartesian product; keys as for --set
    "lead.v" = [15.0, 20.0, 25.0]
    "road.friction" = [0.3, 0.8]

    [random]                               # n seeded samples, each combined with the grid
    n = 20
    seed = 1
    "lead.gap" = {min = 30.0, max = 70.0}  # uniform in [min, max)
    "mpc.N" = {choices = [10, 15, 20]}     # or a plain list: one of them, uniformly

``controller`` and ``plant`` may also be keys of ``[grid]`` (lists) and ``[random]``
(choices). Random samples are drawn with Python's ``random.Random(seed).random()``, whose
sequence Python guarantees across versions, sample by sample with the keys in sorted
order: the same seed gives the same points anywhere, and raising ``n`` keeps the first
samples (so their runs are reused).

A point's identity, ``point_id``, is a hash of the scenario (its name as written and its
parsed contents), the plant, the controller and the sorted overrides: what the study says,
not the code that runs it.

Checks, in the parent before anything runs: every swept value alone on the base scenario
when the study is read (unknown keys, types, values), and the first point of each
controller and plant in full (plant parameters, MPC settings, the FMU build). A point
whose combination of values is refused (a latency longer than its duration, say) is not
an error of the sweep but that point's failed row (failure kind 'setup'): a grid cannot
leave such combinations out, and the rest of it is still worth running. Checking every
point in the parent as well would cost 1-3 ms a point on the cores the workers need
(about a tenth of the throughput of two workers on two cores, benchmarks/README.md);
``--dry-run`` does check every point.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import random
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from models import BUILTIN_MODELS
from testbench.assembly.registry import check_controller_name, make_blocks
from testbench.assembly.runner import build_plants
from testbench.config.scenario import SCENARIO_DIR, load_scenario
from testbench.core.errors import ModelError, ScenarioError
from testbench.core.suggest import did_you_mean
from testbench.core.tables import apply_override, fill_dataclass, read_toml
from testbench.studies.sweep.columns import RESULT_COLUMNS, column_type, column_value, toml_value

SPECIAL_KEYS = ("controller", "plant")
"""Sweepable keys that are not scenario fields: the controller and the plant of the run."""

_RANDOM_SPEC_KEYS = ("min", "max", "choices")


@dataclass
class StudyFile:
    """The top-level keys of a study file, as written (checked by ``fill_dataclass``)."""

    scenario: str = "overtake"
    name: str = ""
    description: str = ""
    duration: float | None = None
    controllers: str | list[str] | None = None
    plant: str | list[str] | None = None
    set: list[str] = field(default_factory=list)
    grid: dict[str, Any] = field(default_factory=dict)
    random: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Dimension:
    """One swept key: grid values, random choices, or a uniform range."""

    key: str
    kind: str
    """'grid', 'choice' or 'uniform'."""
    values: tuple[Any, ...] = ()
    low: float = 0.0
    high: float = 0.0
    column_type: str = "string"
    """Type of the key's table column: 'bool', 'int', 'float' or 'string'."""

    def sample(self, u: float) -> Any:
        """The value for a uniform draw u in [0, 1)."""
        if self.kind == "uniform":
            return self.low + (self.high - self.low) * u
        return self.values[min(int(u * len(self.values)), len(self.values) - 1)]


@dataclass
class Point:
    """One run of a study; picklable, so it can travel to a worker process or a cluster."""

    point_id: str
    index: int
    scenario: str
    """What ``load_scenario`` gets: a built-in name or a resolved file path."""
    controller: str
    overrides: tuple[str, ...]
    """Every ``--set`` of the run (the plant as ``plant.model=...`` when given)."""
    params: dict[str, Any]
    """Table columns of the point: controller, plant and each swept key."""
    label: str
    """The swept values in one line, for progress and error messages."""
    out: str | None = None
    """Where to keep the run's recording (``--keep-rrd``), or None for no recording."""


@dataclass
class Study:
    """A checked study file."""

    source: str
    """The study file as given, for messages."""
    name: str
    description: str
    scenario: str
    """The scenario as written in the study."""
    scenario_ref: str
    """What ``load_scenario`` gets (a built-in name or a resolved path)."""
    scenario_digest: str
    """Hash of the scenario's parsed contents: part of every point's identity."""
    default_controller: str
    default_plant: str
    fixed: tuple[str, ...]
    """Overrides of every point (``set`` and ``duration``)."""
    grid: tuple[Dimension, ...]
    random: tuple[Dimension, ...]
    samples: int
    seed: int
    directory: Path

    @property
    def default_table(self) -> Path:
        """``STUDY.parquet`` beside ``STUDY.toml``."""
        return self.directory / f"{Path(self.source).stem}.parquet"

    @property
    def swept(self) -> list[str]:
        """The swept keys, grid first (file order), then random (sorted)."""
        return [d.key for d in self.grid] + [d.key for d in self.random]

    def parameter_columns(self) -> dict[str, str]:
        """Parameter column -> type: controller and plant always, then every swept key."""
        columns = {"controller": "string", "plant": "string"}
        for d in (*self.grid, *self.random):
            if d.key not in SPECIAL_KEYS:
                columns[d.key] = d.column_type
        return columns

    def points(self) -> list[Point]:
        """Every point, each random sample combined with every grid combination.

        The controller varies fastest, so a partial sweep (``limit``) covers every
        controller. Points that come out identical (repeated random choices) are kept once.
        """
        rng = random.Random(self.seed)
        ordered = sorted(self.random, key=lambda d: d.key)
        samples = [{d.key: d.sample(rng.random()) for d in ordered}
                   for _ in range(self.samples)] if self.random else [{}]
        # Grid keys in file order, then plant, then controller (the innermost loop).
        grid = sorted(self.grid, key=lambda d: SPECIAL_KEYS[::-1].index(d.key) + 1
                      if d.key in SPECIAL_KEYS else 0)
        points: list[Point] = []
        seen: set[str] = set()
        for sample in samples:
            for combo in itertools.product(*(d.values for d in grid)):
                values = {**dict(zip((d.key for d in grid), combo, strict=True)), **sample}
                point = self.point(len(points), values)
                if point.point_id not in seen:
                    seen.add(point.point_id)
                    points.append(point)
        return points

    def point(self, index: int, values: dict[str, Any]) -> Point:
        """The point of one value per swept key (``values``), ``index`` in its study."""
        controller = values.get("controller", self.default_controller)
        plant = values.get("plant")
        overrides = list(self.fixed)
        if plant is not None:
            overrides.append(f"plant.model={json.dumps(self._plant_ref(plant))}")
        types = {d.key: d.column_type for d in (*self.grid, *self.random)}
        params: dict[str, Any] = {"controller": controller,
                                  "plant": plant if plant is not None else self.default_plant}
        for key in self.swept:
            if key in SPECIAL_KEYS:
                continue
            overrides.append(f"{key}={toml_value(values[key])}")
            params[key] = column_value(values[key], types[key])
        identity = {"scenario": self.scenario, "contents": self.scenario_digest,
                    "plant": plant or "", "controller": controller,
                    "overrides": sorted(overrides)}
        digest = hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()
        label = " ".join([f"controller={controller}", *(
            f"{k}={_short(values[k])}" for k in self.swept if k != "controller")])
        return Point(digest[:16], index, self.scenario_ref, controller, tuple(overrides),
                     params, label)

    def _plant_ref(self, plant: str) -> str:
        """A built-in model name as is; a file path relative to the study file."""
        if plant in BUILTIN_MODELS or Path(plant).is_absolute():
            return plant
        return str((self.directory / plant).resolve())


def load_study(path: str | Path, data: dict[str, Any] | None = None,
               sampled: str = "[random]") -> Study:
    """Read and check a study file; every error is one line naming the file and the key.

    ``data``: the file's tables, already read (a falsification study hands over the keys
    it shares with a sweep); ``sampled``: what messages call the table of sampled ranges.
    """
    source = str(path)
    file = Path(path)
    if not file.is_file():
        raise ScenarioError(f"study '{source}': no such file")
    if data is None:
        data = read_toml(file, source)
    raw = fill_dataclass(StudyFile, data, source, "")
    directory = file.resolve().parent

    scenario_ref = raw.scenario
    if not (SCENARIO_DIR / f"{raw.scenario}.toml").exists() or Path(raw.scenario).suffix:
        candidate = Path(raw.scenario)
        scenario_ref = str(candidate if candidate.is_absolute() else directory / candidate)
    try:
        base = load_scenario(scenario_ref)
        contents = read_toml(Path(scenario_file(scenario_ref)), source)
    except ScenarioError as error:
        raise ScenarioError(f"{source}: scenario = {raw.scenario!r}: {error}") from None
    digest = hashlib.sha256(json.dumps(contents, sort_keys=True, default=str).encode())

    fixed = _fixed_overrides(raw, source)
    grid = _grid(raw, source, sampled)
    samples, seed, rand = _random(raw.random, source, sampled)
    _check_keys(grid, rand, fixed, source, sampled)

    study = Study(source=source, name=raw.name or file.stem, description=raw.description,
                  scenario=raw.scenario, scenario_ref=scenario_ref,
                  scenario_digest=digest.hexdigest(), default_controller=base.controller,
                  default_plant=base.plant.model, fixed=tuple(fixed), grid=tuple(grid),
                  random=tuple(sorted(rand, key=lambda d: d.key)), samples=samples, seed=seed,
                  directory=directory)
    _check_values(study, sampled)
    return study


def scenario_file(ref: str) -> Path:
    builtin = SCENARIO_DIR / f"{ref}.toml"
    return builtin if not Path(ref).suffix and builtin.exists() else Path(ref)


def _fixed_overrides(raw: StudyFile, source: str) -> list[str]:
    fixed = []
    for i, item in enumerate(raw.set):
        try:
            apply_override({}, item)  # the shape key=value; the scenario judges the rest
        except ScenarioError as error:
            raise ScenarioError(f"{source}: set[{i}]: {error}") from None
        fixed.append(item.strip())
    if raw.duration is not None:
        fixed.append(f"duration={toml_value(raw.duration)}")
    return fixed


def _grid(raw: StudyFile, source: str, sampled: str) -> list[Dimension]:
    grid: list[Dimension] = []
    for key, values in raw.grid.items():
        if not isinstance(values, list) or not values:
            raise ScenarioError(
                f"{source}: [grid] '{key}' = {values!r}: expected a non-empty list of values, "
                f"e.g. [15.0, 20.0] (a single value belongs in set = [\"{key}=...\"])")
        grid.append(_dimension(key, "grid", values, source, "[grid]"))
    for key, top in (("controller", raw.controllers), ("plant", raw.plant)):
        if top is None:
            continue
        where = "controllers" if key == "controller" else "plant"
        if key in raw.grid or key in raw.random:
            table = "[grid]" if key in raw.grid else sampled
            raise ScenarioError(f"{source}: '{where}' and {table} '{key}' both set the {key}: "
                                f"keep one")
        values = top if isinstance(top, list) else [top]
        if not values:
            raise ScenarioError(f"{source}: {where} = []: name at least one")
        grid.append(_dimension(key, "grid", values, source, where))
    return grid


def _random(table: dict[str, Any], source: str,
            sampled: str) -> tuple[int, int, list[Dimension]]:
    table = dict(table)
    n, seed = table.pop("n", None), table.pop("seed", 0)
    if not table:
        if n is not None:
            raise ScenarioError(f"{source}: {sampled} n = {n!r} but no key to sample: add one, "
                                f"e.g. \"lead.gap\" = {{min = 30.0, max = 70.0}}")
        return 0, 0, []
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ScenarioError(f"{source}: {sampled} n = {n!r}: expected the number of samples, "
                            f"a whole number >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ScenarioError(f"{source}: {sampled} seed = {seed!r}: expected a whole number")
    dims = []
    for key, spec in table.items():
        where = f"{source}: {sampled} '{key}'"
        if isinstance(spec, list):
            spec = {"choices": spec}
        if not isinstance(spec, dict):
            raise ScenarioError(f"{where} = {spec!r}: write {{min = 1.0, max = 2.0}} or "
                                f"{{choices = [...]}}")
        for name in spec:
            if name not in _RANDOM_SPEC_KEYS:
                hint = did_you_mean(name, _RANDOM_SPEC_KEYS)
                raise ScenarioError(f"{where}: unknown key '{name}'{hint}; use min and max, "
                                    f"or choices")
        if "choices" in spec:
            if set(spec) != {"choices"}:
                raise ScenarioError(f"{where}: give either choices or min and max, not both")
            choices = spec["choices"]
            if not isinstance(choices, list) or not choices:
                raise ScenarioError(f"{where}: choices = {choices!r}: expected a non-empty list")
            dims.append(_dimension(key, "choice", choices, source, sampled))
            continue
        if key in SPECIAL_KEYS:
            raise ScenarioError(f"{where}: the {key} can only be sampled from choices = [...]")
        low, high = spec.get("min"), spec.get("max")
        for name, value in (("min", low), ("max", high)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ScenarioError(f"{where}: {name} = {value!r}: expected a finite number")
        if not low < high:
            raise ScenarioError(f"{where}: need min < max (got min = {low!r}, max = {high!r})")
        dims.append(Dimension(key, "uniform", low=float(low), high=float(high),
                              column_type="float"))
    return n, seed, dims


def _dimension(key: str, kind: str, values: list[Any], source: str, where: str) -> Dimension:
    if key in SPECIAL_KEYS:
        bad = [v for v in values if not isinstance(v, str)]
        if bad:
            raise ScenarioError(f"{source}: {where} '{key}': {bad[0]!r}: expected a name in quotes")
    texts = [toml_value(v) for v in values]
    for i, text in enumerate(texts):
        if text in texts[:i]:
            raise ScenarioError(f"{source}: {where} '{key}' lists {text} twice")
    return Dimension(key, kind, tuple(values), column_type=column_type(values))


def _check_keys(grid: Sequence[Dimension], rand: Sequence[Dimension], fixed: Iterable[str],
                source: str, sampled: str) -> None:
    """A key may be swept once and is then not also fixed; none may shadow a result column."""
    grid_keys = {d.key for d in grid}
    for d in rand:
        if d.key in grid_keys:
            raise ScenarioError(f"{source}: '{d.key}' is in both [grid] and {sampled}: keep one")
    swept = grid_keys | {d.key for d in rand}
    fixed_keys = []
    for item in fixed:
        key = item.partition("=")[0].strip()
        if key in swept:
            raise ScenarioError(f"{source}: '{key}' is both fixed (set or duration) and swept: "
                                f"keep one")
        if key in fixed_keys:
            raise ScenarioError(f"{source}: '{key}' is set twice (set or duration): keep one")
        fixed_keys.append(key)
    for key in swept:
        if key in RESULT_COLUMNS:
            raise ScenarioError(f"{source}: '{key}' names a result column, not a scenario field")


def _check_values(study: Study, sampled: str) -> None:
    """Every swept value alone on the base scenario: errors name the table and the key."""
    for where, d in [("[grid]", d) for d in study.grid] + [(sampled, d) for d in study.random]:
        values = d.values if d.kind != "uniform" else (d.low, d.high)
        for value in values:
            try:
                if d.key == "controller":
                    check_controller_name(value)
                elif d.key != "plant":
                    override = f"{d.key}={toml_value(value)}"
                    load_scenario(study.scenario_ref, [*study.fixed, override])
            except ScenarioError as error:
                raise ScenarioError(f"{study.source}: {where} {d.key} = {toml_value(value)}: "
                                    f"{error}") from None
    try:
        load_scenario(study.scenario_ref, study.fixed)
        check_controller_name(study.default_controller)
    except ScenarioError as error:
        raise ScenarioError(f"{study.source}: set: {error}") from None


class PointChecker:
    """Sets up each point as its run would, short of running it.

    A point's scenario is loaded with its overrides and its blocks are made (an MPC once
    per distinct set of MPC settings); each distinct plant (model, implementation,
    parameter names) is loaded once, which also builds its FMU into the cache before the
    workers need it. Errors that depend on a plant parameter's value come back from the
    run itself, as a failed row.
    """

    def __init__(self, study: Study) -> None:
        self.study = study
        self._blocks: set[tuple] = set()
        self._plants: set[tuple] = set()

    def check(self, point: Point) -> None:
        """Raise the point's first scenario or model error, naming the study and the point."""
        try:
            spec = load_scenario(point.scenario, point.overrides)
            if point.controller.startswith("mpc"):
                key = (point.controller, spec.lead.enabled,
                       repr(spec.mpc_settings))
                if key not in self._blocks:
                    make_blocks(point.controller, spec)
                    self._blocks.add(key)
            else:
                make_blocks(point.controller, spec)
            p = spec.plant
            key = (p.model, p.implementation, p.fmi_version, tuple(sorted(p.map.items())),
                   tuple(sorted(p.parameters)), spec.lead.enabled)
            if key not in self._plants:
                for plant in build_plants(spec):
                    plant.close()
                self._plants.add(key)
        except (ScenarioError, ModelError) as error:
            raise type(error)(f"{self.study.source}: point {point.label}: {error}") from None


def check_points(study: Study, points: Iterable[Point]) -> None:
    """Check every point (``PointChecker``); the first error stops all."""
    checker = PointChecker(study)
    for point in points:
        checker.check(point)


def representatives(points: Iterable[Point]) -> list[Point]:
    """The first point of each controller and plant: what a sweep checks before it starts."""
    seen: dict[tuple, Point] = {}
    for point in points:
        seen.setdefault((point.controller, point.params.get("plant")), point)
    return list(seen.values())


def _short(value: Any) -> str:
    return value if isinstance(value, str) else (f"{value:.6g}" if isinstance(value, float)
                                                  else toml_value(value))


__all__ = ["Dimension", "Point", "PointChecker", "Study", "StudyFile", "check_points",
           "load_study", "representatives"]
