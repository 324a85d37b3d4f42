"""The validated vehicle models of commonroad-vehicle-models as Python plants.

Three plants wrap the package's right-hand sides (``vehiclemodels``, Althoff and
Wuersching, "CommonRoad: Vehicle Models", 2020) with its vehicle parameter sets
(``parameters_vehicle1..4``: 1 Ford Escort, 2 BMW 320i, 3 VW Vanagon, 4 a truck with only
kinematic parameters):

================  ===========================  ==========================================
registry name     model                        (x, y) and outputs
================  ===========================  ==========================================
commonroad-ks     ``vehicle_dynamics_ks``      rear axle; x, y, theta, r, v, delta_wheel
commonroad-st     ``vehicle_dynamics_st``      centre of gravity; + beta, ay
commonroad-mb     ``vehicle_dynamics_mb``      centre of gravity; + beta, ay, roll
================  ===========================  ==========================================

``theta`` is the yaw angle in every model. Their inputs are the steering *velocity* and the
longitudinal acceleration; the testbench's input is the wheel angle ``delta``. So each plant
has a stiff steering servo: steering velocity = (delta - delta_wheel) / steer_time_constant,
clipped to the vehicle's steering-rate limits (the model also stops at its angle limits),
and ``delta_wheel`` (the model's steering state) is an output. The study keeps the speed
constant: ks and st get zero acceleration, which holds v exactly; the multi-body model has
tyre drag and slip, so it gets a proportional speed hold ``speed_gain * (v - v_x)`` (an
acceleration, converted to wheel torques by the model) instead.

Each ``do_step`` takes n = ceil(dt / integration_step - 1e-9) classic RK4 substeps, with
delta held (the bicycle's rule). The state orders are the package's: ks
[x, y, delta, v, psi]; st [x, y, delta, v, psi, r, beta]; mb the 29 states of ``init_mb``.
The single-track (and multi-body) model switches itself to a kinematic model about the
centre of gravity below |v| = 0.1 m/s; between 0.1 and about 1 m/s its tyre equations
(which divide by v) are stiff: use commonroad-ks for slow runs.

The single-track model's tyres are linear: F = mu * C_S * Fz * alpha with C_S =
-p_ky1 / p_dy1 (no saturation), its mu is p_dy1 = 1.0489. The parameter ``mu`` sets
p_dy1 := mu and scales p_ky1 (and for the multi-body model's magic formula also p_dx1,
p_kx1) by mu / 1.0489, so the tyre's shape B stays and its peak force and stiffness scale
with mu: the convention of the st model, and the one models/dynamic_single_track follows.

``vehiclemodels`` is imported when a plant is built, not with this module.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from models.stepping import check_step, substeps
from testbench.core.errors import RunError, ScenarioError
from testbench.core.suggest import unknown_parameters

VEHICLES = {1: "Ford Escort", 2: "BMW 320i", 3: "VW Vanagon", 4: "semi-trailer truck"}
TYRE_MU = 1.0489
"""p_dy1 of the package's tyre set: the friction coefficient its models use by default."""


@dataclass(frozen=True)
class CommonRoadParameters:
    """Settings of a commonroad plant; each model takes the fields in its ``PARAMETERS``."""

    vehicle: float = 2.0
    """Parameter set 1-4 (1 Ford Escort, 2 BMW 320i, 3 VW Vanagon, 4 truck: ks only)."""
    v: float = 30.0
    """Initial (and held) speed (m/s)."""
    x0: float = 0.0
    """Initial x of the reference point (m)."""
    y0: float = 2.5
    """Initial y of the reference point (m): the centre of the right lane."""
    psi0: float = 0.0
    """Initial yaw angle (rad)."""
    mu: float = TYRE_MU
    """Tyre-road friction coefficient (st, mb): scales the tyres' peak force and stiffness."""
    steer_time_constant: float = 0.01
    """Time constant of the steering servo (s): small, so delta_wheel follows delta closely."""
    speed_gain: float = 1.0
    """Speed hold of the multi-body model (1/s): acceleration = speed_gain * (v - v_x)."""
    integration_step: float = 0.001
    """Largest RK4 step (s); a step dt takes ceil(dt / integration_step - 1e-9) substeps."""
    fail_at_time: float = -1.0
    """Test only: ``do_step`` from t >= fail_at_time fails (negative: never)."""


class CommonRoadPlant:
    """A commonroad model as a Plant with input ``delta``; subclasses pick the model."""

    MODEL = ""
    """Registry name."""
    PARAMETERS: tuple[str, ...] = ()
    VEHICLES: tuple[int, ...] = (1, 2, 3)
    inputs: tuple[str, ...] = ("delta",)
    outputs: tuple[str, ...] = ()

    def __init__(self, parameters: Mapping[str, float] | None = None, period: float = 0.01,
                 name: str = "plant") -> None:
        self.name = name
        self.period = period
        where = f"{name} ({self.MODEL})"
        values = dict(parameters or {})
        problem = unknown_parameters(values, self.PARAMETERS, where)
        if problem:
            raise ScenarioError(problem)
        self.params = CommonRoadParameters(**{k: float(v) for k, v in values.items()})
        self._check(where)
        self.vehicle = _vehicle_parameters(int(self.params.vehicle), self.params.mu)
        self._rhs = self._make_rhs()
        self.reset()

    @classmethod
    def from_parameters(cls, parameters: Mapping[str, float] | None, period: float,
                        name: str) -> CommonRoadPlant:
        """The constructor the model registry calls."""
        return cls(parameters, period, name)

    @property
    def parameters(self) -> dict[str, float]:
        return {k: v for k, v in asdict(self.params).items() if k in self.PARAMETERS}

    def _check(self, where: str) -> None:
        p = self.params
        if p.vehicle not in self.VEHICLES:
            sets = ", ".join(f"{i} ({VEHICLES[i]})" for i in self.VEHICLES)
            extra = ("; vehicle 4 has only kinematic parameters: use commonroad-ks"
                     if p.vehicle == 4 else "")
            raise ScenarioError(f"{where}: parameter vehicle = {p.vehicle:g}: use one of "
                                f"{sets}{extra}")
        for name in ("v", "x0", "y0", "psi0"):
            if not math.isfinite(getattr(p, name)):
                raise ScenarioError(f"{where}: parameter {name} must be finite, "
                                    f"got {getattr(p, name)}")
        for name in ("mu", "steer_time_constant", "integration_step"):
            value = getattr(p, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ScenarioError(f"{where}: parameter {name} must be finite and > 0, "
                                    f"got {value}")
        if not (math.isfinite(p.speed_gain) and p.speed_gain >= 0.0):
            raise ScenarioError(f"{where}: parameter speed_gain must be finite and >= 0, "
                                f"got {p.speed_gain}")
        if p.integration_step > 2.5 * p.steer_time_constant:
            raise ScenarioError(f"{where}: integration_step = {p.integration_step:g} s is too "
                                f"long for steer_time_constant = {p.steer_time_constant:g} s "
                                f"(RK4 would be unstable): use at most 2.5 x the time constant")
        if math.isnan(p.fail_at_time):
            raise ScenarioError(f"{where}: parameter fail_at_time must not be NaN")

    # -- the model: initial state, right-hand side, outputs (per subclass) --

    def _initial_state(self) -> list[float]:
        raise NotImplementedError

    def _dynamics(self) -> Callable[[list[float], list[float], Any], list[float]]:
        raise NotImplementedError

    def _outputs(self, state: list[float], derivative: list[float]) -> tuple[float, ...]:
        raise NotImplementedError

    def _acceleration(self, state: list[float]) -> float:
        """Longitudinal acceleration input: zero (ks, st hold their speed exactly)."""
        return 0.0

    def _make_rhs(self) -> Callable[[list[float], float], list[float]]:
        """f(state, delta_cmd): the model with the steering servo in front of it."""
        dynamics = self._dynamics()
        p = self.vehicle
        tau = self.params.steer_time_constant
        rate_min, rate_max = p.steering.v_min, p.steering.v_max
        accel = self._acceleration

        def rhs(state: list[float], delta_cmd: float) -> list[float]:
            rate = (delta_cmd - state[2]) / tau
            rate = rate_min if rate < rate_min else rate_max if rate > rate_max else rate
            return dynamics(list(state), [rate, accel(state)], p)

        return rhs

    # -- the Plant protocol --

    def reset(self) -> None:
        self.state = self._initial_state()
        self.delta = 0.0
        self.time = 0.0
        self._out = self._outputs(self.state, self._rhs(self.state, 0.0))

    def set_inputs(self, values: np.ndarray) -> None:
        self.delta = float(values[0])

    def do_step(self, t: float, dt: float) -> None:
        check_step(self.name, t, dt, self.params.fail_at_time)
        h = self.params.integration_step
        n = substeps(self.name, t, dt, h)
        hs = dt / n
        half = 0.5 * hs
        sixth = hs / 6.0
        rhs, u = self._rhs, self.delta
        s = self.state
        try:
            for _ in range(n):
                k1 = rhs(s, u)
                k2 = rhs([a + half * b for a, b in zip(s, k1)], u)
                k3 = rhs([a + half * b for a, b in zip(s, k2)], u)
                k4 = rhs([a + hs * b for a, b in zip(s, k3)], u)
                s = [a + sixth * (b1 + 2.0 * b2 + 2.0 * b3 + b4)
                     for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)]
            out = self._outputs(s, rhs(s, u))
        except (ArithmeticError, ValueError) as error:  # overflow, math domain, 1/0
            raise RunError(f"{self.name}: step failed at t = {t:.6g} s: the {self.MODEL} model "
                           f"failed ({error}) at delta={u:g}") from None
        if not all(math.isfinite(v) for v in s):
            raise RunError(f"{self.name}: step failed at t = {t:.6g} s: state became non-finite "
                           f"(delta={u:g})")
        self.state = s
        self._out = out
        self.time = t + dt

    def get_outputs(self) -> np.ndarray:
        return np.array(self._out)

    def close(self) -> None:
        """Nothing to release."""


class CommonRoadKS(CommonRoadPlant):
    """Kinematic single-track model, reference point the rear axle (vehicle 1-4)."""

    MODEL = "commonroad-ks"
    PARAMETERS = ("vehicle", "v", "x0", "y0", "psi0", "steer_time_constant",
                  "integration_step", "fail_at_time")
    VEHICLES = (1, 2, 3, 4)
    outputs = ("x", "y", "theta", "r", "v", "delta_wheel")

    def _initial_state(self) -> list[float]:
        p = self.params
        return [p.x0, p.y0, 0.0, p.v, p.psi0]

    def _dynamics(self):
        from vehiclemodels.vehicle_dynamics_ks import vehicle_dynamics_ks

        return vehicle_dynamics_ks

    def _outputs(self, state, derivative):
        x, y, delta, v, psi = state
        return (x, y, psi, derivative[4], v, delta)


class CommonRoadST(CommonRoadPlant):
    """Single-track model with linear tyres, reference point the centre of gravity."""

    MODEL = "commonroad-st"
    PARAMETERS = ("vehicle", "v", "x0", "y0", "psi0", "mu", "steer_time_constant",
                  "integration_step", "fail_at_time")
    outputs = ("x", "y", "theta", "beta", "r", "ay", "v", "delta_wheel")

    def _initial_state(self) -> list[float]:
        p = self.params
        return [p.x0, p.y0, 0.0, p.v, p.psi0, 0.0, 0.0]

    def _dynamics(self):
        from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st

        return vehicle_dynamics_st

    def _outputs(self, state, derivative):
        x, y, delta, v, psi, r, beta = state
        return (x, y, psi, beta, r, v * (derivative[6] + r), v, delta)


class CommonRoadMB(CommonRoadPlant):
    """Multi-body model (29 states: roll, pitch, suspension, wheel spin, magic-formula tyres)."""

    MODEL = "commonroad-mb"
    PARAMETERS = ("vehicle", "v", "x0", "y0", "psi0", "mu", "steer_time_constant",
                  "speed_gain", "integration_step", "fail_at_time")
    outputs = ("x", "y", "theta", "beta", "r", "ay", "v", "delta_wheel", "roll")

    def _initial_state(self) -> list[float]:
        from vehiclemodels.init_mb import init_mb

        p = self.params
        return [float(s) for s in init_mb([p.x0, p.y0, 0.0, p.v, p.psi0, 0.0, 0.0],
                                          self.vehicle)]

    def _dynamics(self):
        from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb

        return vehicle_dynamics_mb

    def _acceleration(self, state: list[float]) -> float:
        return self.params.speed_gain * (self.params.v - state[3])

    def _outputs(self, state, derivative):
        vx, vy = state[3], state[10]
        return (state[0], state[1], state[4], math.atan2(vy, vx), state[5],
                derivative[10] + state[5] * vx, math.hypot(vx, vy), state[2], state[6])


def _vehicle_parameters(vehicle: int, mu: float) -> Any:
    """The package's parameter set ``vehicle`` with its tyre friction set to ``mu``."""
    from vehiclemodels.vehicle_parameters import setup_vehicle_parameters

    p = setup_vehicle_parameters(vehicle_id=vehicle)  # a fresh object on every call
    scale = mu / p.tire.p_dy1
    p.tire.p_dy1 = mu
    p.tire.p_ky1 = p.tire.p_ky1 * scale
    p.tire.p_dx1 = p.tire.p_dx1 * scale
    p.tire.p_kx1 = p.tire.p_kx1 * scale
    return p


def parameter_defaults(plant: type[CommonRoadPlant]) -> dict[str, float]:
    """The defaults of the fields a model takes, for ``testbench list`` and the registry."""
    defaults = {f.name: f.default for f in fields(CommonRoadParameters)}
    return {k: float(defaults[k]) for k in plant.PARAMETERS}


__all__ = ["CommonRoadKS", "CommonRoadMB", "CommonRoadParameters", "CommonRoadPlant",
           "CommonRoadST", "VEHICLES", "parameter_defaults"]
