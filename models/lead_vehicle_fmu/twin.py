"""The lead vehicle FMU's Python twin: ``models.lead_vehicle.LeadVehicle`` itself.

model.c computes lead_x = x0 + v (t + dt) after each step, the expression of
``LeadVehicle._at``; without manoeuvres the two agree bit for bit, so there is one Python
implementation, not two that could drift apart.
"""

from models.lead_vehicle import LeadVehicle

__all__ = ["LeadVehicle"]
