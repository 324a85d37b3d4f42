"""The README's usage block and commands against the real parser (``testbench.cli``), and its
summary table against the rows that real runs print.

A subcommand or an option added to the parser and not to the README fails here, as does an
option the README shows that the parser does not have.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

from testbench.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")


def subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def options(parser: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """Long option -> its action (help left out)."""
    return {o: a for a in parser._actions for o in a.option_strings
            if o.startswith("--") and not isinstance(a, argparse._HelpAction)}


def indented_commands(text: str) -> list[str]:
    """Every indented ``testbench ...`` line of the README, with its continuation lines
    (indented further, or after a trailing backslash) joined, comments removed."""
    lines = text.splitlines()
    out: list[str] = []
    for i, line in enumerate(lines):
        command = line.strip()
        if command.startswith("pip ") and "&& testbench " in command:
            command = command.split("&& ", 1)[1]
        if not line.startswith("    ") or not command.startswith("testbench "):
            continue
        indent = len(line) - len(line.lstrip())
        j = i + 1
        while j < len(lines) and (command.endswith("\\") or (
                lines[j].strip() and len(lines[j]) - len(lines[j].lstrip()) > indent + 4
                and not lines[j].strip().startswith("testbench"))):
            command = command.rstrip("\\").rstrip() + " " + lines[j].strip()
            j += 1
        out.append(re.sub(r"\s+#.*$", "", command))
    return out


def usage_block() -> list[str]:
    """The synopsis lines of the block right after '## Usage'."""
    section = README.split("\n## Usage\n", 1)[1].split("\n\n`PLANT`", 1)[0]
    return indented_commands(section)


def resolve(words: list[str]) -> tuple[list[str], argparse.ArgumentParser]:
    """The subcommand path of ``testbench WORDS...`` and its parser."""
    parser, path = build_parser(), []
    for word in words:
        children = subcommands(parser)
        if word not in children:
            break
        parser, path = children[word], [*path, word]
    return path, parser


def bracketed(synopsis: str) -> set[str]:
    """The options and positionals a synopsis shows inside [...] (optional)."""
    depth, inside, token = 0, set(), ""
    for ch in synopsis + " ":
        if ch in " []|":
            if token and depth > 0:
                inside.add(token)
            token = ""
            depth += {"[": 1, "]": -1}.get(ch, 0)
        else:
            token += ch
    return inside


def test_the_usage_block_shows_every_subcommand_the_parser_has():
    shown = {tuple(resolve(shlex.split(line)[1:])[0]) for line in usage_block()}
    parser = build_parser()
    expected = set()
    for name, sub in subcommands(parser).items():
        children = subcommands(sub)
        expected |= {(name, child) for child in children} if children else {(name,)}
    assert expected - shown == set(), "subcommands missing from the README's usage block"
    assert shown - expected == set(), "the README's usage block shows subcommands the parser has not"


def test_every_option_the_readme_shows_exists_where_it_is_shown():
    synopses = usage_block() + [c for c in indented_commands(README) if "[" in c]
    assert len(synopses) >= 10
    for line in synopses:
        path, parser = resolve(shlex.split(line)[1:])
        known = options(parser)
        for option in re.findall(r"(?<![\w-])--[a-z][a-z-]*", line):
            assert option in known, f"README: `{line}`: testbench {' '.join(path)} has no {option}"


def test_the_run_synopsis_shows_every_run_option_optional_as_the_parser_has_it():
    (line,) = [line for line in usage_block() if line.startswith("testbench run ")]
    _, run = resolve(["run"])
    optional = bracketed(line)
    for option, action in options(run).items():
        assert re.search(rf"(?<![\w-]){option}(?![\w-])", line), f"the README's run synopsis does not show {option}"
        assert (option in optional) == (not action.required), f"{option}: optional is {not action.required}"
    (plant,) = [a for a in run._actions if a.dest == "plant"]
    assert plant.nargs == "?" and "PLANT" in optional
    # --ctrl defaults to the scenario's controller, so it is optional
    assert "--ctrl" in optional and options(run)["--ctrl"].default is None


def test_the_global_options_are_documented():
    for option in options(build_parser()):
        assert f"testbench {option}" in README or f"`{option}`" in README, option


@pytest.mark.parametrize("command", [c for c in indented_commands(README) if "[" not in c])
def test_every_command_in_the_readme_parses(command, capsys):
    """Each concrete command shown parses with the real parser (the tests that run them are
    those of its section; here an option renamed or removed is caught for all of them)."""
    try:
        build_parser().parse_args(shlex.split(command)[1:])
    except SystemExit as stop:
        pytest.fail(f"README: `{command}` does not parse: {capsys.readouterr().err.strip()}")
        raise stop


# --- the summary table ------------------------------------------------------------------------


def readme_summary_rows() -> set[str]:
    """The labels of ``## The summary``'s table (each `label` of a row's first cell)."""
    section = README.split("\n## The summary\n", 1)[1].split("\n## ", 1)[0]
    labels = set()
    for line in section.splitlines():
        if line.startswith("| "):
            first = re.split(r"(?<!\\)\|", line)[1]
            labels |= {label.replace("\\|", "|") for label in re.findall(r"`([^`]+)`", first)}
    return labels


RAISING = '''
class Raising:
    """Raises from its second call on: the run goes on, the calls are counted."""
    inputs, outputs, period, name = ("y",), ("delta",), 0.1, "raising"
    def reset(self):
        self.calls = 0
    def step(self, t, inputs):
        self.calls += 1
        if self.calls > 1:
            raise RuntimeError("raising on purpose")
        return [0.0]
'''


def printed_rows(*args: str, cwd: Path, code: int = 0) -> set[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run([sys.executable, "-m", "testbench.cli", "run", *args, "--no-record"],
                          capture_output=True, text=True, cwd=cwd, env=env, timeout=300)
    assert done.returncode == code, done.stderr
    rows = set()
    for line in done.stdout.splitlines():
        if not line.strip() or line.startswith(("recording:", "summary:", " ")):  # " ": a
            # block's entry (a requirement under `requirements`)
            continue
        rows.add(re.split(r"\s{2,}", line, maxsplit=1)[0])
    return rows


@pytest.fixture(scope="module")
def every_row_printed(tmp_path_factory):
    """The labels printed by real runs that, together, reach every kind of row."""
    from tests import reference_fmus

    tmp = tmp_path_factory.mktemp("summary")
    (tmp / "raising.py").write_text(RAISING)
    stair = reference_fmus.build("stair", 3, tmp)
    runs = {
        "mpc": printed_rows("--ctrl", "mpc-sloped", cwd=tmp),
        "lane-change": printed_rows("--scenario", "lane-change", "--ctrl", "pid", cwd=tmp),
        "tyre": printed_rows("dynamic-single-track", "--ctrl", "pid", "--duration", "0.5", cwd=tmp),
        # a controller that raises, in a run whose plant fails at 0.3 s (exit 1)
        "failing": printed_rows("--ctrl", "raising.py:Raising", "--set", "plant.fail_at_time=0.3",
                                "--duration", "1", cwd=tmp, code=1),
        "ended": printed_rows(str(stair), "--ctrl", "none", cwd=tmp),
    }
    return runs


def test_the_readme_lists_every_row_a_run_prints(every_row_printed):
    documented = readme_summary_rows()
    for run, rows in every_row_printed.items():
        assert rows - documented == set(), f"the {run} run prints rows the README's summary table lacks"


def test_every_row_the_readme_lists_is_printed_by_some_run(every_row_printed):
    printed = set().union(*every_row_printed.values())
    assert readme_summary_rows() - printed == set()
    assert {"failure", "ended by", "tyre peak slip", "max slack", "controller errors"} <= printed
