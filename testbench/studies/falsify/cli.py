"""The ``falsify`` subcommand's arguments (argparse only: the search loads when it runs)."""

from __future__ import annotations

import argparse

from testbench.studies.subcommand import Subcommand


def add_falsify_arguments(falsify: argparse.ArgumentParser) -> None:
    falsify.add_argument("study", help="falsification study (TOML; format: "
                                       "testbench/studies/falsify/study.py)")
    falsify.add_argument("--out", metavar="DIR",
                         help="output directory (default: STUDY-falsify/ beside the study)")
    falsify.add_argument("--workers", type=int, metavar="N",
                         help="worker processes (default: the usable cores; 0: this process)")
    falsify.add_argument("--dask", metavar="local|ADDRESS",
                         help="run on Dask: 'local' starts a LocalCluster of --workers "
                              "processes; tcp://HOST:PORT uses that cluster")
    falsify.add_argument("--budget", type=int, metavar="N",
                         help="runs per method (overrides [falsify] budget)")
    falsify.add_argument("--seed", type=int, metavar="N", help="overrides [falsify] seed")
    falsify.add_argument("--baseline", choices=["random", "none"],
                         help="compare with random sampling on the same budget (default: "
                              "[falsify] baseline, 'random')")
    falsify.add_argument("--stop-at-violation", action="store_true",
                         help="stop each method at its first violation")
    falsify.add_argument("--quiet", action="store_true", help="no progress bar, no summary")


FALSIFY = Subcommand(
    "falsify", "search scenario fields for the run that violates a requirement",
    add_falsify_arguments, "testbench.commands.falsify:falsify_command",
    description="Minimise a requirement's robustness over ranges of scenario fields with a "
                "nevergrad optimiser (and random sampling on the same budget, to compare); "
                "write the worst point as a scenario file, its recording and a convergence "
                "plot. Exit 3 when a violation was found, 0 when none.")
