"""What the core subcommands do, one module each: ``testbench.cli`` imports a subcommand's
module only when it runs, so ``testbench list`` loads neither the run's assembly nor the
FMU tools, and ``testbench --help`` none of them.
"""
