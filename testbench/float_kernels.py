"""The same numbers on every x86-64 machine: pin the floating-point kernels before numpy loads.

OpenBLAS chooses its kernels by CPU (Haswell, SkylakeX, Zen, ...) and numpy dispatches some
loops by CPU too (AVX-512 versions of exp, sin, cos, ...). Kernels round differently, and a
closed-loop MPC run grows a last-bit difference into millimetres: the 12 s sloped overtake
differs by 6.3 mm between OpenBLAS's Haswell and Sandybridge kernels on one machine, and the
golden traces recorded on an AVX-512 Xeon did not hold on an AMD EPYC. On a CPU with AVX2 and
FMA (x86-64-v3: every x86 server and laptop of the last decade) this selects OpenBLAS's Haswell
kernels and numpy's loops below AVX-512, so a scenario gives the same bits on a laptop, a CI
runner and a cluster's nodes. A value the user set wins; nothing is done elsewhere, or once
numpy is loaded (its kernels are chosen by then).

On every machine, OpenBLAS gets one thread unless the user asked for more (``BLAS_THREADS``):
a run's matrices are far below the size OpenBLAS splits across threads, yet at import it
starts a thread per core that spins for a while (B of ``benchmarks/bench_start.py``: 0.3 s
of CPU for 0.19 s of wall), and a sweep's worker processes, one per core, would each start
them again on the same cores.
"""

from __future__ import annotations

import importlib.util
import os
import re
import sys
from pathlib import Path

OPENBLAS_CORE = "Haswell"
# numpy >= 2.4 names its AVX-512 dispatch targets by level; older numpy names every extension.
NUMPY_AVX512_NEW = "X86_V4 AVX512_ICL AVX512_SPR"
NUMPY_AVX512_OLD = "AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR"
BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")
"""OpenBLAS's thread count, in the order it reads them: any of them set is the user's choice."""


def _cpu_has_avx2_fma() -> bool:
    try:
        text = Path("/proc/cpuinfo").read_text(errors="replace")
    except OSError:
        return False
    flags = re.search(r"^flags\s*:(.*)$", text, re.MULTILINE)
    return flags is not None and {"avx2", "fma"} <= set(flags.group(1).split())


def _numpy_version() -> tuple[int, int] | None:
    """numpy's version from its version file, without importing numpy."""
    spec = importlib.util.find_spec("numpy")
    if spec is None or spec.origin is None:
        return None
    try:
        text = (Path(spec.origin).parent / "version.py").read_text()
    except OSError:
        return None
    found = re.search(r"""^(?:full_)?version\s*[:=][^"']*["'](\d+)\.(\d+)""", text, re.MULTILINE)
    return (int(found.group(1)), int(found.group(2))) if found else None


def pin() -> bool:
    """Pin the kernels (and OpenBLAS to one thread) for this process and its children; True
    if the kernels are pinned."""
    if "numpy" in sys.modules:
        return False
    if not any(name in os.environ for name in BLAS_THREADS):
        os.environ["OPENBLAS_NUM_THREADS"] = "1"
    if not hasattr(os, "uname") or os.uname().machine != "x86_64":
        return False
    if not sys.platform.startswith("linux") or not _cpu_has_avx2_fma():
        return False
    os.environ.setdefault("OPENBLAS_CORETYPE", OPENBLAS_CORE)
    version = _numpy_version()
    if version is not None:
        names = NUMPY_AVX512_NEW if version >= (2, 4) else NUMPY_AVX512_OLD
        os.environ.setdefault("NPY_DISABLE_CPU_FEATURES", names)
    return True
