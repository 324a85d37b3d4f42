"""Shared fixtures: every test session builds the FMUs once, into its own cache directory."""

import os

import pytest

import testbench  # noqa: F401  (first: pins the float kernels before numpy loads)


@pytest.fixture(scope="session", autouse=True)
def fmu_cache(tmp_path_factory):
    """A fresh FMU cache for the session, so tests prove that a clean machine can build."""
    path = tmp_path_factory.mktemp("fmu-cache")
    previous = os.environ.get("TESTBENCH_CACHE_DIR")
    os.environ["TESTBENCH_CACHE_DIR"] = str(path)
    yield path
    if previous is None:
        os.environ.pop("TESTBENCH_CACHE_DIR", None)
    else:
        os.environ["TESTBENCH_CACHE_DIR"] = previous
