"""The tuning study: our design and the paper's Table I gains, each analysed on the linear
loop and run on the real plant through ``testbench.run``."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from controllers.pid import PidSettings
from testbench.assembly.runner import run
from testbench.config.scenario import Scenario, load_scenario
from testbench.core.errors import RunError
from testbench.studies.tuning.design import (PAPER_GAINS, LoopSetup, Margins, StepFigures,
                                             StepResponse, TuningResult, TuningSettings,
                                             discrete_plant, linear_step, loop_margins,
                                             pid_continuous_tf, pid_tf, plant_tf, step_info,
                                             tune_pid)


def real_step(gains: PidSettings, setup: LoopSetup, scenario: Scenario,
              out: Path | None = None) -> StepResponse:
    """The closed loop on the real plant (the scenario's FMU) through ``testbench.run``.

    ``scenario`` is the loaded scenario of the runs (with their duration); the PID's gains
    are replaced by ``gains``, its period and steering limit stay the scenario's.
    """
    pid = replace(scenario.pid, kc=gains.kc, ki=gains.ki, kd=gains.kd)
    result = run(controller="pid", scenario=replace(scenario, pid=pid), out=out,
                 record=out is not None)
    if not result.ok:
        raise RunError(f"PID run on {setup.scenario} with {gains}: {result.failure}")
    y = result.signals["y"] - result.signals["y"][0]
    block = result.blocks["pid"]
    clipped = [t for t, status in zip(block.times, block.statuses) if status == "saturated"]
    info = step_info(result.times, y, setup.step)
    figures = StepFigures(float(info["RiseTime"]), float(info["Overshoot"]),
                          float(info["SettlingTime"]), float(np.abs(result.signals["delta"]).max()),
                          len(clipped), float(clipped[-1]) if clipped else math.nan)
    return StepResponse(result.times, y, result.signals["delta"], figures)


@dataclass
class GainsAnalysis:
    """Everything the report states about one set of gains."""

    name: str
    gains: PidSettings
    discrete: Margins
    """Margins of the 0.1 s loop the testbench runs."""
    continuous: Margins
    """Margins of C(s) G(s) in continuous time (what Simulink's Tuner sees)."""
    linear: StepResponse
    real: StepResponse


def analyse(name: str, gains: PidSettings, setup: LoopSetup, settings: TuningSettings,
            scenario: Scenario, out: Path | None = None) -> GainsAnalysis:
    """Margins and step responses (linear loop, real plant) of one set of gains."""
    discrete = loop_margins(pid_tf(gains, setup.Ts) * discrete_plant(setup))
    continuous = loop_margins(pid_continuous_tf(gains) * plant_tf(setup.v, setup.l))
    return GainsAnalysis(name, gains, discrete, continuous,
                         linear_step(gains, setup, settings.real_duration),
                         real_step(gains, setup, scenario, out))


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
    tradeoff: list[tuple[float, float, PidSettings, float, float]] = field(default_factory=list)
    """(PM target, chosen w_c, gains, linear rise time, real-plant rise time) for other PMs."""


def pid_tuning(scenario: str = "lane-change", settings: TuningSettings | None = None,
               runs_dir: Path | None = None, overrides: list[str] | None = None,
               tradeoff: tuple[float, ...] = (45.0, 30.0)) -> PidTuningReport:
    """Tune, then analyse ours and the paper's gains (runs recorded under ``runs_dir``)."""
    settings = settings or TuningSettings()
    settings.check()
    setup = LoopSetup.from_scenario(scenario, overrides)
    runs = load_scenario(scenario, overrides or [], settings.real_duration)
    tuning = tune_pid(setup, settings)

    def out(name: str) -> Path | None:
        return runs_dir / f"tune-{setup.scenario}-pid-{name}.rrd" if runs_dir is not None else None

    ours = analyse("ours", tuning.gains, setup, settings, runs, out("ours"))
    paper = analyse("paper (Table I)", PAPER_GAINS, setup, settings, runs, out("paper"))
    rows = []
    if settings.crossover is None:
        for pm in tradeoff:
            other = tune_pid(setup, replace(settings, phase_margin=pm))
            real = real_step(other.gains, setup, runs, out(f"pm{pm:g}"))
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
