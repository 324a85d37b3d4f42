"""Shared figures for the benchmark scripts: median, p95, max, and the machine they ran on."""

from __future__ import annotations

import datetime
import os
import platform
import time
from collections.abc import Callable

import numpy as np


def machine() -> str:
    """One line naming the machine, Python and the date, for benchmarks/README.md."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return (f"{platform.machine()}, {cores} core(s) usable, Python {platform.python_version()}, "
            f"{datetime.date.today().isoformat()}")


def pin_to_one_core() -> None:
    """Run on one core, as the goals are stated; the machine is shared and noisy."""
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})


def repeat(fn: Callable[[], object], n: int, warmup: int = 2) -> np.ndarray:
    """Wall times (s) of ``n`` calls of ``fn`` after ``warmup`` calls."""
    for _ in range(warmup):
        fn()
    times = np.empty(n)
    for i in range(n):
        start = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - start
    return times


def stats(values: np.ndarray, scale: float = 1.0) -> tuple[float, float, float]:
    v = np.asarray(values) * scale
    return float(np.median(v)), float(np.percentile(v, 95)), float(np.max(v))


def row(label: str, values: np.ndarray, scale: float, unit: str) -> str:
    med, p95, mx = stats(values, scale)
    return f"{label:<44} median {med:9.3f}  p95 {p95:9.3f}  max {mx:9.3f} {unit}"
