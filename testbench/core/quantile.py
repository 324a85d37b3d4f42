"""Quantiles of sorted values without numpy's: ``np.median``/``np.percentile`` import
``numpy.ma`` on their first call (10-40 ms of a plain run's start)."""

from __future__ import annotations

import numpy as np


def quantile(ascending: np.ndarray, q: float) -> float:
    """The ``q`` quantile of sorted values, interpolated linearly as ``np.percentile`` does.

    Not ``np.median``/``np.percentile``: their first call imports ``numpy.ma`` (10-40 ms),
    a third of what a plain ``testbench run`` imports beyond numpy and fmpy.
    """
    position = q * (len(ascending) - 1)
    low = int(position)
    high = min(low + 1, len(ascending) - 1)
    return float(ascending[low] + (ascending[high] - ascending[low]) * (position - low))
