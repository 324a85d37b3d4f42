"""The built-in models' registry (``models.BUILTIN_MODELS``) names each twin and its defaults
by module and imports them only when asked (issue 15: a run loads the model it runs, not
every twin). These tests hold what the lazy entries promise: each resolves to the classes
its model package defines, and the text ``testbench list`` prints says what those classes
say (written out in the registry so that listing it imports nothing)."""

from __future__ import annotations

import dataclasses
import inspect
import json
import os
import subprocess
import sys
from pathlib import Path

import models
from models import BUILTIN_MODELS
from models.commonroad import VEHICLES, CommonRoadKS, CommonRoadMB, CommonRoadST
from models.dynamic_single_track import DynamicSingleTrack, DynamicSingleTrackParameters
from models.kinematic_bicycle import BicycleParameters, KinematicBicycle
from models.lead_vehicle import LeadVehicle
from models.steering_actuator import SteeringActuatorParameters, SteeringActuatorTwin

ROOT = Path(__file__).resolve().parent.parent


def test_each_entry_is_its_packages_twin_with_that_twins_signals_and_defaults():
    expected = {
        "kinematic-bicycle": (KinematicBicycle, BicycleParameters()),
        "dynamic-single-track": (DynamicSingleTrack, DynamicSingleTrackParameters()),
        "steering-actuator": (SteeringActuatorTwin, SteeringActuatorParameters()),
    }
    for name, (twin, defaults) in expected.items():
        spec = BUILTIN_MODELS[name]
        assert spec.twin is twin
        assert (spec.inputs, spec.outputs) == (twin.inputs, twin.outputs)
        assert spec.parameters == {f.name: float(getattr(defaults, f.name))
                                   for f in dataclasses.fields(defaults)}
        assert spec.source_dir == Path(sys.modules[twin.__module__].__file__).parent
        assert (spec.source_dir / "model.c").is_file()
    for name in ("lead-vehicle", "lead-vehicle-fmu"):
        spec = BUILTIN_MODELS[name]
        assert spec.twin is LeadVehicle
        own = inspect.signature(LeadVehicle).parameters  # the twin's own defaults
        assert spec.parameters == {k: own[k].default for k in ("x0", "y0", "v")}
    assert (BUILTIN_MODELS["lead-vehicle-fmu"].source_dir / "model.c").is_file()


def test_the_listed_commonroad_lines_say_what_the_classes_say():
    for cls in (CommonRoadKS, CommonRoadST, CommonRoadMB):
        line = BUILTIN_MODELS[cls.MODEL].description
        assert f"vehicle sets {cls.VEHICLES[0]}-{cls.VEHICLES[-1]}," in line
        assert f"delta -> {', '.join(cls.outputs[:3])}, ..." in line
        assert all(v in VEHICLES for v in cls.VEHICLES)


def test_a_replaced_entry_keeps_its_lazy_twin():
    """tests/test_fmu_build.py points an entry at other sources with dataclasses.replace."""
    spec = dataclasses.replace(BUILTIN_MODELS["kinematic-bicycle"], source_dir=ROOT)
    assert spec.source_dir == ROOT and spec.twin is KinematicBicycle


def test_listing_the_models_imports_no_twin():
    code = ("import json, sys, models\n"
            "rows = [(n, s.description, s.has_fmu) for n, s in models.BUILTIN_MODELS.items()]\n"
            "print(json.dumps([len(rows), sorted(m for m in sys.modules "
            "if m.startswith('models.'))]))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, check=True)
    count, loaded = json.loads(out.stdout)
    assert count == len(models.BUILTIN_MODELS) and loaded == []
