"""Record the golden traces that ``tests/test_golden.py`` holds the code to, bit for bit.

Run from the project root only when a change of behaviour is deliberate:

    python tests/golden/record.py

It writes ``tests/golden/traces.npz``: for each case, every signal of the run and every
scalar diagnostic of every block, as float64 arrays.
"""

from __future__ import annotations

import sys
from pathlib import Path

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
