"""``testbench reproduce``: rebuild the reference study's Figs. 8-10 and Table II from scratch.

``reproduce(targets, out, settings)`` runs every point of the chosen figures through
``testbench.run`` (in parallel, each run kept as ``out/runs/<key>.rrd``), writes a PNG and a
CSV per figure, and ``out/report.md`` with each of the paper's claims next to our measure and a
verdict. ``ReproduceSettings.reduced_form()`` is the short CI form.

Importing the package is light (the targets and the subcommand's arguments); the
reproduction itself (``reproduction.py``) loads on first use of ``reproduce``.
"""

from __future__ import annotations

import importlib
from typing import Any

from testbench.studies.reproduce.cli import register
from testbench.studies.reproduce.targets import TARGETS, expand_targets

__all__ = ["TARGETS", "ReproduceResult", "ReproduceSettings", "expand_targets", "register",
           "reproduce"]

_LAZY = {"reproduce": "reproduction", "ReproduceResult": "reproduction",
         "ReproduceSettings": "studies"}


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = importlib.import_module(f"testbench.studies.reproduce.{_LAZY[name]}")
        return getattr(module, name)
    raise AttributeError(f"module 'testbench.studies.reproduce' has no attribute {name!r}")
