"""The kernel: what a block, a plant, an observer or a fault is, and the errors and tables
they share. It imports nothing else of the project (nor fmpy, daqp or rerun): this is the
API a user's own controller or plant is written against.
"""

from testbench.core.blocks import Diagnostics, DiscreteBlock, Manipulator, Plant
from testbench.core.errors import ModelError, RunError, ScenarioError, TestbenchError
from testbench.core.observers import Geometry, Observer, RunInfo
from testbench.core.tables import fill_dataclass
from testbench.core.timebase import TimeBase
from testbench.core.vehicle import STUDY_SPEED, STUDY_VEHICLE, VehicleGeometry

__all__ = [
    "Diagnostics", "DiscreteBlock", "Geometry", "Manipulator", "ModelError", "Observer",
    "Plant", "RunError", "RunInfo", "STUDY_SPEED", "STUDY_VEHICLE", "ScenarioError",
    "TestbenchError", "TimeBase", "VehicleGeometry", "fill_dataclass",
]
