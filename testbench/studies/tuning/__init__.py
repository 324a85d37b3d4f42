"""Tune the lateral PID with python-control, and compare it with the paper's Table I gains.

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
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from testbench.core.errors import RunError, ScenarioError

PAPER_GAINS_TABLE_I = (0.13, 0.001, 0.035)
"""Kc, Ki, Kd of the paper's Table I."""


@dataclass(frozen=True)
class PidGains:
    """Gains of ``controllers.pid.Pid``: delta = Kc e + Ki integral(e) - Kd dy/dt."""

    kc: float
    """Proportional gain (rad/m)."""
    ki: float
    """Integral gain (rad/(m s))."""
    kd: float
    """Derivative gain (rad s/m)."""

    def overrides(self) -> list[str]:
        """``--set`` strings that make a run use these gains."""
        return [f"pid.kc={self.kc!r}", f"pid.ki={self.ki!r}", f"pid.kd={self.kd!r}"]


PAPER_GAINS = PidGains(*PAPER_GAINS_TABLE_I)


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
        from testbench.config.scenario import load_scenario

        spec = load_scenario(scenario, overrides or [])
        setup = cls(spec.name, spec.plant_parameter("v", 30.0), spec.plant_parameter("l", 4.7),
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


def pid_tf(gains: PidGains, Ts: float) -> Any:
    """C(z) of the feedback path: Kc + Ki Ts z/(z-1) + Kd (z-1)/(Ts z)."""
    import control as ct

    # Over the common denominator Ts z (z - 1).
    num = [gains.kc * Ts + gains.ki * Ts * Ts + gains.kd,
           -gains.kc * Ts - 2.0 * gains.kd,
           gains.kd]
    return ct.tf(num, [Ts, -Ts, 0.0], Ts, name="C")


def pid_continuous_tf(gains: PidGains) -> Any:
    """C(s) = Kc + Ki/s + Kd s, the ideal PID of eq. (3) (what Simulink's Tuner sees)."""
    import control as ct

    return ct.tf([gains.kd, gains.kc, gains.ki], [1.0, 0.0], name="C")


def pid_state_space(gains: PidGains, Ts: float) -> Any:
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


def closed_loop(gains: PidGains, setup: LoopSetup, plant_z: Any | None = None) -> Any:
    """r -> (y, u) of the linear discrete loop: ZOH plant and the PID block."""
    import control as ct

    Gz = plant_z if plant_z is not None else discrete_plant(setup)
    plant = ct.ss(Gz, inputs=["u"], outputs=["y"], name="plant")
    return ct.interconnect([pid_state_space(gains, setup.Ts), plant], inplist=["r"],
                           outlist=["y", "u"], name="loop")


# --- the design ----------------------------------------------------------------------------


def gains_for_crossover(wc: float, phase_margin: float, integral_ratio: float,
                        setup: LoopSetup, plant_z: Any | None = None) -> PidGains:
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
    return PidGains(float(kc), float(integral_ratio * wc * kc), float(kd))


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


def _info(time: np.ndarray, y: np.ndarray, step: float) -> dict[str, float]:
    """``control.step_info`` of response data; NaN figures if it never reaches 90 %."""
    import control as ct

    if not np.any(y / step >= 0.9):
        return {"RiseTime": math.nan, "Overshoot": 0.0, "SettlingTime": math.nan}
    return ct.step_info(y, time, final_output=step)


def _simulate_linear(gains: PidGains, setup: LoopSetup, horizon: float,
                     loop: Any | None = None) -> tuple[np.ndarray, ...]:
    import control as ct

    loop = loop if loop is not None else closed_loop(gains, setup)
    t = np.arange(0.0, horizon + 0.5 * setup.Ts, setup.Ts)
    response = ct.forced_response(loop, t, setup.step * np.ones_like(t))
    return t, np.asarray(response.outputs[0]), np.asarray(response.outputs[1])


def linear_step(gains: PidGains, setup: LoopSetup, horizon: float) -> StepResponse:
    """The linear discrete loop's response to the scenario's step (no saturation)."""
    t, y, u = _simulate_linear(gains, setup, horizon)
    info = _info(t, y, setup.step)
    figures = StepFigures(float(info["RiseTime"]), float(info["Overshoot"]),
                          float(info["SettlingTime"]), float(np.abs(u).max()), 0)
    return StepResponse(t, y, u, figures)


def _itae(gains: PidGains, setup: LoopSetup, horizon: float,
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

    gains: PidGains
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
    from scipy.optimize import minimize_scalar

    settings = settings or TuningSettings()
    settings.check()
    Gz = discrete_plant(setup)
    pm, ratio, horizon = settings.phase_margin, settings.integral_ratio, settings.itae_horizon

    def design(wc: float) -> PidGains:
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


# --- analysis of a set of gains --------------------------------------------------------------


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


def real_step(gains: PidGains, setup: LoopSetup, duration: float, out: Path | None = None) -> StepResponse:
    """The closed loop on the real plant (the scenario's FMU) through ``testbench.run``."""
    from testbench.assembly.runner import run

    result = run(controller="pid", scenario=setup.scenario, duration=duration,
                 overrides=gains.overrides(), out=out, record=out is not None)
    if not result.ok:
        raise RunError(f"PID run on {setup.scenario} with {gains}: {result.failure}")
    y = result.signals["y"] - result.signals["y"][0]
    block = result.blocks["pid"]
    clipped = [t for t, status in zip(block.times, block.statuses) if status == "saturated"]
    info = _info(result.times, y, setup.step)
    figures = StepFigures(float(info["RiseTime"]), float(info["Overshoot"]),
                          float(info["SettlingTime"]), float(np.abs(result.signals["delta"]).max()),
                          len(clipped), float(clipped[-1]) if clipped else math.nan)
    return StepResponse(result.times, y, result.signals["delta"], figures)


@dataclass
class GainsAnalysis:
    """Everything the report states about one set of gains."""

    name: str
    gains: PidGains
    discrete: Margins
    """Margins of the 0.1 s loop the testbench runs."""
    continuous: Margins
    """Margins of C(s) G(s) in continuous time (what Simulink's Tuner sees)."""
    linear: StepResponse
    real: StepResponse


def analyse(name: str, gains: PidGains, setup: LoopSetup, settings: TuningSettings,
            out: Path | None = None) -> GainsAnalysis:
    """Margins and step responses (linear loop, real plant) of one set of gains."""
    discrete = loop_margins(pid_tf(gains, setup.Ts) * discrete_plant(setup))
    continuous = loop_margins(pid_continuous_tf(gains) * plant_tf(setup.v, setup.l))
    return GainsAnalysis(name, gains, discrete, continuous,
                         linear_step(gains, setup, settings.real_duration),
                         real_step(gains, setup, settings.real_duration, out))


@dataclass
class PidTuningReport:
    """Ours against the paper's: the result of ``testbench tune pid``."""

    setup: LoopSetup
    settings: TuningSettings
    tuning: TuningResult
    ours: GainsAnalysis
    paper: GainsAnalysis
    plant_z: str
    """G(z) as text."""
    tradeoff: list[tuple[float, float, PidGains, float, float]] = field(default_factory=list)
    """(PM target, chosen w_c, gains, linear rise time, real-plant rise time) for other PMs."""


def pid_tuning(scenario: str = "lane-change", settings: TuningSettings | None = None,
               runs_dir: Path | None = None, overrides: list[str] | None = None,
               tradeoff: tuple[float, ...] = (45.0, 30.0)) -> PidTuningReport:
    """Tune, then analyse ours and the paper's gains (runs recorded under ``runs_dir``)."""
    settings = settings or TuningSettings()
    settings.check()
    setup = LoopSetup.from_scenario(scenario, overrides)
    tuning = tune_pid(setup, settings)

    def out(name: str) -> Path | None:
        return runs_dir / f"tune-{setup.scenario}-pid-{name}.rrd" if runs_dir is not None else None

    ours = analyse("ours", tuning.gains, setup, settings, out("ours"))
    paper = analyse("paper (Table I)", PAPER_GAINS, setup, settings, out("paper"))
    rows = []
    if settings.crossover is None:
        for pm in tradeoff:
            other = tune_pid(setup, replace(settings, phase_margin=pm))
            real = real_step(other.gains, setup, settings.real_duration, out(f"pm{pm:g}"))
            rows.append((pm, other.crossover, other.gains,
                         linear_step(other.gains, setup, settings.real_duration).figures.rise_time,
                         real.figures.rise_time))
    return PidTuningReport(setup, settings, tuning, ours, paper, _fraction_text(discrete_plant(setup)), rows)


def _fraction_text(sys: Any) -> str:
    num = np.atleast_1d(np.squeeze(sys.num[0][0]))
    den = np.atleast_1d(np.squeeze(sys.den[0][0]))
    return f"({_poly(num)}) / ({_poly(den)})"


def _poly(coefs: np.ndarray) -> str:
    n = len(coefs) - 1
    terms = []
    for i, c in enumerate(coefs):
        power = n - i
        if c == 0:
            continue
        z = "" if power == 0 else ("z" if power == 1 else f"z^{power}")
        terms.append(f"{c:.6g}{' ' + z if z else ''}")
    return " + ".join(terms).replace("+ -", "- ")


# --- output ----------------------------------------------------------------------------------


def format_report(report: PidTuningReport) -> str:
    """The plain-text answer of ``testbench tune pid``."""
    s = report.setup
    lines = [
        f"PID tuning for scenario '{s.scenario}': v = {s.v:g} m/s, l = {s.l:g} m, Ts = {s.Ts:g} s, "
        f"step {s.y0:g} -> {s.y_ref:g} m, |delta| <= {s.delta_max:.4g} rad",
        f"plant eq. (6): G(s) = {s.plant_gain:.6g} / s^2;  ZOH at {s.Ts:g} s: G(z) = {report.plant_z}",
        "PID block as C(z) = Kc + Ki Ts z/(z-1) + Kd (z-1)/(Ts z)  (forward-sum integral, "
        "derivative of the measurement)",
        f"method: {report.tuning.method}",
        "",
    ]
    header = f"{'':<34}{'ours':>14}{'paper':>14}"
    a, b = report.ours, report.paper

    def row(label: str, x: float, y: float, fmt: str = ".4g") -> str:
        return f"{label:<34}{format(x, fmt):>14}{format(y, fmt):>14}"

    lines += [
        header,
        row("Kc (rad/m)", a.gains.kc, b.gains.kc, ".5g"),
        row("Ki (rad/(m s))", a.gains.ki, b.gains.ki, ".5g"),
        row("Kd (rad s/m)", a.gains.kd, b.gains.kd, ".5g"),
        row("discrete gain margin (dB)", a.discrete.gain_margin_db, b.discrete.gain_margin_db, ".3g"),
        row("  at (rad/s)", a.discrete.phase_crossover, b.discrete.phase_crossover, ".3g"),
        row("discrete phase margin (deg)", a.discrete.phase_margin, b.discrete.phase_margin, ".3g"),
        row("  crossover w_c (rad/s)", a.discrete.gain_crossover, b.discrete.gain_crossover, ".3g"),
        row("continuous phase margin (deg)", a.continuous.phase_margin, b.continuous.phase_margin, ".3g"),
        row("  crossover (rad/s)", a.continuous.gain_crossover, b.continuous.gain_crossover, ".3g"),
        f"linear discrete loop, {s.step:g} m step:",
        row("  rise time 10-90 % (s)", a.linear.figures.rise_time, b.linear.figures.rise_time, ".3g"),
        row("  overshoot (%)", a.linear.figures.overshoot, b.linear.figures.overshoot, ".3g"),
        row("  settling time 2 % (s)", a.linear.figures.settling_time, b.linear.figures.settling_time, ".3g"),
        row("  peak |delta| (rad)", a.linear.figures.peak_delta, b.linear.figures.peak_delta, ".3g"),
        f"real plant (testbench.run, FMU, saturation {s.delta_max:.4g} rad):",
        row("  rise time 10-90 % (s)", a.real.figures.rise_time, b.real.figures.rise_time, ".3g"),
        row("  overshoot (%)", a.real.figures.overshoot, b.real.figures.overshoot, ".3g"),
        row("  settling time 2 % (s)", a.real.figures.settling_time, b.real.figures.settling_time, ".3g"),
        row("  peak |delta| (rad)", a.real.figures.peak_delta, b.real.figures.peak_delta, ".3g"),
        row("  calls at the steering limit", a.real.figures.saturated_calls,
            b.real.figures.saturated_calls, "d"),
    ]
    if report.tradeoff:
        lines += ["", "trade-off (same method, other phase margins):"]
        for pm, wc, g, lin, real in report.tradeoff:
            lines.append(f"  PM {pm:g} deg: w_c = {wc:.3g} rad/s, Kc = {g.kc:.4g}, Ki = {g.ki:.3g}, "
                         f"Kd = {g.kd:.4g}; rise time linear {lin:.3g} s, real plant {real:.3g} s")
    lines += ["", *notes(report)]
    return "\n".join(lines)


def notes(report: PidTuningReport) -> list[str]:
    """What the figures mean, in sentences computed from them."""
    a, b, s = report.ours, report.paper, report.setup
    kick = b.gains.kc * s.step
    return [
        f"- The paper's gains have {b.continuous.phase_margin:.0f} deg of phase margin in continuous "
        f"time (at {b.continuous.gain_crossover:.2g} rad/s), the Simulink Tuner's 60 deg target, but only "
        f"{b.discrete.phase_margin:.0f} deg in the {s.Ts:g} s loop: the hold and the sampled derivative "
        f"cost about {b.continuous.phase_margin - b.discrete.phase_margin:.0f} deg at that crossover.",
        f"- Saturation shapes the paper's PID on the {s.step:g} m lane change: its first output "
        f"Kc * {s.step:g} m = {kick:.3g} rad is {kick / s.delta_max:.2g} times the {s.delta_max:.4g} rad "
        f"limit, and {b.real.figures.saturated_calls} of its calls, the last at "
        f"t = {b.real.figures.last_saturated:.2g} s, are clipped, all within the rise; the linear loop "
        f"({b.linear.figures.overshoot:.3g} % overshoot) does not describe that run "
        f"({b.real.figures.overshoot:.3g} % on the plant).",
        f"- Ours keeps |delta| <= {a.real.figures.peak_delta:.3g} rad, so the linear design holds on the "
        f"plant (overshoot {a.linear.figures.overshoot:.3g} % linear vs {a.real.figures.overshoot:.3g} % "
        f"real), at the price of a slower lane change (rise {a.real.figures.rise_time:.3g} s vs "
        f"{b.real.figures.rise_time:.3g} s).",
    ]


def write_csv(report: PidTuningReport, path: Path) -> None:
    """The four step responses side by side (linear loops on the PID grid, real on the plant's)."""
    columns: dict[str, np.ndarray] = {}
    for who in (report.ours, report.paper):
        tag = "ours" if who is report.ours else "paper"
        columns[f"linear_{tag}_time"] = who.linear.time
        columns[f"linear_{tag}_y"] = who.linear.y
        columns[f"linear_{tag}_delta"] = who.linear.delta
        columns[f"real_{tag}_time"] = who.real.time
        columns[f"real_{tag}_y"] = who.real.y
        columns[f"real_{tag}_delta"] = who.real.delta
    n = max(len(c) for c in columns.values())
    with path.open("w", encoding="utf-8") as f:
        f.write(",".join(columns) + "\n")
        for i in range(n):
            f.write(",".join(repr(float(c[i])) if i < len(c) else "" for c in columns.values()) + "\n")


def plot_report(report: PidTuningReport, path: Path) -> None:
    """Step responses, ours next to the paper's: linear loop and real plant, y and delta."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 6.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex="col")
    colours = {"ours": "tab:blue", "paper": "tab:red"}
    for col, kind in enumerate(("linear", "real")):
        for who, tag in ((report.ours, "ours"), (report.paper, "paper")):
            resp = getattr(who, kind)
            g = who.gains
            label = f"{'ours' if tag == 'ours' else 'paper'}: Kc={g.kc:.3g}, Ki={g.ki:.2g}, Kd={g.kd:.3g}"
            marker = {"marker": ".", "ms": 4} if kind == "linear" else {}  # samples only
            axes[0, col].plot(resp.time, resp.y + report.setup.y0, color=colours[tag], label=label,
                              **marker)
            axes[1, col].step(resp.time, resp.delta, where="post", color=colours[tag])
        limit = report.setup.delta_max
        axes[1, col].axhline(limit, color="grey", ls=":", lw=1)
        axes[1, col].axhline(-limit, color="grey", ls=":", lw=1, label="steering limit")
        axes[0, col].axhline(report.setup.y_ref, color="grey", ls="--", lw=1)
        axes[0, col].set_title("linear discrete loop (no saturation)" if kind == "linear"
                               else "real plant (testbench.run, saturated)")
        axes[0, col].set_ylabel("y [m]")
        axes[1, col].set_ylabel("delta [rad]")
        axes[1, col].set_xlabel("Time [s]")
        axes[1, col].set_xlim(0.0, min(5.0, report.settings.real_duration))
        axes[0, col].legend(fontsize=8, loc="lower right")
        axes[0, col].grid(alpha=0.3)
        axes[1, col].grid(alpha=0.3)
    axes[1, 1].legend(fontsize=8, loc="upper right")
    fig.suptitle(f"PID step responses, {report.setup.step:g} m lane change at {report.setup.v:g} m/s, "
                 f"Ts = {report.setup.Ts:g} s")
    fig.savefig(path, dpi=120)


# --- command line ----------------------------------------------------------------------------


def _cmd_tune(args: argparse.Namespace) -> int:
    settings = TuningSettings(phase_margin=args.pm, crossover=args.wc,
                              integral_ratio=args.integral_ratio, real_duration=args.duration)
    out = Path(args.out) if args.out else None
    runs_dir = out / "runs" if out is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    report = pid_tuning(args.scenario, settings, runs_dir, list(args.set))
    print(format_report(report))
    if out is not None:
        plot_report(report, out / "pid-tuning.png")
        write_csv(report, out / "pid-tuning.csv")
        print(f"\nfigure: {out / 'pid-tuning.png'}\ndata:   {out / 'pid-tuning.csv'}")
    return 0


def register(subparsers: Any) -> None:
    """Add ``testbench tune pid`` to the CLI's subcommands."""
    tune = subparsers.add_parser("tune", help="tune a controller with python-control (PID)")
    tune.add_argument("what", choices=["pid"], help="what to tune (pid)")
    tune.add_argument("--scenario", default="lane-change",
                      help="scenario giving v, l, the sample time, the step and the limit")
    tune.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                      help="override a scenario field, e.g. --set plant.v=25")
    tune.add_argument("--pm", type=float, default=60.0, help="target phase margin, degrees (60)")
    tune.add_argument("--wc", type=float, help="crossover in rad/s (default: ITAE search)")
    tune.add_argument("--integral-ratio", type=float, default=0.001,
                      help="Ki = ratio * w_c * Kc (0.001, the paper's proportion)")
    tune.add_argument("--duration", type=float, default=10.0,
                      help="length of the step responses, s (10)")
    tune.add_argument("--out", help="directory for pid-tuning.png/.csv and the runs' .rrd files")
    tune.set_defaults(func=_cmd_tune)
