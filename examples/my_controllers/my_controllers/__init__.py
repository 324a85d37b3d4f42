"""Example controllers for the testbench, installed as a package (see pyproject.toml)."""
