"""The MPC family of the reference study (paper section IV), as discrete-time blocks.

``make_mpc(name, settings)`` builds one controller; every formulation shares the OCP of
``controllers.mpc.ocp`` (eq. (10) prediction, eq. (15) cost, eq. (14)/(25) limits) and
differs only in the keep-out constraint around the lead car:

- ``mpc``: no lead car, the lane change of Figs. 8/9 (a QP);
- ``mpc-elliptical``: eq. (17), an NLP (sequential convex programming over DAQP QPs);
- ``mpc-mixed-integer``: eqs. (18)-(22), a big-M MIQP solved exactly as one QP;
- ``mpc-straight`` / ``mpc-sloped``: eqs. (23)-(24) with a 90-degree / sloped edge (QPs).
"""

from __future__ import annotations

from testbench.core.blocks import DiscreteBlock
from testbench.core.errors import ScenarioError

from controllers.mpc.dynamic import DynamicMpc
from controllers.mpc.elliptical import EllipticalMpc
from controllers.mpc.lane_change import LaneChangeMpc
from controllers.mpc.mixed_integer import MixedIntegerMpc
from controllers.mpc.ocp import MpcSettings, greibe_distance

FORMULATIONS = ("mpc", "mpc-elliptical", "mpc-mixed-integer", "mpc-straight", "mpc-sloped")

__all__ = ["FORMULATIONS", "MpcSettings", "greibe_distance", "make_mpc"]


def make_mpc(name: str, settings: MpcSettings | None = None) -> DiscreteBlock:
    """Build the controller ``name`` (one of FORMULATIONS); ScenarioError on bad input."""
    if settings is None:
        settings = MpcSettings()
    if not isinstance(settings, MpcSettings):
        raise ScenarioError(f"mpc settings: expected MpcSettings, got {type(settings).__name__}")
    settings.validate()
    if name == "mpc":
        return LaneChangeMpc(name, settings)
    if name == "mpc-elliptical":
        return EllipticalMpc(name, settings)
    if name == "mpc-mixed-integer":
        return MixedIntegerMpc(name, settings)
    if name == "mpc-straight":
        return DynamicMpc(name, settings, slope_deg=90.0)
    if name == "mpc-sloped":
        return DynamicMpc(name, settings, slope_deg=settings.slope_deg)
    raise ScenarioError(f"controller {name!r} is not an MPC formulation: use one of {', '.join(FORMULATIONS)}")
