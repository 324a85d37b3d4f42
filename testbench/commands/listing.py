"""``testbench list``: the built-in models, controllers and scenarios, and the controllers
of installed packages (entry-point group ``testbench.controllers``)."""

from __future__ import annotations

import argparse

from models import BUILTIN_MODELS
from testbench.assembly.registry import CONTROLLERS
from testbench.assembly.user_blocks import controller_class, installed
from testbench.core.errors import ScenarioError
from testbench.config.scenario import SCENARIO_DIR, builtin_scenarios, load_scenario


def list_command(args: argparse.Namespace) -> int:
    print("models:")
    for name, spec in BUILTIN_MODELS.items():
        print(f"  {name:<20} {spec.description}")
    print("controllers:")
    for name, text in CONTROLLERS.items():
        print(f"  {name:<20} {text}")
    for name, entry in installed().items():
        print(f"  {name:<20} {_installed_line(name, entry)}")
    print("  (your own: --ctrl path/to/file.py:ClassName or --ctrl package.module:ClassName)")
    print(f"scenarios ({SCENARIO_DIR}):")
    for name in builtin_scenarios():
        print(f"  {name:<20} {load_scenario(name).description}")
    return 0


def _installed_line(name: str, entry) -> str:
    """What an installed controller is: its docstring's first line, where it comes from."""
    package = getattr(entry.dist, "name", None) or "?"
    if name in CONTROLLERS:
        return f"(package {package}: {entry.value}; hidden by the built-in '{name}')"
    try:
        doc = (controller_class(name).__doc__ or "").strip().splitlines()
    except ScenarioError as error:
        return f"(package {package}: cannot be loaded: {error})"
    return f"{doc[0] if doc else entry.value} (package {package})"
