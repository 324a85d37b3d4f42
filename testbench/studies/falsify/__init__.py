"""Falsification: a search over scenario fields for the run that violates a requirement.

``testbench falsify STUDY.toml`` (format in ``testbench.studies.falsify.study``) minimises
one requirement's robustness over ranges of scenario fields with a nevergrad optimiser,
and samples the same ranges at random on the same budget to compare; the runs go through
the sweep's machinery (its points, executors, progress bar and resumable table). The
Python API:

    from testbench.studies.falsify import FalsifyOptions, falsify
    result = falsify("study.toml", FalsifyOptions(workers=2))
    result.falsified, result.worst.values, result.scenario

Importing this package is light (no nevergrad, pyarrow or matplotlib until they are used).
"""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["FalsifyOptions", "FalsifyResult", "FalsifyStudy", "falsify", "load_falsify_study"]

_LAZY = {"FalsifyOptions": "engine", "FalsifyResult": "engine", "falsify": "engine",
         "FalsifyStudy": "study", "load_falsify_study": "study"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(f"testbench.studies.falsify.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'testbench.studies.falsify' has no attribute {name!r}")
