"""The float kernels are pinned before numpy loads, so a scenario gives the same bits on every
x86-64 machine (the golden traces, recorded on one CPU, hold on another), and a user's own
choice of kernels is kept. OpenBLAS starts no threads unless the user asks for them."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from testbench import float_kernels

SHOW = ("import sys; loaded = 'numpy' in sys.modules; import testbench, os; "
        "print(os.environ.get('OPENBLAS_CORETYPE'), '|', os.environ.get('NPY_DISABLE_CPU_FEATURES'))")

pytestmark = pytest.mark.skipif(not float_kernels._cpu_has_avx2_fma(),
                                reason="the kernels are pinned on x86-64 CPUs with AVX2 and FMA")


def _child(code: str, **env: str) -> str:
    clean = {k: v for k, v in os.environ.items()  # this session's own import set them
             if k not in ("OPENBLAS_CORETYPE", "NPY_DISABLE_CPU_FEATURES", *float_kernels.BLAS_THREADS)}
    done = subprocess.run([sys.executable, "-c", code], env={**clean, **env},
                          capture_output=True, text=True, check=True)
    return done.stdout.strip()


def test_importing_testbench_pins_openblas_to_haswell_and_numpy_below_avx512() -> None:
    core, disabled = _child(SHOW).split(" | ")
    assert core == "Haswell"
    assert "AVX512_ICL" in disabled.split() and "AVX512_SPR" in disabled.split()


def test_a_users_own_kernel_choice_is_kept() -> None:
    assert _child(SHOW, OPENBLAS_CORETYPE="Sandybridge", NPY_DISABLE_CPU_FEATURES="") == "Sandybridge |"


def test_nothing_is_pinned_once_numpy_is_loaded() -> None:
    assert _child("import numpy\n" + SHOW) == "None | None"


THREADS = ("import re, testbench, numpy; numpy.ones((9, 9)) @ numpy.ones((9, 9)); "
           "print(re.search(r'Threads:\\s+(\\d+)', open('/proc/self/status').read())[1])")


@pytest.mark.skipif(not os.path.exists("/proc/self/status"), reason="counts threads in /proc")
def test_openblas_starts_no_threads_unless_the_user_asks_for_them() -> None:
    assert _child(THREADS) == "1"  # numpy's OpenBLAS would start one per core
    asked = str(min(2, os.cpu_count() or 1))
    for name in float_kernels.BLAS_THREADS:
        assert _child(THREADS, **{name: "2"}) == asked, name
