"""The reading of eq. (1) and the start gap: Fig. 10 re-run under each (a sensitivity study).

Eq. (1), x_s = v^2 / (250 f), prints no unit for v. Read in km/h (Greibe's formula, the
project's default) x_s = 58.3 m at 30 m/s; read in m/s, 4.5 m. The paper says "This distance
xs will determine when the controller will commence the overtaking", which implies a start
gap larger than x_s; its 50 m gap is smaller than 58.3 m, so under the km/h reading the car
is inside x_s at t = 0. Neither reading fits every sentence, so Fig. 10's four formulations
are run under both readings and two start gaps (the paper's 50 m, and 100 m, larger than
either x_s), and each of Fig. 10's orderings is re-measured under each.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from controllers.safety import KMH, MPS, greibe_distance
from testbench.config.scenario import load_scenario
from testbench.studies.reproduce.claims_fig10 import (LESS_OSCILLATION, elliptical_least, same_curve,
                                                      sloped_less, some_oscillation)
from testbench.studies.reproduce.evidence import STUDY, Evidence, Metrics
from testbench.studies.reproduce.measures import fmt_time
from testbench.studies.reproduce.studies import (FORMULATION_LABELS, FORMULATIONS, ReproduceSettings,
                                                 overtake, write_columns)
from testbench.studies.reproduce.sweep import RunData, RunSpec

_OVERTAKE = load_scenario("overtake")
SPEED, LEAD_SPEED = _OVERTAKE.ego_speed, _OVERTAKE.lead.v
FRICTION = _OVERTAKE.road.friction
START_GAP = _OVERTAKE.lead.gap
"""The paper's start gap (m), sec. I-A: "The relative starting distance ... is 50 m"."""
LONG_GAP = 100.0
"""m: a start gap larger than x_s under either reading, as the sentence on x_s implies."""


@dataclass(frozen=True)
class Variant:
    """One reading of eq. (1) with one start gap."""

    reading: str
    """The unit eq. (1)'s v is read in: ``KMH`` (the default) or ``MPS``."""
    gap: float

    @property
    def key(self) -> str:
        return f"xs-{'kmh' if self.reading == KMH else 'mps'}-gap{self.gap:g}"

    @property
    def x_s(self) -> float:
        return greibe_distance(SPEED, FRICTION, self.reading)

    @property
    def is_paper(self) -> bool:
        """The runs of Fig. 10 itself (the default reading, the paper's gap)."""
        return self.reading == KMH and self.gap == START_GAP

    @property
    def label(self) -> str:
        return f"x_s = {self.x_s:.1f} m (v in {self.reading}), gap {self.gap:g} m"

    def duration(self, settings: ReproduceSettings) -> float:
        """Fig. 10's length plus the time the longer gap takes to close, so that the car
        returns to the right lane at the same point of the manoeuvre."""
        return settings.overtake_duration + (self.gap - START_GAP) / (SPEED - LEAD_SPEED)

    def spec(self, controller: str, settings: ReproduceSettings) -> RunSpec:
        if self.is_paper:
            return overtake(controller, settings.overtake_duration)
        extra = (f"mpc.x_s={self.x_s!r}", f"lead.gap={self.gap!r}")
        return overtake(controller, self.duration(settings), extra=extra, tag=f"-{self.key}")


VARIANTS = tuple(Variant(reading, gap) for reading in (KMH, MPS) for gap in (START_GAP, LONG_GAP))
"""The paper's Fig. 10 first, then x_s read in m/s, and each with the 100 m gap."""


def variant(reading: str, gap: float) -> Variant:
    return next(v for v in VARIANTS if v.reading == reading and v.gap == gap)


def specs(settings: ReproduceSettings) -> list[RunSpec]:
    """The runs the study adds to Fig. 10's (whose runs are its first variant)."""
    return [v.spec(c, settings) for v in VARIANTS if not v.is_paper for c in FORMULATIONS]


@dataclass
class Formulations:
    """The four formulations' measures under one variant."""

    variant: Variant
    rows: dict[str, Metrics]
    mi_straight: float
    """Curve distance mixed integer vs straight edge (m)."""
    slack: dict[str, float]
    """Each run's largest slack of the soft state limits (the summary's ``max_slack``)."""

    def __getitem__(self, controller: str) -> Metrics:
        return self.rows[controller]


def formulations(ev: Evidence, v: Variant) -> Formulations:
    """Measures of one variant; raises ``Missing`` if its runs are not in the reproduction."""
    why = f"the x_s sensitivity run ({v.label})"
    specs_ = {c: v.spec(c, ev.settings) for c in FORMULATIONS}
    rows = {c: ev.over(spec, why) for c, spec in specs_.items()}
    slack = {c: float(ev.run(spec).summary.get("max_slack", 0.0)) for c, spec in specs_.items()}
    return Formulations(v, rows, ev.curve_distance(specs_["mpc-mixed-integer"], specs_["mpc-straight"]),
                        slack)


@dataclass(frozen=True)
class Ordering:
    """One of Fig. 10's orderings, as its claim in ``claims_fig10`` tests it."""

    claim: str
    text: str
    holds: Callable[[Formulations], bool]
    measured: Callable[[Formulations], str]


def _excess(f: Formulations, *controllers: str) -> str:
    return ", ".join(f"{FORMULATION_LABELS[c].lower()} {f[c].excess:.2f} m" for c in controllers)


ORDERINGS = (
    Ordering("F10-mi-straight", "mixed integer = straight edge",
             lambda f: same_curve(f.mi_straight), lambda f: f"curves {f.mi_straight:.2g} m apart at most"),
    Ordering("F10-some-oscillation", "mixed integer and straight edge oscillate",
             lambda f: some_oscillation(f["mpc-mixed-integer"], f["mpc-straight"]),
             lambda f: f"{_excess(f, 'mpc-mixed-integer', 'mpc-straight')} "
                       f"({f['mpc-straight'].reversals} reversals)"),
    Ordering("F10-sloped-less", "sloped edge oscillates less than straight edge",
             lambda f: sloped_less(f["mpc-sloped"], f["mpc-straight"]),
             lambda f: _excess(f, "mpc-sloped", "mpc-straight")),
    Ordering("F10-elliptical-least", "elliptical oscillates least",
             lambda f: elliptical_least(f.rows), lambda f: _excess(f, *FORMULATIONS)),
)


def failing(f: Formulations) -> list[Ordering]:
    return [o for o in ORDERINGS if not o.holds(f)]


def _after(f: Formulations, *controllers: str) -> str:
    return ", ".join(f"{FORMULATION_LABELS[c].lower()} {f[c].after_peak:.2f} m" for c in controllers)


AFTER_PEAK = (
    Ordering("F10-sloped-less", "sloped edge oscillates less than straight edge, after the first peak",
             lambda f: f["mpc-sloped"].after_peak < f["mpc-straight"].after_peak - LESS_OSCILLATION,
             lambda f: _after(f, "mpc-sloped", "mpc-straight")),
    Ordering("F10-elliptical-least", "elliptical oscillates least, after the first peak",
             lambda f: all(f["mpc-elliptical"].after_peak < x.after_peak
                           for c, x in f.rows.items() if c != "mpc-elliptical"),
             lambda f: _after(f, *FORMULATIONS)),
)
"""The same orderings by the oscillation after the first peak, which does not depend on gamma2
(the excess variation's waypoint): shown beside the claims' measure, not judged by it."""


# --- the report's section and files ------------------------------------------------------------


def write_files(runs: dict[str, RunData], settings: ReproduceSettings, out: Path) -> list[Path]:
    """``xs-sensitivity.csv`` (each variant's time and y of each formulation) and its PNG."""
    columns: dict[str, np.ndarray] = {}
    for v in VARIANTS:
        key = v.key.replace("-", "_")
        columns[f"time_{key}"] = runs[v.spec(FORMULATIONS[0], settings).key].times
        for c in FORMULATIONS:
            columns[f"y_{key}_{c.removeprefix('mpc-').replace('-', '_')}"] = runs[v.spec(c, settings).key].y
    csv, png = out / "xs-sensitivity.csv", out / "xs-sensitivity.png"
    write_columns(columns, csv)
    _plot(runs, settings, png)
    return [png, csv]


def _plot(runs: dict[str, RunData], settings: ReproduceSettings, path: Path) -> None:
    from matplotlib.figure import Figure as MplFigure  # matplotlib loads only to draw

    fig = MplFigure(figsize=(10.0, 6.4), layout="constrained")
    axes = fig.subplots(2, 2, sharey=True)
    styles = ("-", "--", "-.", ":")
    for ax, v in zip(axes.flat, VARIANTS):
        for style, c in zip(styles, FORMULATIONS):
            run = runs[v.spec(c, settings).key]
            ax.plot(run.times, run.y, ls=style, lw=1.5, label=FORMULATION_LABELS[c])
        ax.set_title(v.label + (" (Fig. 10)" if v.is_paper else ""), fontsize=9)
        ax.set_xlabel("Time [s]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8, loc="lower center")
    fig.suptitle("Fig. 10 under both readings of eq. (1) and two start gaps", fontsize=10)
    fig.savefig(path, dpi=130)


AMBIGUITY = (
    "Eq. (1), x_s = v^2 / (250 f), prints no unit for v. Read in km/h (Greibe's formula; this "
    f"project's default) x_s = {variant(KMH, START_GAP).x_s:.1f} m at {SPEED:g} m/s and f = "
    f"{FRICTION:g}; read in m/s, x_s = {variant(MPS, START_GAP).x_s:.1f} m, shorter than a car. "
    "But the paper also says \"This distance xs will determine when the controller will commence "
    f"the overtaking\", which implies a start gap larger than x_s, and its start gap is "
    f"{START_GAP:g} m: under the km/h reading the car is inside x_s at t = 0 and the keep-out's "
    "entry is never seen. Neither reading fits every sentence, so Fig. 10 is run under both, with "
    f"the paper's {START_GAP:g} m gap and a {LONG_GAP:g} m one (larger than either x_s; the run "
    f"is longer by the {(LONG_GAP - START_GAP) / (SPEED - LEAD_SPEED):g} s that gap takes to close).")


def section(runs: dict[str, RunData], settings: ReproduceSettings) -> list[str]:
    """The report's section: the ambiguity, the figure, each variant's measures and orderings."""
    ev = Evidence(runs, settings)
    results = [formulations(ev, v) for v in VARIANTS]
    lines = ["## Sensitivity: the reading of eq. (1) and the start gap", "", AMBIGUITY, "",
             "![xs-sensitivity](xs-sensitivity.png)", "",
             "Data: [xs-sensitivity.csv](xs-sensitivity.csv) (each variant's time and y of each "
             "formulation). The first variant is Fig. 10 itself.", "",
             "| variant | formulation | commences (gap) | beside lead | y max | max slack | first peak "
             "| after peak | excess variation | reversals | min clearance | end y |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for f in results:
        for c in FORMULATIONS:
            x = f[c]
            gap = "-" if x.commence_gap is None else f"{x.commence_gap:.1f} m"
            peak = "none" if x.peak_time is None else f"{x.peak_y:.2f} m at {x.peak_time:.2f} s"
            lines.append(f"| {f.variant.label} | {FORMULATION_LABELS[c]} | "
                         f"{fmt_time(x.commence_time)} ({gap}) | {fmt_time(x.pass_time)} | "
                         f"{x.y_max:.2f} m | {f.slack[c]:.2f} m | {peak} | "
                         f"{x.after_peak:.2f} m | {x.excess:.2f} m | {x.reversals} | "
                         f"{x.clearance:.2f} m | {x.y_end:.2f} m |")
    lines += ["", "Fig. 10's orderings under each variant, each as its claim measures it (by the excess "
              "variation), and below them the two oscillation orderings by the oscillation after the "
              "first peak, which does not depend on gamma2 (shown, not judged):", "",
              "| ordering | " + " | ".join(f.variant.label for f in results) + " |",
              "|---|" + "---|" * len(results)]
    for o in ORDERINGS + AFTER_PEAK:
        cells = [f"**{'holds' if o.holds(f) else 'differs'}**: {o.measured(f)}" for f in results]
        lines.append(f"| `{o.claim}`: {o.text} | " + " | ".join(cells) + " |")
    lines += ["", *_reading(results), ""]
    return lines


def _reading(results: list[Formulations]) -> list[str]:
    """What the tables say, in words, from the measures."""
    every = [f.variant.label for f in results if not failing(f)]
    lines = [f"- All four orderings hold with {'; with '.join(every) if every else 'no variant'}."]
    for f in results:
        bad = failing(f)
        if bad:
            lines.append(f"- With {f.variant.label}" + (" (Fig. 10)" if f.variant.is_paper else "")
                         + ": " + ", ".join(f"`{o.claim}`" for o in bad) + " differs.")
        lines += [f"- With {f.variant.label}: {note}" for note in short_of_gamma2(f)]
    return lines


REACHED = 0.05
"""m: a car whose y max is this far below gamma2 did not get up to it."""


def short_of_gamma2(f: Formulations) -> list[str]:
    """A note on the formulations that passed the lead car below gamma2, inside their keep-out."""
    low = [c for c in FORMULATIONS if f[c].y_max < STUDY.gamma2 - REACHED]
    if not low:
        return []
    return [f"{', '.join(FORMULATION_LABELS[c] for c in low)} "
            f"(y max {', '.join(f'{f[c].y_max:.2f}' for c in low)} m) pass the lead car below "
            f"gamma2 = {STUDY.gamma2:g} m, the keep-out's top when the cars are abreast: the soft limit "
            f"gives way (see max slack), and the excess variation is measured against the car's own peak."]
