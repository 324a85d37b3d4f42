"""testbench: FMU co-simulation of vehicle controllers, every signal recorded to Rerun.

``testbench.run(...)`` is the Python API of ``testbench run``; it loads lazily so that
importing a small part (``testbench.core.errors``) does not load fmpy, casadi or rerun.
"""

from typing import Any

from testbench import float_kernels

float_kernels.pin()  # before anything loads numpy: the same bits on every x86-64 machine

from testbench.core.errors import ModelError, RunError, ScenarioError, TestbenchError

__all__ = ["ModelError", "RunError", "RunResult", "ScenarioError", "TestbenchError", "run"]


def __getattr__(name: str) -> Any:
    if name in ("run", "RunResult"):
        from testbench.assembly import runner

        return getattr(runner, name)
    raise AttributeError(f"module 'testbench' has no attribute {name!r}")
