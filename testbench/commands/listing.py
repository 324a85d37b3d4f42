"""``testbench list``: the built-in models, controllers and scenarios."""

from __future__ import annotations

import argparse

from models import BUILTIN_MODELS
from testbench.assembly.registry import CONTROLLERS
from testbench.config.scenario import SCENARIO_DIR, builtin_scenarios, load_scenario


def list_command(args: argparse.Namespace) -> int:
    print("models:")
    for name, spec in BUILTIN_MODELS.items():
        print(f"  {name:<20} {spec.description}")
    print("controllers:")
    for name, text in CONTROLLERS.items():
        print(f"  {name:<20} {text}")
    print(f"scenarios ({SCENARIO_DIR}):")
    for name in builtin_scenarios():
        print(f"  {name:<20} {load_scenario(name).description}")
    return 0
