"""The MPC family of the reference study (paper section IV), as discrete-time blocks.

``make_mpc(name, settings)`` builds one controller; every formulation shares the OCP of
``controllers.mpc.ocp`` (eq. (10) prediction, eq. (15) cost, eq. (14)/(25) limits) and
differs only in the keep-out constraint around the lead car:

- ``mpc``: no lead car, the lane change of Figs. 8/9 (a QP);
- ``mpc-elliptical``: eq. (17), an NLP (sequential convex programming over DAQP QPs);
- ``mpc-mixed-integer``: eqs. (18)-(22), a big-M MIQP solved exactly as one QP;
- ``mpc-straight`` / ``mpc-sloped``: eqs. (23)-(24) with a 90-degree / sloped edge (QPs).

``mpc.solver`` picks who solves each call: DAQP (default, the formulations above), or
through CasADi ipopt (any formulation but the mixed-integer one) or bonmin (the
mixed-integer MIQP with real binaries), on the uncondensed problem
(``controllers.mpc.casadi_solvers``), built once or, with ``mpc.rebuild``, at every call.

The settings (``controllers.mpc.settings``) load without the solver, so a scenario can be
checked without DAQP; the formulations load when ``make_mpc`` first builds one.
"""

from __future__ import annotations

from controllers.mpc.settings import (DynamicSettings, EllipticalSettings,
                                      MixedIntegerSettings, MpcSettings, OcpSettings)
from controllers.safety import greibe_distance
from testbench.core.blocks import DiscreteBlock
from testbench.core.errors import ScenarioError

FORMULATIONS = ("mpc", "mpc-elliptical", "mpc-mixed-integer", "mpc-straight", "mpc-sloped")

SETTINGS: dict[str, type[OcpSettings]] = {
    "mpc": OcpSettings,
    "mpc-elliptical": EllipticalSettings,
    "mpc-mixed-integer": MixedIntegerSettings,
    "mpc-straight": DynamicSettings,
    "mpc-sloped": DynamicSettings,
}
"""The settings each formulation takes (the fields of ``MpcSettings`` it uses)."""

__all__ = ["FORMULATIONS", "SETTINGS", "DynamicSettings", "EllipticalSettings",
           "MixedIntegerSettings", "MpcSettings", "OcpSettings", "greibe_distance", "make_mpc"]


def make_mpc(name: str, settings: MpcSettings | None = None) -> DiscreteBlock:
    """Build the controller ``name`` (one of FORMULATIONS); ScenarioError on bad input.

    ``settings`` is the whole ``[mpc]`` table (every formulation's keys, all checked); the
    controller gets its own part of it.
    """
    if settings is None:
        settings = MpcSettings()
    if not isinstance(settings, MpcSettings):
        raise ScenarioError(f"mpc settings: expected MpcSettings, got {type(settings).__name__}")
    settings.validate()
    if name not in SETTINGS:
        raise ScenarioError(f"controller {name!r} is not an MPC formulation: use one of "
                            f"{', '.join(FORMULATIONS)}")
    if settings.solver != "daqp":
        return _make_casadi_mpc(name, settings)
    own = settings.for_class(SETTINGS[name])
    # The formulations import DAQP: deferred so that reading the settings does not load it,
    # and only the one built is imported.
    if name == "mpc":
        from controllers.mpc.lane_change import LaneChangeMpc

        return LaneChangeMpc(name, own)
    if name == "mpc-elliptical":
        from controllers.mpc.elliptical import EllipticalMpc

        return EllipticalMpc(name, own)
    if name == "mpc-mixed-integer":
        from controllers.mpc.mixed_integer import MixedIntegerMpc

        return MixedIntegerMpc(name, own)
    from controllers.mpc.dynamic import DynamicMpc

    return DynamicMpc(name, own, slope_deg=90.0 if name == "mpc-straight" else own.slope_deg)


SOLVER_FORMULATIONS = {
    "ipopt": ("mpc", "mpc-elliptical", "mpc-straight", "mpc-sloped"),
    "bonmin": ("mpc-mixed-integer",),
}
"""Which formulations each CasADi solver takes: ipopt would relax the binaries, and bonmin
on a problem without integers is only ipopt."""


def _make_casadi_mpc(name: str, settings: MpcSettings) -> DiscreteBlock:
    """The formulation ``name`` solved by ipopt or bonmin (CasADi loads only here)."""
    solver = settings.solver
    if name not in SOLVER_FORMULATIONS[solver]:
        other = "bonmin" if solver == "ipopt" else "ipopt"
        raise ScenarioError(
            f"mpc setting solver = {solver!r} does not solve {name}: use solver = 'daqp' or "
            f"{other!r}" + (" (ipopt would relax the binaries)" if name == "mpc-mixed-integer" else ""))
    from controllers.mpc.casadi_solvers import CasadiMpc

    slope = 90.0 if name == "mpc-straight" else settings.slope_deg
    return CasadiMpc(name, settings, name, slope_deg=slope)
