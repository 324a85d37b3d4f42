"""``mpc``: the plain lane-change MPC of Figs. 8/9 (no lead car), one QP per call."""

from __future__ import annotations

from controllers.mpc.ocp import QpMpcBlock
from controllers.mpc.settings import OcpSettings


class LaneChangeMpc(QpMpcBlock):
    """Tracks y_ref under the limits that are set (Fig. 8/9: only |delta| <= pi/8)."""

    inputs = ("x", "y", "theta", "delta")
    uses_lead = False
    n_extra = 0
    settings: OcpSettings
