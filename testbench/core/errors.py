"""Exceptions of the testbench, grouped by who is at fault.

The CLI maps them to exit codes: a ``ScenarioError`` or ``ModelError`` (bad input, found
before the run) exits with 2, a ``RunError`` (something broke while running) or a
``HostError`` (this machine lacks what the command needs) with 1. Every
message is one line that names the file, field or variable and says what to do.
"""

from __future__ import annotations


class TestbenchError(Exception):
    """Base of every error the testbench raises on purpose."""

    exit_code = 1


class ScenarioError(TestbenchError, ValueError):
    """The user's scenario, command line or settings are wrong."""

    exit_code = 2


class ModelError(TestbenchError, ValueError):
    """A plant model (FMU or Python) is broken, missing or cannot be loaded."""

    exit_code = 2


class RunError(TestbenchError, RuntimeError):
    """The simulation failed while it ran (a model step failed, a signal became NaN, ...)."""

    exit_code = 1


class HostError(TestbenchError, RuntimeError):
    """This machine lacks what the command needs: no display for the viewer, a viewer that
    does not start, a port that is taken. Nobody's input is wrong; another way may work."""

    exit_code = 1
