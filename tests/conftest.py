"""Shared fixtures: every test session builds the FMUs once, into its own cache directory."""

import os
import sys

# Bytecode caches (__pycache__, git-ignored) even where PYTHONDONTWRITEBYTECODE is set, as on
# this project's machines: without them every xdist worker compiles the project and rewrites
# the asserts of all 70 test modules anew (~5 s of CPU each), and each of the few hundred
# `python -m testbench` processes the tests start compiles the project anew (~0.1 s each).
sys.dont_write_bytecode = False
os.environ.pop("PYTHONDONTWRITEBYTECODE", None)

import pytest  # noqa: E402

import testbench  # noqa: F401,E402  (first of the project: pins the float kernels before numpy loads)


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory):
    """A fresh FMU cache for the session, so tests prove that a clean machine can build;
    the xdist workers of one session share it (each FMU is built once, not once a worker:
    builds write a temporary file and rename it into place, safe side by side)."""
    base = tmp_path_factory.getbasetemp()
    path = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "fmu-cache"
    path.mkdir(exist_ok=True)
    previous = os.environ.get("TESTBENCH_CACHE_DIR")
    os.environ["TESTBENCH_CACHE_DIR"] = str(path)
    yield path
    if previous is None:
        os.environ.pop("TESTBENCH_CACHE_DIR", None)
    else:
        os.environ["TESTBENCH_CACHE_DIR"] = previous
