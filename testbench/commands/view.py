"""``testbench view``: open a recording in the Rerun viewer."""

from __future__ import annotations

import argparse

from testbench.recording import open_viewer


def view_command(args: argparse.Namespace) -> int:
    open_viewer(args.recording)
    return 0
