"""The PID design on the loop the testbench runs: plant model, discretisation, PID solve, margins.

The paper tuned its PID with Simulink's PID Tuner on G(s) = (v^2/l)/s^2 (eq. 6). Its gains
give a phase margin of about 64 degrees in *continuous* time, the Tuner's default target of
60, but the PID runs at 0.1 s, and in that discrete loop they keep only about 24 degrees.
Here the same target is put on the loop the testbench actually runs:

- the plant is eq. (6) sampled with a zero-order hold at the PID's period (``control.c2d``),
  which is exact for the linearised bicycle because the block's output is held between calls;
- the controller is the z-domain equivalent of ``controllers.pid.Pid``: the integral is the
  forward sum ``Ts * sum_{j<=k} e_j`` (``Ts z/(z-1)``), the derivative the backward difference
  of the measurement (``(z-1)/(Ts z)``). The feedback path is the whole PID,
  C(z) = Kc + Ki Ts z/(z-1) + Kd (z-1)/(Ts z), so the loop L = C G and its margins are those of
  the standard form; the reference enters only through Kc + Ki Ts z/(z-1), so step responses
  are computed with that two-degree-of-freedom structure (``pid_state_space``).

Method (``tune_pid``): for a crossover w_c, Kc and Kd are solved in closed form so that
L(e^{j w_c Ts}) = 1 at -180 + PM degrees, with Ki = ratio * w_c * Kc (the integral zero two
decades below crossover by default: "a small Ki"). w_c is then chosen by a 1-D search that
minimises the ITAE of the linear reference step, among designs whose closed loop is stable,
whose gains are positive and whose linear steering for the scenario's step stays within the
steering limit (so the linear design is what the saturated plant sees).

python-control (and through it matplotlib) is imported inside the functions that use it, so
that importing this module, as the reproduction does for ``PAPER_GAINS``, stays light.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from controllers.pid import PidSettings
from testbench.config.scenario import load_scenario
from testbench.core.errors import ScenarioError

PAPER_SCENARIO = "lane-change"
"""The built-in scenario that runs the paper's PID (its Figs. 8/9 lane change)."""
PAPER_GAINS: PidSettings = load_scenario(PAPER_SCENARIO).pid
"""The PID of the paper's Table I (Kc, Ki, Kd), as the built-in scenario sets it."""


@dataclass(frozen=True)
class LoopSetup:
    """What the loop analysis takes from a scenario."""

    scenario: str
    v: float
    """Speed (m/s)."""
    l: float
    """Vehicle length used as wheelbase in eq. (2c) (m)."""
    Ts: float
    """PID sample time (s)."""
    delta_max: float
    """Steering saturation of the PID (rad)."""
    y0: float
    """Initial lateral position (m)."""
    y_ref: float
    """Reference (m); the step is y_ref - y0."""

    @property
    def step(self) -> float:
        return self.y_ref - self.y0

    @property
    def plant_gain(self) -> float:
        """v^2 / l of eq. (6) (1/s^2)."""
        return self.v * self.v / self.l

    @classmethod
    def from_scenario(cls, scenario: str, overrides: list[str] | None = None) -> "LoopSetup":
        spec = load_scenario(scenario, overrides or [])
        setup = cls(spec.name, spec.ego_speed, spec.vehicle.wheelbase,
                    spec.pid.period, spec.pid.delta_max, spec.plant_parameter("y0", 0.0),
                    spec.reference.y)
        if setup.step == 0.0:
            raise ScenarioError(f"{spec.source}: reference.y equals plant.y0 = {setup.y0}: "
                                f"the tuning needs a step; use a lane-change scenario")
        if not setup.v > 0 or not setup.l > 0:
            raise ScenarioError(f"{spec.source}: plant.v and plant.l must be > 0 for eq. (6)")
        return setup


@dataclass
class TuningSettings:
    """The stated tuning method's parameters."""

    phase_margin: float = 60.0
    """Target phase margin (degrees) on the discrete loop: Simulink's PID Tuner default."""
    crossover: float | None = None
    """Crossover w_c (rad/s); None = choose it by the ITAE search."""
    integral_ratio: float = 0.001
    """Ki = ratio * w_c * Kc: the PI zero at ratio * w_c. 0.001 (three decades below the
    crossover) is where the paper's own gains put it (Ki / (Kc w_c) = 0.001 / (0.13 * 7.5)).
    The plant is type 2, so a constant reference needs no integral; and since the reference
    does not pass through Kd, the error integrated during the rise is unwound only at the PI
    zero's rate: with 0.01 that shows as a 3 % overshoot creeping back over a minute."""
    itae_horizon: float = 20.0
    """Length of the linear step response whose ITAE is minimised (s)."""
    grid: int = 120
    """Crossover candidates of the coarse search, log-spaced up to the Nyquist frequency."""
    real_duration: float = 10.0
    """Length of the closed-loop runs on the real plant (s), long enough to settle."""

    def check(self) -> None:
        if not 0.0 < self.phase_margin < 90.0:
            raise ScenarioError(f"phase margin {self.phase_margin!r}: use 0 < PM < 90 degrees")
        if self.crossover is not None and not self.crossover > 0:
            raise ScenarioError(f"crossover {self.crossover!r}: must be > 0 rad/s")
        if not 0.0 <= self.integral_ratio < 1.0:
            raise ScenarioError(f"integral ratio {self.integral_ratio!r}: use 0 <= ratio < 1")
        if not self.itae_horizon > 0 or not self.real_duration > 0:
            raise ScenarioError("itae horizon and real-plant duration must be > 0 s")


# --- transfer functions --------------------------------------------------------------------


def plant_tf(v: float, l: float) -> Any:
    """G(s) = (v^2/l) / s^2, eq. (6): the bicycle linearised at theta = delta = 0."""
    import control as ct

    return ct.tf([v * v / l], [1.0, 0.0, 0.0], inputs="u", outputs="y", name="G")


def discrete_plant(setup: LoopSetup) -> Any:
    """G(z): eq. (6) with the zero-order hold of the PID's output, at its sample time."""
    import control as ct

    return ct.c2d(plant_tf(setup.v, setup.l), setup.Ts, "zoh")


def pid_tf(gains: PidSettings, Ts: float) -> Any:
    """C(z) of the feedback path: Kc + Ki Ts z/(z-1) + Kd (z-1)/(Ts z)."""
    import control as ct

    # Over the common denominator Ts z (z - 1).
    num = [gains.kc * Ts + gains.ki * Ts * Ts + gains.kd,
           -gains.kc * Ts - 2.0 * gains.kd,
           gains.kd]
    return ct.tf(num, [Ts, -Ts, 0.0], Ts, name="C")


def pid_continuous_tf(gains: PidSettings) -> Any:
    """C(s) = Kc + Ki/s + Kd s, the ideal PID of eq. (3) (what Simulink's Tuner sees)."""
    import control as ct

    return ct.tf([gains.kd, gains.kc, gains.ki], [1.0, 0.0], name="C")


def pid_state_space(gains: PidSettings, Ts: float) -> Any:
    """The block of ``controllers.pid`` as a discrete state space, inputs (r, y), output u.

    States: I (the forward sum of e times Ts) and the last y. Without saturation,
    u_k = Kc e_k + Ki (I_{k-1} + e_k Ts) - Kd (y_k - y_{k-1}) / Ts, I_k = I_{k-1} + e_k Ts.
    """
    import control as ct

    kp = gains.kc + gains.ki * Ts
    A = np.array([[1.0, 0.0], [0.0, 0.0]])
    B = np.array([[Ts, -Ts], [0.0, 1.0]])
    C = np.array([[gains.ki, gains.kd / Ts]])
    D = np.array([[kp, -kp - gains.kd / Ts]])
    return ct.ss(A, B, C, D, Ts, inputs=["r", "y"], outputs=["u"], states=["I", "y_last"],
                 name="pid")


def closed_loop(gains: PidSettings, setup: LoopSetup, plant_z: Any | None = None) -> Any:
    """r -> (y, u) of the linear discrete loop: ZOH plant and the PID block."""
    import control as ct

    Gz = plant_z if plant_z is not None else discrete_plant(setup)
    plant = ct.ss(Gz, inputs=["u"], outputs=["y"], name="plant")
    return ct.interconnect([pid_state_space(gains, setup.Ts), plant], inplist=["r"],
                           outlist=["y", "u"], name="loop")


# --- the design ----------------------------------------------------------------------------


def gains_for_crossover(wc: float, phase_margin: float, integral_ratio: float,
                        setup: LoopSetup, plant_z: Any | None = None) -> PidSettings:
    """Kc, Kd (and Ki = ratio w_c Kc) putting L(e^{j w_c Ts}) at 1 / (-180 + PM) degrees."""
    Gz = plant_z if plant_z is not None else discrete_plant(setup)
    Ts = setup.Ts
    z = np.exp(1j * wc * Ts)
    target = np.exp(1j * np.deg2rad(-180.0 + phase_margin)) / complex(Gz(z))
    integral = Ts * z / (z - 1.0)
    derivative = (z - 1.0) / (Ts * z)
    a = 1.0 + integral_ratio * wc * integral  # Kc's coefficient, Ki included
    M = np.array([[a.real, derivative.real], [a.imag, derivative.imag]])
    kc, kd = np.linalg.solve(M, [target.real, target.imag])
    return PidSettings(kc=float(kc), ki=float(integral_ratio * wc * kc), kd=float(kd),
                       period=Ts, delta_max=setup.delta_max)


@dataclass
class StepFigures:
    """Step-response characteristics, python-control's ``step_info`` conventions."""

    rise_time: float
    """10 % to 90 % of the step (s)."""
    overshoot: float
    """Peak beyond the final value, percent of the step."""
    settling_time: float
    """Last entry into +-2 % of the final value (s)."""
    peak_delta: float
    """Largest |delta| (rad)."""
    saturated_calls: int
    """PID calls whose output was clipped to the steering limit (0 in the linear loop)."""
    last_saturated: float = math.nan
    """Time of the last clipped call (s); NaN if none."""


@dataclass
class StepResponse:
    """A step response: time, lateral position relative to its start, steering."""

    time: np.ndarray
    y: np.ndarray
    """y - y0 (m)."""
    delta: np.ndarray
    figures: StepFigures


def step_info(time: np.ndarray, y: np.ndarray, step: float) -> dict[str, float]:
    """``control.step_info`` of response data; NaN figures if it never reaches 90 %."""
    import control as ct

    if not np.any(y / step >= 0.9):
        return {"RiseTime": math.nan, "Overshoot": 0.0, "SettlingTime": math.nan}
    return ct.step_info(y, time, final_output=step)


def _simulate_linear(gains: PidSettings, setup: LoopSetup, horizon: float,
                     loop: Any | None = None) -> tuple[np.ndarray, ...]:
    import control as ct

    loop = loop if loop is not None else closed_loop(gains, setup)
    t = np.arange(0.0, horizon + 0.5 * setup.Ts, setup.Ts)
    response = ct.forced_response(loop, t, setup.step * np.ones_like(t))
    return t, np.asarray(response.outputs[0]), np.asarray(response.outputs[1])


def linear_step(gains: PidSettings, setup: LoopSetup, horizon: float) -> StepResponse:
    """The linear discrete loop's response to the scenario's step (no saturation)."""
    t, y, u = _simulate_linear(gains, setup, horizon)
    info = step_info(t, y, setup.step)
    figures = StepFigures(float(info["RiseTime"]), float(info["Overshoot"]),
                          float(info["SettlingTime"]), float(np.abs(u).max()), 0)
    return StepResponse(t, y, u, figures)


def _itae(gains: PidSettings, setup: LoopSetup, horizon: float,
          plant_z: Any | None = None) -> tuple[float, float]:
    """ITAE of the unit-normalised linear step and its peak |delta| for the scenario's step.

    Infinite for designs that are not admissible: a gain <= 0 or an unstable loop.
    """
    if not (gains.kc > 0 and gains.kd > 0 and gains.ki >= 0):
        return math.inf, math.inf
    loop = closed_loop(gains, setup, plant_z)
    if not np.all(np.abs(loop.poles()) < 1.0 - 1e-9):
        return math.inf, math.inf
    t, y, u = _simulate_linear(gains, setup, horizon, loop)
    e = 1.0 - y / setup.step
    return float(np.sum(t * np.abs(e)) * setup.Ts), float(np.abs(u).max())


@dataclass
class TuningResult:
    """The chosen design and how it was found."""

    gains: PidSettings
    crossover: float
    """The crossover w_c used (rad/s)."""
    phase_margin: float
    """The target phase margin (deg)."""
    itae: float
    """ITAE of the unit linear step at the chosen w_c (s^2)."""
    method: str
    """One paragraph: how the gains were obtained."""
    searched: tuple[float, float] = (math.nan, math.nan)
    """The range of admissible crossovers the search covered (rad/s)."""


def tune_pid(setup: LoopSetup, settings: TuningSettings | None = None) -> TuningResult:
    """Gains for a target phase margin on the discrete loop; w_c by ITAE if not given."""
    from scipy.optimize import minimize_scalar  # scipy loads with python-control, not before

    settings = settings or TuningSettings()
    settings.check()
    Gz = discrete_plant(setup)
    pm, ratio, horizon = settings.phase_margin, settings.integral_ratio, settings.itae_horizon

    def design(wc: float) -> PidSettings:
        return gains_for_crossover(wc, pm, ratio, setup, Gz)

    def cost(wc: float) -> float:
        itae, peak = _itae(design(wc), setup, horizon, Gz)
        return itae if peak <= setup.delta_max else math.inf

    method = (f"phase margin {pm:g} deg on the discrete loop (ZOH plant at Ts = {setup.Ts:g} s "
              f"times the block's C(z)), Kc and Kd solved in closed form at the crossover, "
              f"Ki = {ratio:g} * w_c * Kc")
    if settings.crossover is not None:
        wc = float(settings.crossover)
        gains = design(wc)
        itae, _ = _itae(gains, setup, horizon, Gz)
        if not math.isfinite(itae):
            raise ScenarioError(
                f"no PID reaches {pm:g} deg of phase margin at w_c = {wc:g} rad/s with positive "
                f"gains and a stable loop: lower the crossover or the phase margin")
        return TuningResult(gains, wc, pm, itae, method + f"; w_c = {wc:g} rad/s given", (wc, wc))

    nyquist = math.pi / setup.Ts
    grid = np.geomspace(0.02, 0.98 * nyquist, settings.grid)
    costs = np.array([cost(w) for w in grid])
    finite = np.flatnonzero(np.isfinite(costs))
    if not len(finite):
        raise ScenarioError(f"no crossover gives {pm:g} deg of phase margin with positive gains, a "
                            f"stable loop and |delta| <= {setup.delta_max:g} rad: lower the phase margin")
    best = int(np.argmin(costs))
    lo, hi = grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)]
    refined = minimize_scalar(cost, bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-4 * grid[best]})
    wc = float(refined.x) if np.isfinite(refined.fun) and refined.fun <= costs[best] else float(grid[best])
    gains = design(wc)
    itae, _ = _itae(gains, setup, horizon, Gz)
    method += (f"; w_c chosen by minimising the ITAE of the linear {horizon:g} s reference step "
               f"(derivative on measurement) over the admissible crossovers "
               f"{grid[finite[0]]:.3g}-{grid[finite[-1]]:.3g} rad/s (positive gains, stable loop, "
               f"linear |delta| <= {setup.delta_max:.4g} rad for the {setup.step:g} m step)")
    return TuningResult(gains, wc, pm, itae, method, (float(grid[finite[0]]), float(grid[finite[-1]])))


# --- margins ----------------------------------------------------------------------------------


@dataclass
class Margins:
    """Stability margins of a loop (python-control ``stability_margins``)."""

    gain_margin: float
    """Smallest gain increase that destabilises the loop (factor; inf if none)."""
    gain_margin_db: float
    phase_crossover: float
    """Frequency of the gain margin (rad/s)."""
    phase_margin: float
    """Degrees."""
    gain_crossover: float
    """Frequency of the phase margin, the crossover w_c (rad/s)."""


def loop_margins(loop: Any) -> Margins:
    """Upward gain margin and phase margin of L.

    With the integral the loop is type 3, so its phase starts at -270 degrees and a large
    gain *decrease* would also destabilise it (a "lower" gain margin far below 1, at a very
    low frequency); what matters for tuning is the upward margin, the smallest one above 1.
    """
    import control as ct

    gm, pm, _sm, wpc, wgc, _wms = ct.stability_margins(loop, returnall=True)
    gm, wpc = np.atleast_1d(gm), np.atleast_1d(wpc)
    pm, wgc = np.atleast_1d(pm), np.atleast_1d(wgc)
    upward = np.flatnonzero(gm > 1.0)
    if len(upward):
        i = upward[np.argmin(gm[upward])]
        g, wg = float(gm[i]), float(wpc[i])
    else:
        g, wg = math.inf, math.nan
    if len(pm):
        j = int(np.argmin(np.abs(pm)))
        p, wp = float(pm[j]), float(wgc[j])
    else:
        p, wp = math.inf, math.nan
    return Margins(g, 20.0 * math.log10(g) if math.isfinite(g) else math.inf, wg, p, wp)
