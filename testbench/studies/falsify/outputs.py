"""What a falsification leaves behind: the worst point as a scenario file, its replay, and
the convergence plot.

The scenario file is the study's scenario as written, with the point's overrides applied
to its tables and its controller named, so ``testbench run --scenario WORST.toml`` loads
exactly what the search's run loaded, and gives the same robustness to the last digit
(floats are written as Python's shortest repr, which reads back as the same double).
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Any

from testbench.core.errors import RunError
from testbench.core.tables import apply_override, read_toml
from testbench.studies.sweep.columns import toml_value
from testbench.studies.sweep.study import Point, scenario_file

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")


def scenario_tables(point: Point, name: str, description: str) -> dict[str, Any]:
    """The tables of the point's scenario: the scenario file's, with its overrides."""
    data = read_toml(scenario_file(point.scenario), point.scenario)
    for item in point.overrides:
        apply_override(data, item)
    data.update(name=name, description=description, controller=point.controller)
    return data


def write_scenario(data: dict[str, Any], path: Path) -> Path:
    """Write scenario tables as TOML; checked to read back as the same tables."""
    text = to_toml(data)
    if tomllib.loads(text) != data:
        raise RunError(f"{path}: the scenario written does not read back as itself (a bug in "
                       f"testbench.studies.falsify.outputs.to_toml)")
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def to_toml(data: dict[str, Any]) -> str:
    """Tables as TOML text: plain values first, then ``[tables]`` and ``[[arrays]]``."""
    lines: list[str] = []
    _write_table(lines, [], data)
    return "\n".join(lines).lstrip("\n") + "\n"


def _write_table(lines: list[str], path: list[str], table: dict[str, Any]) -> None:
    def array_of_tables(v: Any) -> bool:
        return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)

    for key, value in table.items():
        if not isinstance(value, dict) and not array_of_tables(value):
            lines.append(f"{_key(key)} = {toml_value(value)}")
    for key, value in table.items():
        if isinstance(value, dict):
            lines += ["", f"[{'.'.join(_key(k) for k in [*path, key])}]"]
            _write_table(lines, [*path, key], value)
        elif array_of_tables(value):
            for entry in value:
                lines += ["", f"[[{'.'.join(_key(k) for k in [*path, key])}]]"]
                for k, v in entry.items():  # nested tables of an entry stay inline
                    lines.append(f"{_key(k)} = {toml_value(v)}")


def _key(key: str) -> str:
    return key if _BARE_KEY.match(key) else toml_value(key)


def convergence_plot(searches: list[Any], requirement: str, title: str, path: Path) -> Path:
    """Best robustness so far against runs, one line per method, the first violation marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for found in searches:
        best = found.best_so_far()
        runs = range(1, len(best) + 1)
        (line,) = ax.step(runs, best, where="post", label=found.method)
        first = found.first_violation
        if first is not None:
            ax.plot([first], [best[first - 1]], "o", color=line.get_color(),
                    label=f"{found.method}: first violation, run {first}")
    ax.axhline(0.0, color="0.4", linestyle="--", linewidth=1)
    ax.set_xlabel("runs")
    ax.set_ylabel(f"best robustness of {requirement}")
    ax.set_title(title)
    if any(not math.isnan(v) for s in searches for v in s.best_so_far()):
        ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
