"""Names a user can type: the built-in controllers and how each becomes blocks of a run."""

from __future__ import annotations

import difflib

from controllers.mpc import make_mpc
from controllers.open_loop import OpenLoop
from controllers.pid import Pid
from controllers.reference import LaneReference, OvertakeReference
from controllers.safety import greibe_distance
from testbench.core.blocks import DiscreteBlock
from testbench.core.errors import ScenarioError
from testbench.config.scenario import Scenario, check_mpc_inherited
from testbench.fmi.controller_block import (ControllerFmuOptions, is_controller_fmu,
                                            open_controller_fmu)

CONTROLLERS: dict[str, str] = {
    "pid": "PID on y (paper Table I); with a lead car it follows a lane-switching reference",
    "reference": "only the PID's reference block (y_ref): for a controller in a [system] component",
    "none": "open loop: plays back the [open_loop] input signal (for testing plants)",
    "mpc": "lane-change MPC, linearised model eq. (10), cost eq. (15) (paper Figs. 8, 9)",
    "mpc-elliptical": "overtaking MPC with an elliptical keep-out constraint eq. (17), an NLP",
    "mpc-mixed-integer": "overtaking MPC with big-M binaries eqs. (18)-(22), an exact MIQP",
    "mpc-straight": "overtaking MPC, dynamic constraint eq. (23) with a 90 degree edge, a QP",
    "mpc-sloped": "overtaking MPC, dynamic constraint eq. (23) with a 22.5 degree slope, a QP",
}


def check_controller_name(name: str) -> None:
    if name not in CONTROLLERS:
        hint = difflib.get_close_matches(name, CONTROLLERS, n=1)
        suggestion = f"did you mean '{hint[0]}'? " if hint else ""
        raise ScenarioError(
            f"unknown controller '{name}': {suggestion}(controllers: {', '.join(CONTROLLERS)})"
        )


def make_blocks(name: str, scenario: Scenario,
                fmu_options: ControllerFmuOptions | None = None) -> list[DiscreteBlock]:
    """The discrete blocks of a run with controller ``name``; the controller comes last.
    ``fmu_options`` (map, period, parameters) are for a controller FMU (``name`` an .fmu)."""
    if is_controller_fmu(name):  # the PID's reference block when it reads y_ref
        block = open_controller_fmu(name, fmu_options or ControllerFmuOptions(),
                                    scenario.base_step)
        return [_pid_reference(scenario, block.period), block] if "y_ref" in block.inputs \
            else [block]
    if fmu_options is not None and fmu_options.given:
        raise ScenarioError(f"--ctrl-map, --ctrl-period and --ctrl-param are for a controller "
                            f"FMU (--ctrl path/to/controller.fmu), not for '{name}'")
    check_controller_name(name)
    if name == "none":
        return [OpenLoop(scenario.open_loop)]
    if name in ("pid", "reference"):
        return [_pid_reference(scenario), Pid(scenario.pid)][:2 if name == "pid" else 1]
    check_mpc_inherited(scenario)
    settings = scenario.mpc_settings
    if name != "mpc" and not scenario.lead.enabled:
        raise ScenarioError(
            f"{scenario.source}: controller '{name}' overtakes a lead car but the scenario has "
            "none: set lead.enabled = true or use the controller 'mpc'"
        )
    try:
        return [make_mpc(name, settings)]
    except ScenarioError as error:
        raise ScenarioError(f"{scenario.source}: {error}") from None


def _pid_reference(scenario: Scenario, period: float | None = None) -> DiscreteBlock:
    period = scenario.pid.call_period if period is None else period
    if not scenario.lead.enabled:
        return LaneReference(scenario.reference.y, period)
    x_s = greibe_distance(scenario.ego_speed, scenario.road.friction)
    return OvertakeReference(scenario.reference.y, scenario.reference.passing_y, x_s, period)
