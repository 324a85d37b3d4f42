"""Two processes that build the same FMU into one cache at once (parallel tests, sweep
workers, two terminals) both get a whole, loadable FMU: each builds in its own temp dir and
renames its zip into place atomically, so neither ever sees the other's half-written file."""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from fmpy.validation import validate_fmu

from testbench.fmi.build import find_c_compiler

BUILD = ("from testbench.fmi.build import cached_fmu; "
         "from testbench.assembly.plants import load_plant; "
         "path = cached_fmu('kinematic-bicycle', 3); "
         "plant = load_plant(str(path)); plant.close(); print(path)")


@pytest.mark.skipif(find_c_compiler() is None, reason="needs a C compiler")
def test_two_processes_building_one_fmu_at_once_both_load_it(tmp_path):
    env = dict(os.environ, TESTBENCH_CACHE_DIR=str(tmp_path))
    builders = [subprocess.Popen([sys.executable, "-c", BUILD], env=env, text=True,
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE)
                for _ in range(2)]
    results = [b.communicate(timeout=300) for b in builders]
    for b, (out, err) in zip(builders, results):
        assert b.returncode == 0, err
    paths = {Path(out.strip()) for out, _ in results}
    assert len(paths) == 1
    (path,) = paths
    assert validate_fmu(str(path)) == []
    # No temp file left: only the FMU and what the cache keeps beside it (its parsed
    # description, the sources' hash stamps, its extracted files).
    kept = {path.name, path.name + ".description", f"{path.name.split('-fmi')[0]}-fmi3.stamps",
            path.name + ".files"}
    assert {p.name for p in path.parent.iterdir()} <= kept
