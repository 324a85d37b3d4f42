"""Verdicts as a JUnit XML report, the format every CI reads: a test suite per run, a test
case per requirement, a violation as its failure (robustness and time of violation)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from testbench.requirements.requirement import Verdict


@dataclass(frozen=True)
class SuiteRun:
    """One run's verdicts: ``name`` the suite (scenario/controller), ``failure`` the run's
    own error if it failed midway (an error test case ``run``), ``seconds`` its wall time."""

    name: str
    verdicts: Sequence[Verdict]
    failure: str | None = None
    seconds: float = 0.0


def failure_message(v: Verdict) -> str:
    """``robustness -2.31 (violated at t = 3.42 s)``: what a failed test case says."""
    when = "" if v.violated_at is None else f" (violated at t = {v.violated_at:.6g} s)"
    return f"robustness {v.robustness:.6g}{when}"


def junit_xml(runs: Sequence[SuiteRun]) -> ET.ElementTree:
    """The report: ``<testsuites>`` with one ``<testsuite>`` per run."""
    root = ET.Element("testsuites")
    totals = {"tests": 0, "failures": 0, "errors": 0}
    for run in runs:
        failed = [v for v in run.verdicts if not v.holds]
        counts = {"tests": len(run.verdicts) + (run.failure is not None),
                  "failures": len(failed), "errors": int(run.failure is not None)}
        suite = ET.SubElement(root, "testsuite", name=run.name, skipped="0",
                              time=f"{run.seconds:.3f}", **{k: str(n) for k, n in counts.items()})
        for v in run.verdicts:
            case = ET.SubElement(suite, "testcase", classname=run.name, name=v.name, time="0")
            if not v.holds:
                failure = ET.SubElement(case, "failure", message=failure_message(v),
                                        type="RequirementViolated")
                failure.text = f"{v.formula}: {failure_message(v)}"
        if run.failure is not None:
            case = ET.SubElement(suite, "testcase", classname=run.name, name="run", time="0")
            ET.SubElement(case, "error", message=run.failure, type="RunFailed")
        for key in totals:
            totals[key] += counts[key]
    for key, n in totals.items():
        root.set(key, str(n))
    return ET.ElementTree(root)


def write_junit(path: str | Path, runs: Sequence[SuiteRun]) -> Path:
    """Write the report to ``path`` (its directory made); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tree = junit_xml(runs)
    ET.indent(tree)
    tree.write(path, encoding="utf-8", xml_declaration=True)
    return path
