"""``report.md``: every claim of the paper next to our figure and a verdict, then the data."""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass
from pathlib import Path

from testbench.studies.reproduce.evidence import (HOLDS, STUDY, VERDICTS, ClaimResult,
                                                  lane_change_metrics, overtake_metrics)
from testbench.studies.reproduce import sensitivity
from testbench.studies.reproduce.measures import DEFINITIONS, fmt_time
from testbench.studies.reproduce.studies import Figure, ReproduceSettings, TimingRow
from testbench.studies.reproduce.sweep import RunData


@dataclass
class ReportInputs:
    """What the report is made of."""

    out: Path
    targets: tuple[str, ...]
    settings: ReproduceSettings
    figures: list[Figure]
    runs: dict[str, RunData]
    claims: list[ClaimResult]
    timing: list[TimingRow]
    sweep_wall: float
    total_wall: float
    tuning_text: str | None = None
    command: str = ""
    tools: list[TimingRow] | None = None
    """Table II with ipopt / bonmin through CasADi, rebuilt per call (``table2_tools``)."""


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _rel(path: Path | None, out: Path) -> str:
    if path is None:
        return "-"
    try:
        return str(Path(path).resolve().relative_to(out.resolve()))
    except ValueError:
        return str(path)


def counts(claims: list[ClaimResult]) -> dict[str, int]:
    """How many claims got each verdict (every word of ``VERDICTS``, in its order)."""
    result = {word: 0 for word in VERDICTS}
    for c in claims:
        result[c.verdict] += 1
    return result


def render(inputs: ReportInputs) -> str:
    """The whole report as Markdown."""
    s = inputs.settings
    n = counts(inputs.claims)
    form = "reduced (CI)" if s.reduced else "full (the paper's settings)"
    lines = [
        "# Reproduction of Andersson & Strinnholm (KTH 2018), *Autonomous Highway Overtaking "
        "With Model Predictive Control*",
        "",
        f"Made by `{inputs.command or 'testbench reproduce'}`: the **{form}** form of "
        f"{', '.join(inputs.targets)}; {len(inputs.runs)} runs through `testbench.run` on "
        f"{s.workers} worker process(es), {inputs.sweep_wall:.1f} s for the runs and "
        f"{inputs.total_wall:.1f} s in all, on {platform.python_implementation()} "
        f"{platform.python_version()}, {os.cpu_count()} CPU(s). Every run is kept as a Rerun "
        f"recording under `runs/` (open one with `rerun runs/<name>.rrd` or `testbench view`).",
        "",
        "**Verdicts: " + ", ".join(f"{count} {word}" for word, count in n.items() if count) + ".**",
        "",
        "A verdict is one of: **holds** (our measure confirms the statement), **differs** (it "
        "contradicts it), **not shown** (the comparison is a tie in our runs, so the statement "
        "holds only by construction and shows nothing), **artefact of the window** (the paper's "
        "plot window ends the run before the event; the time measured in a longer run is given), "
        "**paper inconsistent** (the paper's own settings contradict the statement), **not "
        "checked** (its runs are not in this form). Figs. 8 and 9 are judged under each reading of "
        "the cost (`@R0`: eq. (12) as printed; `@R1`: eq. (11)'s input weight R = 1, `mpc.R`).",
        "",
        "## Claims",
        "",
        "| # | the paper says | measure | ours | verdict |",
        "|---|---|---|---|---|",
    ]
    for i, r in enumerate(inputs.claims, 1):
        c, o = r.claim, r.outcome
        verdict = f"**{o.verdict}**" + (f": {o.reason}" if o.reason else "")
        tag = " (CI)" if c.structural else ""
        lines.append(f"| {i}. `{r.key}`{tag} | {_cell(c.where)}: \"{_cell(c.quote)}\" | "
                     f"{_cell(c.measure)} | {_cell(o.measured)} | {_cell(verdict)} |")
    lines += ["", "(CI) marks the structural claims the reduced form asserts in the test suite.", ""]
    lines += _readings_section(inputs.claims)
    lines += ["## Measures", "", DEFINITIONS]

    for figure in inputs.figures:
        lines += _figure_section(figure, inputs)
    if "fig10" in inputs.targets and s.sensitivity:
        lines += sensitivity.section(inputs.runs, s)
    if inputs.timing:
        lines += _timing_section(inputs)
    if inputs.tools:
        lines += _tools_section(inputs)
    if inputs.tuning_text:
        lines += ["## PID tuning with python-control", "",
                  "![PID step responses](pid-tuning.png)", "",
                  "Data: [pid-tuning.csv](pid-tuning.csv). Output of `testbench tune pid "
                  "--scenario lane-change`:", "", "```", inputs.tuning_text, "```", ""]
    lines += _notes(inputs)
    return "\n".join(lines) + "\n"


def _readings_section(claims: list[ClaimResult]) -> list[str]:
    """Claim by claim: the verdict under each reading of the cost, and which reproduces the paper."""
    by_id: dict[str, dict[float, ClaimResult]] = {}
    for r in claims:
        if r.reading is not None:
            by_id.setdefault(r.claim.id, {})[r.reading] = r
    if not by_id:
        return []
    readings = sorted({R for row in by_id.values() for R in row})
    lines = ["## Which reading of the cost reproduces the paper (Figs. 8 and 9)", "",
             "Eq. (11), quoted from Cannon, weighs the inputs (`||u||^2_R`); eq. (12) as printed "
             "drops that term. `mpc.R` is that weight: R = 0 is eq. (12) as printed, where q only "
             "scales the cost and has no effect.", "",
             "| claim | " + " | ".join(f"R = {R:g}" for R in readings) + " | reproduced by |",
             "|---|" + "---|" * len(readings) + "---|"]
    for cid, row in by_id.items():
        cells = [row[R].verdict if R in row else "-" for R in readings]
        holding = [f"R = {R:g}" for R in readings if R in row and row[R].verdict == HOLDS]
        if len(holding) == len(readings):
            which = "both readings" if len(readings) == 2 else "every reading"
        elif holding:
            which = ", ".join(holding)
        else:
            which = "neither (" + "; ".join(sorted(set(cells))) + ")"
        lines.append(f"| `{cid}` | " + " | ".join(cells) + f" | {which} |")
    lines.append("")
    return lines


def _figure_section(figure: Figure, inputs: ReportInputs) -> list[str]:
    overtake = figure.name == "fig10"
    lines = [f"## {figure.title}", "", f"![{figure.name}]({figure.name}.png)", "",
             f"Data: [{figure.name}.csv]({figure.name}.csv) (time and y of each curve).", ""]
    if overtake:
        lines += ["| curve | beside lead (y >= 6.75 m) | y max | first peak | after peak | excess "
                  "variation | reversals | min clearance | end y | compute | recording |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
    else:
        lines += ["| curve | t50 | t95 | settled (2 %) | overshoot | excess variation | reversals | "
                  "compute | recording |", "|---|---|---|---|---|---|---|---|---|"]
    rows = [(c.label, c.spec) for c in figure.curves + figure.extra]
    for label, spec in rows:
        run = inputs.runs[spec.key]
        rec = _rel(run.recording, inputs.out)
        if overtake:
            x = overtake_metrics(run)
            peak = "none" if x.peak_time is None else f"{x.peak_y:.3f} m at {x.peak_time:.2f} s"
            lines.append(f"| {label} | {fmt_time(x.pass_time)} | {x.y_max:.3f} m | {peak} | "
                         f"{x.after_peak:.3f} m | {x.excess:.3f} m | "
                         f"{x.reversals} | {x.clearance:.2f} m | {x.y_end:.3f} m | "
                         f"{1e3 * x.compute:.3g} ms | `{rec}` |")
        else:
            x = lane_change_metrics(run)
            lines.append(f"| {label} | {fmt_time(x.t50)} | {fmt_time(x.t95)} | {fmt_time(x.settle)} | "
                         f"{x.overshoot:.3f} m | {x.excess:.3f} m | {x.reversals} | "
                         f"{1e3 * x.compute:.3g} ms | `{rec}` |")
    lines.append("")
    return lines


def _timing_section(inputs: ReportInputs) -> list[str]:
    s = inputs.settings
    lines = ["## Table II: calculation time of the 12 s overtake", "",
             "![table2](table2.png)", "",
             f"Data: [table2.csv](table2.csv). Ours: the sum of the controller's wall times over the run "
             f"(its `step` calls only), best of {s.timing_repeats} run(s) (median beside it), measured "
             f"while {s.workers} worker process(es) shared the machine. QP iterations are DAQP's "
             f"active-set iterations summed over the run: they do not depend on the machine.", "",
             "| constraint type | paper [s] | ours, best [s] | ours, median [s] | ours / paper | calls "
             "| QPs solved | QP iterations | ours per call |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in inputs.timing:
        lines.append(f"| {r.label} | {r.paper:.2f} | {r.ours:.4f} | {r.median:.4f} | 1/{1 / r.ratio:.0f} "
                     f"| {r.calls} | {r.qp_solves:.0f} | {r.iterations:.0f} | {r.per_call_ms:.3g} ms |")
    lines.append("")
    return lines


def _tools_section(inputs: ReportInputs) -> list[str]:
    """Table II with the general-purpose solvers, and which orderings depend on the tools."""
    from testbench.studies.reproduce.claims_table2 import tool_orderings
    from testbench.studies.reproduce.evidence import Evidence
    from testbench.studies.reproduce.table2_tools import PAPER_CALLS

    s = inputs.settings
    lines = ["### Table II with the thesis' kind of tools: ipopt and bonmin through CasADi", "",
             "Our default solvers are this project's design: the QP condensed once and DAQP "
             "hot-started, the ellipse as sequential DAQP QPs, the MIQP reduced exactly to the "
             "straight edge's QP (the binaries are fixed by the known x(k)). Its orderings come from "
             "that design. Here the same overtake runs with `--set mpc.solver=ipopt` (dynamic edges, "
             "elliptical NLP) or `bonmin` (the big-M MIQP of eqs. (18)-(22) with real binaries, "
             "branch and bound, as the thesis' YALMIP/bnb model) and `--set mpc.rebuild=true`: the "
             "problem is formulated and handed to the solver anew at every call, as YALMIP did. "
             f"Runs of {s.tools_duration:g} s; times are of the {PAPER_CALLS} calls of the 12 s "
             "overtake (measured over them in a 12 s run, else the median call x "
             f"{PAPER_CALLS}). Data: [table2-tools.csv](table2-tools.csv).", "",
             "| constraint type | solver | paper [s] | ours, 40 calls [s] | ours per call | calls run "
             "| ours / paper |", "|---|---|---|---|---|---|---|"]
    for r in inputs.tools:
        lines.append(f"| {r.label} | {r.solver} | {r.paper:.2f} | {r.ours:.3g} | "
                     f"{1e3 * r.ours / PAPER_CALLS:.3g} ms | {r.calls} | x{r.ratio:.2g} |")
    ev = Evidence(inputs.runs, s, inputs.timing, tools=inputs.tools)
    word = {True: "holds", False: "differs", None: "not run"}
    lines += ["", "Which of Table II's orderings depend on the tools:", "",
              "| ordering (claim) | DAQP, built once | CasADi, rebuilt per call | depends on the tools |",
              "|---|---|---|---|"]
    for cid, text, daqp, tools in tool_orderings(ev):
        depends = "-" if None in (daqp, tools) else ("**yes**" if daqp != tools else "no")
        lines.append(f"| {text} (`{cid}`) | {word[daqp]} | {word[tools]} | {depends} |")
    lines.append("")
    return lines


def _notes(inputs: ReportInputs) -> list[str]:
    return [
        "## Decisions and caveats",
        "",
        "- Runs: the plant is the kinematic bicycle FMU stepped at 0.01 s, the controllers at "
        "their own period (PID 0.1 s, an MPC at its sample time T, so Fig. 9's pairs change both); "
        "the controller's output reaches the plant in the tick it is computed (`latency = zero`, the "
        "paper's assumption).",
        "- Settings the paper prints (q, N, T, the PID gains of Table I) are passed to each run as "
        "overrides; the limits are the scenarios': Figs. 8/9 only |delta| <= pi/8 (sec. V-B), Fig. 10 "
        "all of eq. (25), including the 0.05 rad/s rate limit that makes the overtake's steering slow.",
        f"- The cost is eq. (15) plus a {STUDY.r_last:g} weight on the last input (`mpc.r_last`; "
        "no cost term of eq. (12) sees it, so without it the QP is only semi-definite), and, in "
        "the R = 1 reading, eq. (11)'s R ||u||^2 on every input (`mpc.R`).",
        _xs_note(inputs),
        "- The paper shows figures, not numbers (except Tables I and II), so each verdict compares "
        "our measure with the paper's words; thresholds are in the measure column.",
        "- Compute times are wall times of one process on a shared machine; they vary by some "
        "tens of percent between runs, which matters only for the close Table II orderings.",
        "",
    ]


def _xs_note(inputs: ReportInputs) -> str:
    note = ("- x_s of eq. (1) reads v in km/h: 58.3 m at 30 m/s (in m/s it would be 4.5 m, shorter than "
            "a car). With it the 50 m start gap is already inside x_s, which contradicts \"This distance "
            "xs will determine when the controller will commence the overtaking\".")
    if "fig10" in inputs.targets and inputs.settings.sensitivity:
        note += (" *Sensitivity: the reading of eq. (1) and the start gap* runs Fig. 10 under both "
                 "readings and with a 100 m gap (the `XS-` claims).")
    return note


def write(inputs: ReportInputs) -> Path:
    path = inputs.out / "report.md"
    path.write_text(render(inputs), encoding="utf-8")
    return path
