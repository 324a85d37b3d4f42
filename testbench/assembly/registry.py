"""Names a user can type: the built-in controllers, your own, and how each becomes blocks.

``--ctrl`` names a built-in controller (``CONTROLLERS``), a class of your own as
``path/to/file.py:ClassName`` or ``package.module:ClassName``, or the name of an entry point
of the group ``testbench.controllers`` of an installed package. ``make_blocks`` is the one
dispatch from a name to the blocks of a run; ``user_blocks.py`` builds your own.
"""

from __future__ import annotations

from controllers.open_loop import OpenLoop
from controllers.pid import Pid
from controllers.reference import LaneReference, OvertakeReference
from controllers.safety import greibe_distance
from testbench.assembly.user_blocks import (controller_class, controller_tables, installed,
                                            user_blocks)
from testbench.assembly.user_code import is_class_spec
from testbench.core.blocks import DiscreteBlock
from testbench.core.errors import ScenarioError
from testbench.config.scenario import Scenario, check_mpc_inherited
from testbench.fmi.controller_block import (ControllerFmuOptions, is_controller_fmu,
                                            open_controller_fmu)

CONTROLLER_FMU_TABLE = "controller_fmu"
"""The scenario table of a controller FMU's map, period and parameters."""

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


def controller_kind(name: str) -> str | None:
    """What ``name`` names: ``"builtin"``, ``"fmu"`` (a controller FMU), ``"user"`` (a class
    of yours: a file, a module or an installed entry point), or ``None`` (nothing). The one dispatch on a controller
    name: ``make_blocks``, ``own_tables`` and ``check_controller_name`` follow it."""
    if name in CONTROLLERS:
        return "builtin"
    if is_controller_fmu(name):
        return "fmu"
    if is_class_spec(name) or name in installed():
        return "user"
    return None


def check_controller_name(name: str) -> None:
    """Raise the one-line error for a name no controller has (your own class is loaded)."""
    kind = controller_kind(name)
    if kind == "user":
        controller_class(name)
    elif name.endswith(".py"):
        raise ScenarioError(f"controller {name!r}: name the class in it too, as "
                            f"{name}:ClassName")
    elif kind is None:
        import difflib  # for the error's hint only

        names = [*CONTROLLERS, *installed()]
        hint = difflib.get_close_matches(name, names, n=1)
        suggestion = f"did you mean '{hint[0]}'? " if hint else ""
        raise ScenarioError(
            f"unknown controller '{name}': {suggestion}(controllers: {', '.join(names)}; or "
            "your own as path/to/file.py:ClassName or package.module:ClassName)"
        )


def own_tables(name: str) -> dict[str, type]:
    """The scenario tables of controller ``name`` beside the scenario's own (see
    ``testbench.config.scenario.OwnTables``): a user controller's settings table, a
    controller FMU's ``[controller_fmu]`` (map, period, parameters)."""
    kind = controller_kind(name)
    if kind == "fmu":
        return {CONTROLLER_FMU_TABLE: ControllerFmuOptions}
    return controller_tables(name) if kind == "user" else {}


def make_blocks(name: str, scenario: Scenario,
                fmu_options: ControllerFmuOptions | None = None) -> list[DiscreteBlock]:
    """The discrete blocks of a run with controller ``name``; the controller comes last.
    ``fmu_options`` (map, period, parameters) are for a controller FMU (``name`` an .fmu)."""
    kind = controller_kind(name)
    if kind != "fmu" and fmu_options is not None and fmu_options.given:
        raise ScenarioError(f"--ctrl-map, --ctrl-period and --ctrl-param are for a controller "
                            f"FMU (--ctrl path/to/controller.fmu), not for '{name}'")
    if kind == "fmu":  # with the PID's reference block when it reads y_ref
        table = scenario.controller_settings.get(CONTROLLER_FMU_TABLE, ControllerFmuOptions())
        block = open_controller_fmu(name, (fmu_options or ControllerFmuOptions()).over(table),
                                    scenario.base_step)
        if "y_ref" in block.inputs:
            return [reference_block(scenario, block.period), block]
        return [block]
    if kind == "user":
        return user_blocks(name, scenario, lambda period: reference_block(scenario, period))
    if kind is None:
        check_controller_name(name)  # a name that names nothing: its one-line error
    return _builtin_blocks(name, scenario)


def _builtin_blocks(name: str, scenario: Scenario) -> list[DiscreteBlock]:
    if name == "none":
        return [OpenLoop(scenario.open_loop)]
    if name in ("pid", "reference"):
        blocks = [reference_block(scenario, scenario.pid.call_period), Pid(scenario.pid)]
        return blocks if name == "pid" else blocks[:1]
    check_mpc_inherited(scenario)
    settings = scenario.mpc_settings
    if name != "mpc" and not scenario.lead.enabled:
        raise ScenarioError(
            f"{scenario.source}: controller '{name}' overtakes a lead car but the scenario has "
            "none: set lead.enabled = true or use the controller 'mpc'"
        )
    from controllers.mpc import make_mpc  # its settings load only for an MPC run (issue 15)

    try:
        return [make_mpc(name, settings)]
    except ScenarioError as error:
        raise ScenarioError(f"{scenario.source}: {error}") from None


def reference_block(scenario: Scenario, period: float) -> DiscreteBlock:
    """The block that writes ``y_ref`` for a controller that reads it (the PID, your own,
    a controller FMU): the lane ``reference.y``, or with a lead car the overtake reference
    (``passing_y`` while the gap is below x_s)."""
    if not scenario.lead.enabled:
        return LaneReference(scenario.reference.y, period)
    x_s = greibe_distance(scenario.ego_speed, scenario.road.friction)
    return OvertakeReference(scenario.reference.y, scenario.reference.passing_y, x_s, period)
