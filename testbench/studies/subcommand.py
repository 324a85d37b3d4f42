"""The shape of a ``testbench`` subcommand, shared by the command line and the studies.

A subcommand is registered the same way whatever it does: its name and help line, a
function that adds its arguments (cheap: argparse only), and the dotted name of the
function that runs it, imported only when it runs. So ``testbench --help`` and
``testbench list`` never load what ``testbench sweep`` or ``testbench tune`` need.
"""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any


def no_arguments(parser: argparse.ArgumentParser) -> None:
    """For a subcommand that takes none."""


@dataclass(frozen=True)
class Subcommand:
    """One entry of the command line's table of subcommands."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None] = no_arguments
    runs: str = ""
    """``module:function`` taking the parsed arguments and returning the exit code."""
    description: str | None = None
    children: tuple[Subcommand, ...] = ()
    """Nested subcommands (``testbench fmu build``); then ``runs`` is empty."""

    def add_to(self, subparsers: Any) -> argparse.ArgumentParser:
        """Add this subcommand (and its children) to an ``add_subparsers()`` object."""
        parser = subparsers.add_parser(self.name, help=self.help, description=self.description)
        self.add_arguments(parser)
        if self.children:
            nested = parser.add_subparsers(dest=f"{self.name}_command", required=True,
                                           metavar="COMMAND")
            for child in self.children:
                child.add_to(nested)
        else:
            parser.set_defaults(func=self)
        return parser

    def load(self) -> Callable[[argparse.Namespace], int]:
        """The function that runs the subcommand, its module imported now."""
        module, _, function = self.runs.partition(":")
        return getattr(importlib.import_module(module), function)

    def __call__(self, args: argparse.Namespace) -> int:
        """Import the function that runs the subcommand, now that it runs, and call it."""
        return self.load()(args)


def register_all(subparsers: Any, subcommands: tuple[Subcommand, ...]) -> None:
    """Add every entry of a table of subcommands."""
    for subcommand in subcommands:
        subcommand.add_to(subparsers)


def one_line(error: BaseException | str) -> str:
    """A message on one line (an FMU's log text may bring its own line breaks)."""
    return " ".join(part.strip() for part in str(error).splitlines() if part.strip())
