"""The paper's experiments as run specs, and their figures and CSV files.

Fig. 8 (lane change, q sweep), Fig. 9 (lane change, (N, T) sweep), Fig. 10 (the four
overtaking formulations) and Table II (their computation times). Every setting the paper
prints is passed to the run explicitly as an override, so a change of a built-in scenario's
defaults cannot silently change the reproduction; what the paper leaves to the scenario
(limits of eq. (25), plant parameters) comes from ``lane-change.toml`` / ``overtake.toml``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from testbench.core.errors import RunError, ScenarioError
from testbench.studies.reproduce.sweep import RunData, RunSpec
from testbench.studies.tuning.design import PAPER_GAINS

PAPER_Q = (0.01, 1.0, 100.0, 10000.0)
"""Fig. 8: q22 of Q, with N = 10, T = 0.1."""
PAPER_HORIZONS = ((50, 0.02), (20, 0.05), (10, 0.1), (5, 0.2), (4, 0.5))
"""Fig. 9: (N, T) pairs, q = 1."""
FORMULATIONS = ("mpc-mixed-integer", "mpc-elliptical", "mpc-straight", "mpc-sloped")
"""Fig. 10, in the paper's legend order."""
FORMULATION_LABELS = {
    "mpc-mixed-integer": "Mixed integer",
    "mpc-elliptical": "Elliptical",
    "mpc-straight": "Straight edge",
    "mpc-sloped": "Sloped edge",
}
TABLE_II_LABELS = {
    "mpc-mixed-integer": "Mixed Integer",
    "mpc-elliptical": "Elliptical",
    "mpc-straight": "Dynamic, Straight",
    "mpc-sloped": "Dynamic, Sloped",
}
PAPER_TABLE_II = {
    "mpc-mixed-integer": 3.22,
    "mpc-elliptical": 20.02,
    "mpc-straight": 1.78,
    "mpc-sloped": 1.85,
}
"""Table II: calculation time (s) of the 12 s overtake."""
OVERTAKE_MPC = ("mpc.N=15", "mpc.T=0.3", "mpc.q=1.0")
"""Fig. 10's N, T and q; the limits of eq. (25) are in overtake.toml."""
READINGS = (0.0, 1.0)
"""Figs. 8/9 run under both readings of the cost: R = 0 (eq. (12) as printed) and R = 1
(eq. (11)'s input term ||u||^2_R, which eq. (12) drops)."""
LONG_LANE_CHANGE = 4.0
"""s: Fig. 9's largest-T pair is also run this long, to give its t95 beyond the 1.5 s window."""
RATE_LIMIT_HALVED = 0.025
"""Discussion experiment: eq. (25c)'s 0.05 rad/s rate limit halved."""
THETA_LIMIT_HALVED = math.pi / 8
"""Discussion experiment: eq. (25d)'s pi/4 heading limit halved."""


@dataclass
class ReproduceSettings:
    """Which points a reproduction runs: the paper's (full) or a reduced set for CI."""

    reduced: bool = False
    q_values: tuple[float, ...] = PAPER_Q
    horizons: tuple[tuple[int, float], ...] = PAPER_HORIZONS
    readings: tuple[float, ...] = READINGS
    """The input weights R of eq. (11) Figs. 8 and 9 run under (0 = eq. (12) as printed)."""
    overtake_duration: float = 12.0
    """Length of the Fig. 10 runs (s). The reduced form keeps 12 s: a run takes about 0.05 s
    and the return to the right lane, which the claims need, happens after 10 s."""
    timing_repeats: int = 10
    """Runs of each formulation for Table II (the median compute time is reported)."""
    discussion: bool = True
    """Also run the limit experiments of section VI-B (rate and heading limits halved)."""
    sensitivity: bool = True
    """Also run Fig. 10 under the m/s reading of eq. (1) and a 100 m start gap (``sensitivity.py``);
    12 short runs, so the reduced form keeps them."""
    tools_duration: float | None = 12.0
    """Length of Table II's runs with the general-purpose solvers through CasADi (ipopt,
    bonmin; the problem built anew at every call, as YALMIP): s, None = not run. bonmin
    takes about 2 s per call, so the reduced form runs only the first calls."""
    workers: int = 2
    progress: bool = True

    @classmethod
    def reduced_form(cls, **changes: object) -> "ReproduceSettings":
        """CI's form: every q of Fig. 8 (the lane changes are cheap), (N, T) in {(10, 0.1),
        (4, 0.5)}, three timing runs, 0.9 s of
        Table II with the CasADi solvers."""
        base = dict(reduced=True, horizons=((10, 0.1), (4, 0.5)),
                    timing_repeats=3, discussion=False, tools_duration=0.9)
        base.update(changes)
        return cls(**base)

    def check(self) -> None:
        if self.workers < 1:
            raise ScenarioError(f"workers = {self.workers}: need at least 1")
        if self.timing_repeats < 1:
            raise ScenarioError(f"timing repeats = {self.timing_repeats}: need at least 1")
        if not self.readings or any(not (math.isfinite(r) and r >= 0.0) for r in self.readings):
            raise ScenarioError(f"readings = {self.readings}: need input weights R >= 0, e.g. (0, 1)")
        if self.tools_duration is not None and not self.tools_duration > 0:
            raise ScenarioError(f"tools duration = {self.tools_duration}: must be > 0 s, or None")
        if not self.overtake_duration > 0:
            raise ScenarioError(f"overtake duration = {self.overtake_duration}: must be > 0 s")


# --- specs -----------------------------------------------------------------------------------


def lane_change_mpc(N: int, T: float, q: float, R: float = 0.0,
                    duration: float | None = None) -> RunSpec:
    """A Fig. 8/9 run; R = 0 (eq. (12) as printed) adds no override, so its key and run are
    the same as before eq. (11)'s reading existed."""
    key = f"lane-change-mpc-N{N}-T{T:g}-q{q:g}" + (f"-R{R:g}" if R else "")
    overrides = (f"mpc.N={N}", f"mpc.T={T!r}", f"mpc.q={float(q)!r}")
    if R:
        overrides += (f"mpc.R={float(R)!r}",)
    if duration is not None:
        key += f"-{duration:g}s"
    return RunSpec(key, "mpc", "lane-change", overrides, duration)


def lane_change_pid() -> RunSpec:
    """The PID of Table I; its gains are written into the run as the paper prints them (a
    ``RunSpec`` is text: it names the run and travels to the worker processes)."""
    gains = tuple(f"pid.{name}={getattr(PAPER_GAINS, name)!r}" for name in ("kc", "ki", "kd"))
    return RunSpec("lane-change-pid-table1", "pid", "lane-change", gains)


def overtake(controller: str, duration: float, repeat: int = 1, extra: tuple[str, ...] = (),
             tag: str = "") -> RunSpec:
    """An overtake run; repeats of one run differ only by key (each is run and timed anew)."""
    key = f"overtake-{controller}{tag}" + (f"-repeat{repeat}" if repeat > 1 else "")
    return RunSpec(key, controller, "overtake", OVERTAKE_MPC + extra, duration)


@dataclass(frozen=True)
class Curve:
    """One line of a figure: its legend, its run and its CSV column."""

    label: str
    spec: RunSpec
    column: str


@dataclass
class Figure:
    """One of the paper's figures as curves plus the axes the paper drew."""

    name: str
    title: str
    curves: list[Curve]
    xlim: tuple[float, float]
    ylim: tuple[float, float] = (2.0, 8.0)
    extra: list[Curve] = field(default_factory=list)
    """Runs the claims need that the figure does not draw (listed in the report's table)."""

    def specs(self) -> list[RunSpec]:
        return [c.spec for c in self.curves] + [c.spec for c in self.extra]


def reading_name(name: str, R: float) -> str:
    """A figure's name under a reading: ``fig8`` at R = 0 (eq. (12)), ``fig8-R1`` at R = 1."""
    return name if not R else f"{name}-R{R:g}"


def reading_label(R: float) -> str:
    return "R = 0, eq. (12) as printed" if not R else f"R = {R:g}, eq. (11)'s input weight"


def fig8(settings: ReproduceSettings, R: float = 0.0) -> Figure:
    curves = [Curve(f"Q = {q:g}", lane_change_mpc(10, 0.1, q, R), f"y_q{q:g}") for q in settings.q_values]
    curves.append(Curve("PID control", lane_change_pid(), "y_pid"))
    return Figure(reading_name("fig8", R), f"Fig. 8: MPC (N = 10, T = 0.1) for several Q, and PID "
                  f"({reading_label(R)})", curves, (0.0, 1.5))


def fig9(settings: ReproduceSettings, R: float = 0.0) -> Figure:
    curves = [Curve(f"N = {N} T = {T:g}", lane_change_mpc(N, T, 1.0, R), f"y_N{N}_T{T:g}")
              for N, T in settings.horizons]
    curves.append(Curve("PID control", lane_change_pid(), "y_pid"))
    N, T = max(settings.horizons, key=lambda p: p[1])
    extra = [Curve(f"N = {N} T = {T:g}, {LONG_LANE_CHANGE:g} s run (not drawn)",
                   lane_change_mpc(N, T, 1.0, R, LONG_LANE_CHANGE), f"y_N{N}_T{T:g}_long")]
    return Figure(reading_name("fig9", R), f"Fig. 9: MPC (q = 1) for several (N, T), and PID "
                  f"({reading_label(R)})", curves, (0.0, 1.5), extra=extra)


def fig10(settings: ReproduceSettings) -> Figure:
    d = settings.overtake_duration
    curves = [Curve(FORMULATION_LABELS[c], overtake(c, d), f"y_{c.removeprefix('mpc-').replace('-', '_')}")
              for c in FORMULATIONS]
    extra = []
    if settings.discussion:
        extra = [Curve(f"Sloped edge, rate limit {RATE_LIMIT_HALVED:g} rad/s (not drawn)",
                       overtake("mpc-sloped", d, extra=(f"mpc.delta_rate_max={RATE_LIMIT_HALVED!r}",),
                                tag=f"-rate{RATE_LIMIT_HALVED:g}"), "y_sloped_rate"),
                 Curve("Sloped edge, |theta| <= pi/8 (not drawn)",
                       overtake("mpc-sloped", d, extra=(f"mpc.theta_max={THETA_LIMIT_HALVED!r}",),
                                tag="-theta-pi8"), "y_sloped_theta")]
    return Figure("fig10", "Fig. 10: the four overtaking constraint types", curves, (0.0, d),
                  extra=extra)


def table2_specs(settings: ReproduceSettings) -> dict[str, list[RunSpec]]:
    """Every timed run of each formulation; the first is Fig. 10's run itself."""
    d = settings.overtake_duration
    return {c: [overtake(c, d, r) for r in range(1, settings.timing_repeats + 1)] for c in FORMULATIONS}


# --- CSV and plots -----------------------------------------------------------------------------


def figure_columns(figure: Figure, runs: dict[str, RunData]) -> dict[str, np.ndarray]:
    """time + one y column per curve; every run of a figure shares one time grid."""
    first = runs[figure.curves[0].spec.key]
    columns = {"time": first.times}
    for curve in figure.curves:
        run = runs[curve.spec.key]
        if len(run.times) != len(first.times) or not np.array_equal(run.times, first.times):
            raise RunError(f"{figure.name}: run '{curve.spec.key}' ended at {run.times[-1]:g} s, "
                           f"not with the others at {first.times[-1]:g} s "
                           f"({run.failure or 'different time grid'})")
        columns[curve.column] = run.y
    return columns


def write_columns(columns: dict[str, np.ndarray], path: Path) -> None:
    """CSV with full float precision (repr), so the data read back equals the run's arrays."""
    names = list(columns)
    n = max(len(v) for v in columns.values())
    with path.open("w", encoding="utf-8") as f:
        f.write(",".join(names) + "\n")
        for i in range(n):
            f.write(",".join(repr(float(columns[k][i])) if i < len(columns[k]) else "" for k in names))
            f.write("\n")


def read_columns(path: Path) -> dict[str, np.ndarray]:
    """Read a CSV written by ``write_columns`` back into arrays."""
    with path.open(encoding="utf-8") as f:
        names = f.readline().strip().split(",")
        rows = [line.rstrip("\n").split(",") for line in f if line.strip()]
    return {name: np.array([float(r[i]) for r in rows if r[i] != ""]) for i, name in enumerate(names)}


def plot_figure(figure: Figure, runs: dict[str, RunData], path: Path) -> None:
    """y(t) with the paper's axes (widened only if our data leave them) and legend."""
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(7.0, 4.6), layout="constrained")
    ax = fig.subplots()
    lo, hi = figure.ylim
    styles = ("-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 1)))
    for i, curve in enumerate(figure.curves):
        run = runs[curve.spec.key]
        # Distinct dashes, so that coinciding curves (ours often do) stay visible.
        if curve.column == "y_pid":
            ax.plot(run.times, run.y, label=curve.label, lw=1.3, color="black")
        else:
            ax.plot(run.times, run.y, label=curve.label, lw=1.6, ls=styles[i % len(styles)])
        lo, hi = min(lo, float(run.y.min()) - 0.1), max(hi, float(run.y.max()) + 0.1)
    ax.set_xlim(*figure.xlim)
    ax.set_ylim(lo, hi)
    ax.set_xlabel("Time [s]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right" if figure.name != "fig10" else "lower center", fontsize=9)
    ax.set_title(figure.title, fontsize=10)
    fig.savefig(path, dpi=130)


@dataclass
class TimingRow:
    """One line of Table II."""

    controller: str
    label: str
    paper: float
    """s."""
    ours: float
    """Best (smallest) compute time over the repeats (s): the ``timeit`` convention, since load
    from other processes on a shared machine only ever adds time."""
    samples: list[float]
    calls: int
    iterations: float = math.nan
    """QP (active-set) iterations of the whole run, summed over calls: deterministic, unlike time."""
    qp_solves: float = math.nan
    """QPs solved over the run (the elliptical NLP solves several per call)."""
    solver: str = "daqp"
    """Who solved the calls: "daqp" (this project's design), or "ipopt"/"bonmin" through
    CasADi with the problem built anew at every call (``table2_tools``)."""

    @property
    def median(self) -> float:
        return float(np.median(self.samples))

    @property
    def ratio(self) -> float:
        """Ours / paper's."""
        return self.ours / self.paper

    @property
    def per_call_ms(self) -> float:
        return 1e3 * self.ours / max(self.calls, 1)


def table2_rows(specs: dict[str, list[RunSpec]], runs: dict[str, RunData]) -> list[TimingRow]:
    rows = []
    for controller, group in specs.items():
        samples = [runs[s.key].compute_time for s in group]
        first = runs[group[0].key]
        calls = len(first.wall_times)
        rows.append(TimingRow(controller, TABLE_II_LABELS[controller], PAPER_TABLE_II[controller],
                              float(np.min(samples)), samples, calls,
                              first.totals.get("iterations", math.nan),
                              first.totals.get("qp_solves", float(calls))))
    return rows


def write_table2_csv(rows: list[TimingRow], path: Path) -> None:
    """Table II as CSV (the csv module quotes the labels' commas)."""
    with path.open("w", encoding="utf-8", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["constraint_type", "controller", "paper_s", "ours_best_s", "ours_median_s",
                         "ours_max_s", "repeats", "calls", "qp_solves", "qp_iterations",
                         "ours_per_call_ms", "ratio_ours_to_paper"])
        for r in rows:
            writer.writerow([r.label, r.controller, repr(r.paper), repr(r.ours), repr(r.median),
                             repr(max(r.samples)), len(r.samples), r.calls, repr(r.qp_solves),
                             repr(r.iterations), repr(r.per_call_ms), repr(r.ratio)])


def plot_table2(rows: list[TimingRow], path: Path) -> None:
    """Calculation time per formulation, ours beside the paper's, log scale."""
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.subplots()
    x = np.arange(len(rows))
    ax.bar(x - 0.2, [r.paper for r in rows], 0.4, label="paper (YALMIP, MATLAB)", color="tab:grey")
    ax.bar(x + 0.2, [r.ours for r in rows], 0.4, label="ours (best of the repeats)", color="tab:blue")
    for i, r in enumerate(rows):
        text = f"1/{1 / r.ratio:.0f}" if r.ratio < 1 else f"x{r.ratio:.2g}"
        ax.annotate(text, (i + 0.2, r.ours), ha="center", va="bottom", fontsize=8)
    ax.set_yscale("log")
    ax.set_xticks(x, [r.label for r in rows])
    ax.set_ylabel("Calculation time [s]")
    ax.axhline(12.0, color="tab:red", ls="--", lw=1, label="12 s: real time")
    ax.legend(fontsize=8)
    ax.set_title("Table II: calculation time of the 12 s overtake", fontsize=10)
    fig.savefig(path, dpi=130)
