"""Pack the system of examples/multi.toml, its FMUs inside, into one SSP 1.0 file.

    python examples/write_ssp.py multi.ssp
    testbench run multi.ssp --scenario examples/multi.toml
"""

import sys
from pathlib import Path

from testbench.config.scenario import load_scenario
from testbench.config.ssp import write_ssp

scenario = load_scenario(Path(__file__).with_name("multi.toml"))
print(write_ssp(scenario, scenario.system, sys.argv[1] if len(sys.argv) > 1 else "multi.ssp"))
