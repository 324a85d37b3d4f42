"""Tune the lateral PID with python-control, and compare it with the paper's Table I gains.

``design`` holds the method (eq. (6) sampled with a zero-order hold, the PID block as C(z),
the closed-form solve for a phase margin, the ITAE search, the margins); ``analysis`` runs
our gains and the paper's on the linear loop and on the real plant; ``report`` writes the
text, the CSV and the figure; ``testbench tune pid`` (``cli``, ``command``) ties them up.
Gains are ``controllers.pid.PidSettings``, the block's own settings.

Importing the package is light (the subcommand's arguments); the rest loads on first use.
"""

from __future__ import annotations

import importlib
from typing import Any

from testbench.studies.tuning.cli import register

__all__ = ["GainsAnalysis", "LoopSetup", "Margins", "PAPER_GAINS", "PAPER_SCENARIO",
           "PidGains", "PidTuningReport", "StepFigures", "StepResponse", "TuningResult",
           "TuningSettings", "analyse", "closed_loop", "discrete_plant", "format_report",
           "gains_for_crossover", "linear_step", "loop_margins", "notes", "pid_continuous_tf",
           "pid_state_space", "pid_tf", "pid_tuning", "plant_tf", "plot_report", "real_step",
           "register", "step_info", "tune_command", "tune_pid", "write_csv"]

_LAZY: dict[str, tuple[str, str]] = {
    "PidGains": ("design", "PidSettings"),  # the gains are the block's own settings
    "GainsAnalysis": ("analysis", "GainsAnalysis"),
    "LoopSetup": ("design", "LoopSetup"),
    "Margins": ("design", "Margins"),
    "PAPER_GAINS": ("design", "PAPER_GAINS"),
    "PAPER_SCENARIO": ("design", "PAPER_SCENARIO"),
    "PidTuningReport": ("analysis", "PidTuningReport"),
    "StepFigures": ("design", "StepFigures"),
    "StepResponse": ("design", "StepResponse"),
    "TuningResult": ("design", "TuningResult"),
    "TuningSettings": ("design", "TuningSettings"),
    "analyse": ("analysis", "analyse"),
    "closed_loop": ("design", "closed_loop"),
    "discrete_plant": ("design", "discrete_plant"),
    "format_report": ("report", "format_report"),
    "gains_for_crossover": ("design", "gains_for_crossover"),
    "linear_step": ("design", "linear_step"),
    "loop_margins": ("design", "loop_margins"),
    "notes": ("report", "notes"),
    "pid_continuous_tf": ("design", "pid_continuous_tf"),
    "pid_state_space": ("design", "pid_state_space"),
    "pid_tf": ("design", "pid_tf"),
    "pid_tuning": ("analysis", "pid_tuning"),
    "plant_tf": ("design", "plant_tf"),
    "plot_report": ("report", "plot_report"),
    "real_step": ("analysis", "real_step"),
    "step_info": ("design", "step_info"),
    "tune_command": ("command", "tune_command"),
    "tune_pid": ("design", "tune_pid"),
    "write_csv": ("report", "write_csv"),
}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module, attribute = _LAZY[name]
        return getattr(importlib.import_module(f"testbench.studies.tuning.{module}"), attribute)
    raise AttributeError(f"module 'testbench.studies.tuning' has no attribute {name!r}")
