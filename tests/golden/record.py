"""Record the golden traces that ``tests/test_golden.py`` holds the code to, bit for bit.

Run from the project root only when a change of behaviour is deliberate:

    python tests/golden/record.py

It writes ``tests/golden/traces.npz``: for each case, every signal of the run and every
scalar diagnostic of every block, as float64 arrays. Importing testbench first pins the float
kernels (``testbench/float_kernels.py``), so the traces hold on every x86-64 CPU with AVX2.

Recorded before the redesign (issue 10) on an AVX-512 Xeon with OpenBLAS's own choice of
kernels; the 17 MPC cases re-recorded on 2026-12-22 with the kernels pinned (the PID, Stanley
and pure-pursuit cases came out bit for bit the same; the MPC ones moved by round-off, at most
7e-10 relative), since OpenBLAS's SkylakeX kernels cannot run on an AMD EPYC.
"""

from __future__ import annotations

import sys
from pathlib import Path

import testbench  # noqa: F401  (first: pins the float kernels before numpy loads)
import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from cases import CASES, run_case  # noqa: E402


def main() -> None:
    arrays: dict[str, np.ndarray] = {}
    for name in CASES:
        for key, values in run_case(name).items():
            arrays[f"{name}|{key}"] = values
        print(name, file=sys.stderr)
    np.savez_compressed(HERE / "traces.npz", **arrays)


if __name__ == "__main__":
    main()
