"""The golden cases: the 12 s overtake under every controller, FMU (FMI 2 and 3) and twin,
plus the Model Exchange paths, the dynamic plant and the lane change."""

from __future__ import annotations

import numpy as np

import testbench

CONTROLLERS = ["pid", "none", "mpc", "mpc-elliptical", "mpc-mixed-integer", "mpc-straight",
               "mpc-sloped"]
PLANTS = {
    "fmi3": ["plant.implementation=\"fmu\"", "plant.fmi_version=3"],
    "fmi2": ["plant.implementation=\"fmu\"", "plant.fmi_version=2"],
    "twin": ["plant.implementation=\"python\""],
}

CASES: dict[str, tuple[str, str, str, list[str]]] = {}
for _ctrl in CONTROLLERS:
    for _plant, _sets in PLANTS.items():
        CASES[f"overtake/{_ctrl}/{_plant}"] = ("kinematic-bicycle", _ctrl, "overtake", _sets)
CASES["overtake/pid/me-rk4"] = ("kinematic-bicycle", "pid", "overtake",
                                ["plant.interface=\"me\"", "plant.solver=\"rk4\""])
CASES["overtake/mpc-sloped/me-cvode"] = ("kinematic-bicycle", "mpc-sloped", "overtake",
                                         ["plant.interface=\"me\"", "plant.solver=\"cvode\""])
for _plant in ("fmi3", "twin"):
    CASES[f"overtake/mpc-sloped/dynamic-{_plant}"] = (
        "dynamic-single-track", "mpc-sloped", "overtake", PLANTS[_plant])
CASES["overtake/pid/actuator"] = ("kinematic-bicycle", "pid", "overtake",
                                  ["plant.actuator.tau=0.1", "plant.actuator.rate_max=0.5"])
CASES["overtake/mpc-straight/faults"] = ("kinematic-bicycle", "mpc-straight", "overtake",
                                         ["latency=0.05"])
for _ctrl in ("pid", "mpc"):
    CASES[f"lane-change/{_ctrl}/fmi3"] = ("kinematic-bicycle", _ctrl, "lane-change", [])


def run_case(name: str) -> dict[str, np.ndarray]:
    """Every signal and every block's scalar diagnostics of one case."""
    plant, ctrl, scenario, sets = CASES[name]
    result = testbench.run(plant, ctrl, scenario, overrides=sets, record=False)
    if not result.ok:
        raise RuntimeError(f"{name}: {result.failure}")
    out = {f"signal/{k}": np.asarray(v, dtype=float) for k, v in result.signals.items()}
    for block, record in result.blocks.items():
        out[f"block/{block}/times"] = np.asarray(record.times, dtype=float)
        for key, values in record.scalars.items():
            if "time" in key:
                continue  # wall-clock figures (step_time, ...) are not behaviour
            out[f"block/{block}/{key}"] = np.asarray(values, dtype=float)
    return out
