"""An optional base for your own controller: the block protocol with its chores done.

A controller is any class that satisfies ``testbench.core.blocks.DiscreteBlock``; this base
only saves the boilerplate. Subclass it, declare the signals and (if the controller has
settings) a settings dataclass and its scenario table, and write ``step``::

    @dataclass
    class StanleySettings(PeriodicSettings):
        period: float = 0.1
        k: float = 1.0

    class Stanley(Controller):
        inputs = ("y", "theta", "y_ref")
        outputs = ("delta",)
        settings_type = StanleySettings
        settings_table = "stanley"          # [stanley] in a scenario, --set stanley.k=2

        def step(self, t, inputs):
            y, theta, y_ref = inputs
            return [-theta - math.atan(self.settings.k * (y - y_ref) / 30.0)]

The testbench builds it as ``Stanley(settings)`` with the ``[stanley]`` table typed (its
defaults where the scenario has none).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from testbench.core.blocks import Diagnostics
from testbench.core.settings import PeriodicSettings


class Controller:
    """A discrete block whose name, period and settings come from its settings table.

    ``name`` is ``settings_table`` (else the class name in lower case); ``period`` is
    ``settings.call_period`` (a class without settings sets ``period`` itself);
    ``diagnostics`` starts as ``None``. ``__init__`` calls ``reset``.
    """

    inputs: ClassVar[tuple[str, ...]] = ()
    outputs: ClassVar[tuple[str, ...]] = ("delta",)
    settings_type: ClassVar[type[PeriodicSettings] | None] = None
    settings_table: ClassVar[str | None] = None
    period: float = 0.1

    def __init__(self, settings: Any = None) -> None:
        if settings is None and self.settings_type is not None:
            settings = self.settings_type()
        self.settings = settings
        self.name = self.settings_table or type(self).__name__.lower()
        if isinstance(settings, PeriodicSettings):
            self.period = settings.call_period
        self.diagnostics: Diagnostics | None = None
        self.reset()

    def reset(self) -> None:
        """Forget the state of an earlier run (nothing to forget here)."""

    def step(self, t: float, inputs: np.ndarray) -> np.ndarray:
        """The outputs at ``t`` from the inputs (ordered as ``inputs``)."""
        raise NotImplementedError(f"{type(self).__name__}.step")
