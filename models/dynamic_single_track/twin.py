"""Pure-Python twin of the dynamic single-track FMU (model.c), for runs without a C compiler.

It must stay identical to ``model_do_step`` in model.c, operation by operation: both use
IEEE doubles and the C library's sin/cos/tan/atan (Python's ``math`` calls libm), and the
FMU is compiled with ``-ffp-contract=off``, so FMU and twin agree to rounding. Do not use
numpy here: its vectorised functions may round differently from libm.

The equations are in model.h. ``theta`` is the yaw angle psi of the body; the car moves
along theta + beta, so with slip the heading the controllers see is not the direction of
travel. (x, y) is the centre of gravity, not the rear axle as in the kinematic bicycle.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields

import numpy as np

from models.stepping import check_step, substeps
from testbench.core.errors import RunError, ScenarioError
from testbench.core.suggest import unknown_parameters



@dataclass(frozen=True)
class DynamicSingleTrackParameters:
    """Parameters of the model and its integrator.

    Vehicle defaults are commonroad-vehicle-models' parameter set 2 (a BMW 320i, from the
    US DOT vehicle dynamics data; Althoff and Wuersching, "CommonRoad: Vehicle Models",
    2020, parameters_vehicle2.yaml). The tyre is the lateral magic formula of the same
    package's tyre set (parameters_tire.yaml, from the ADAMS handbook) with camber and
    shifts dropped: C = p_cy1, E = p_ey1, B = -p_ky1 / (p_dy1 * p_cy1). Then B * C equals the
    normalised cornering stiffness C_S = -p_ky1 / p_dy1 = 20.9 /rad of its single-track
    model, so the two models share their linear range exactly (tests/test_commonroad.py).
    """

    v: float = 30.0
    """Constant speed of the centre of gravity (m/s)."""
    m: float = 1093.2952334674046
    """Vehicle mass (kg)."""
    Iz: float = 1791.5995300122856  # noqa: N815 - the usual symbol
    """Yaw moment of inertia (kg m^2)."""
    lf: float = 1.1561957064
    """Centre of gravity to front axle (m)."""
    lr: float = 1.4227170936
    """Centre of gravity to rear axle (m)."""
    B: float = 15.47203946601051  # noqa: N815
    """Pacejka stiffness factor (1/rad); the axle cornering stiffness is B * C * mu * Fz."""
    C: float = 1.3507  # noqa: N815
    """Pacejka shape factor; > 1 makes the force fall from its peak beyond ~8.6 deg of slip."""
    E: float = -0.0074722  # noqa: N815
    """Pacejka curvature factor."""
    mu: float = 1.0
    """Tyre-road friction coefficient: the peak axle force is mu * Fz (about 0.3 on snow)."""
    g: float = 9.81
    """Gravitational acceleration (m/s^2), as in commonroad-vehicle-models."""
    x0: float = 0.0
    """Initial x (m)."""
    y0: float = 2.5
    """Initial y (m): the centre of the right lane."""
    psi0: float = 0.0
    """Initial yaw angle (rad)."""
    v_kinematic: float = 1.0
    """Below this speed (or reversing) the kinematic model about the centre of gravity
    replaces the tyre equations, which divide by v and grow stiff as v -> 0 (m/s): RK4 needs
    v > 74 m/s times the integration step (model.h), 0.07 m/s at the default 1 ms."""
    integration_step: float = 0.001
    """Largest RK4 step (s); a step dt takes ceil(dt / integration_step - 1e-9) equal substeps."""
    fail_at_time: float = -1.0
    """Test only: ``do_step`` from t >= fail_at_time fails (negative: never)."""

    @classmethod
    def from_mapping(cls, values: Mapping[str, float] | None,
                     where: str = "dynamic-single-track") -> DynamicSingleTrackParameters:
        """Defaults overridden by ``values``; unknown names and bad values raise ScenarioError."""
        values = dict(values or {})
        problem = unknown_parameters(values, [f.name for f in fields(cls)], where)
        if problem:
            raise ScenarioError(problem)
        params = cls(**{k: float(v) for k, v in values.items()})
        params.check(where)
        return params

    def check(self, where: str) -> None:
        """The same checks as the FMU's exitInitializationMode."""
        for name in ("v", "E", "x0", "y0", "psi0"):
            if not math.isfinite(getattr(self, name)):
                raise ScenarioError(f"{where}: parameter {name} must be finite, "
                                    f"got {getattr(self, name)}")
        for name in ("m", "Iz", "lf", "lr", "B", "C", "g", "integration_step"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ScenarioError(f"{where}: parameter {name} must be finite and > 0, "
                                    f"got {value}")
        if not (math.isfinite(self.mu) and self.mu >= 0.0):
            raise ScenarioError(f"{where}: parameter mu must be finite and >= 0, got {self.mu}")
        if not (math.isfinite(self.v_kinematic) and self.v_kinematic >= 0.0):
            raise ScenarioError(f"{where}: parameter v_kinematic must be finite and >= 0, "
                                f"got {self.v_kinematic}")
        if self.v == 0.0 and self.v_kinematic == 0.0:
            raise ScenarioError(f"{where}: parameter v = 0 with v_kinematic = 0: the tyre "
                                f"equations divide by v; use v_kinematic > 0 (the kinematic "
                                f"model below it)")
        if math.isnan(self.fail_at_time):
            raise ScenarioError(f"{where}: parameter fail_at_time must not be NaN")

    @property
    def kinematic(self) -> bool:
        """Whether the run uses the kinematic branch (v is fixed, so for the whole run)."""
        return not self.v >= self.v_kinematic


class DynamicSingleTrack:
    """The dynamic single-track model as a Plant: input ``delta``; outputs ``x``, ``y``,
    ``theta`` (the yaw angle), ``beta``, ``r``, ``ay``."""

    inputs: tuple[str, ...] = ("delta",)
    outputs: tuple[str, ...] = ("x", "y", "theta", "beta", "r", "ay")

    def __init__(self, parameters: Mapping[str, float] | None = None, period: float = 0.01,
                 name: str = "plant") -> None:
        self.name = name
        self.period = period
        self.params = DynamicSingleTrackParameters.from_mapping(
            parameters, f"{name} (dynamic-single-track)")
        self.reset()

    @classmethod
    def from_parameters(cls, parameters: Mapping[str, float] | None, period: float,
                        name: str) -> DynamicSingleTrack:
        """The constructor the model registry calls."""
        return cls(parameters, period, name)

    @property
    def parameters(self) -> dict[str, float]:
        return asdict(self.params)

    def reset(self) -> None:
        p = self.params
        self.state = (p.x0, p.y0, p.psi0, 0.0, 0.0)
        self.ay = 0.0
        self.delta = 0.0
        self.time = 0.0

    def set_inputs(self, values: np.ndarray) -> None:
        self.delta = float(values[0])

    def do_step(self, t: float, dt: float) -> None:
        check_step(self.name, t, dt, self.params.fail_at_time)
        state, ay = self._advance(self.state, self.delta, t, dt)
        if not all(math.isfinite(s) for s in (*state, ay)):
            x, y, psi, beta, r = state
            raise RunError(f"{self.name}: step failed at t = {t:.6g} s: state became "
                           f"non-finite (x={x:g}, y={y:g}, theta={psi:g}, beta={beta:g}, "
                           f"r={r:g}, delta={self.delta:g})")
        self.state, self.ay = state, ay
        self.time = t + dt

    def _advance(self, state: tuple[float, ...], delta: float, t: float, dt: float
                 ) -> tuple[tuple[float, ...], float]:
        """One communication step: n equal classic RK4 substeps (mirror of model_do_step)."""
        p = self.params
        h = p.integration_step
        n = substeps(self.name, t, dt, h)
        hs = dt / n
        half = 0.5 * hs
        sixth = hs / 6.0
        v, m, iz, lf, lr = p.v, p.m, p.Iz, p.lf, p.lr
        b, c, e = p.B, p.C, p.E
        wheelbase = lf + lr
        d_f = p.mu * (m * p.g * lr / wheelbase)
        d_r = p.mu * (m * p.g * lf / wheelbase)
        x, y, psi, beta, r = state
        cos, sin, atan = math.cos, math.sin, math.atan

        if p.kinematic:
            tan_delta = math.tan(delta)
            beta = atan(lr / wheelbase * tan_delta)
            r = v * cos(beta) * tan_delta / wheelbase
            for _ in range(n):
                k1x = v * cos(psi + beta)
                k1y = v * sin(psi + beta)
                th = psi + half * r
                k2x = v * cos(th + beta)
                k2y = v * sin(th + beta)
                k3x = k2x
                k3y = k2y
                th = psi + hs * r
                k4x = v * cos(th + beta)
                k4y = v * sin(th + beta)
                x = x + sixth * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
                y = y + sixth * (k1y + 2.0 * k2y + 2.0 * k3y + k4y)
                psi = psi + hs * r
            return (x, y, psi, beta, r), v * r

        def forces(beta: float, r: float) -> tuple[float, float]:
            """Axle lateral forces (mirror of forces() and tyre() in model.c)."""
            alpha_f = delta - beta - lf * r / v
            alpha_r = lr * r / v - beta
            ba = b * alpha_f
            f_f = d_f * sin(c * atan(ba - e * (ba - atan(ba))))
            ba = b * alpha_r
            f_r = d_r * sin(c * atan(ba - e * (ba - atan(ba))))
            return f_f, f_r

        def rhs(psi: float, beta: float, r: float) -> tuple[float, float, float, float, float]:
            """d(x, y, psi, beta, r)/dt (mirror of rhs() in model.c)."""
            f_f, f_r = forces(beta, r)
            return (v * cos(psi + beta), v * sin(psi + beta), r,
                    (f_f + f_r) / (m * v) - r, (lf * f_f - lr * f_r) / iz)

        for _ in range(n):
            k1 = rhs(psi, beta, r)
            k2 = rhs(psi + half * k1[2], beta + half * k1[3], r + half * k1[4])
            k3 = rhs(psi + half * k2[2], beta + half * k2[3], r + half * k2[4])
            k4 = rhs(psi + hs * k3[2], beta + hs * k3[3], r + hs * k3[4])
            x = x + sixth * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0])
            y = y + sixth * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1])
            psi = psi + sixth * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2])
            beta = beta + sixth * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3])
            r = r + sixth * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4])
        f_f, f_r = forces(beta, r)
        return (x, y, psi, beta, r), (f_f + f_r) / m

    def get_outputs(self) -> np.ndarray:
        return np.array((*self.state, self.ay))

    def close(self) -> None:
        """Nothing to release."""
