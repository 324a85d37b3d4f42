"""What a claim is tested on: the runs of a reproduction (``Evidence``), each run's measures
(``Metrics``), and the study's numbers, read from the model rather than copied.

A claim is a function of the ``Evidence`` that returns what we measured and whether the
paper's statement holds (an ``Outcome``). A claim whose runs are not in this reproduction
(the reduced form runs fewer points) raises ``Missing`` and is "not checked".
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from controllers.safety import greibe_distance
from testbench.config.scenario import load_scenario
from testbench.studies.reproduce import measures as m
from testbench.studies.reproduce.studies import (FORMULATION_LABELS, ReproduceSettings, TimingRow,
                                                 lane_change_mpc, lane_change_pid, overtake)
from testbench.studies.reproduce.sweep import RunData, RunSpec

HOLDS, DIFFERS, NOT_CHECKED = "holds", "differs", "not checked"
NOT_SHOWN = "not shown"
"""The comparison the claim makes is a tie in our runs (e.g. every q gives the same curve):
the statement then holds by construction, which shows nothing. A tie is never "holds"."""
WINDOW_ARTEFACT = "artefact of the window"
"""The paper's own plot window cuts the run off before the event (reported with the time
measured in a longer run): not a reproduction failure."""
PAPER_INCONSISTENT = "paper inconsistent"
"""The paper's own settings contradict the statement (as printed): not a reproduction failure."""
VERDICTS = (HOLDS, DIFFERS, NOT_SHOWN, WINDOW_ARTEFACT, PAPER_INCONSISTENT, NOT_CHECKED)

IDENTICAL = 1e-6
"""m: two curves closer than this everywhere are the same curve (a tie, solver round-off)."""

SAME_CURVE = 0.05
"""m: two curves closer than this everywhere (1 % of the 5 m lane change) count as identical."""


@dataclass(frozen=True)
class StudyValues:
    """The numbers the claims measure against, from the built-in scenarios and the model."""

    base_step: float
    """The master's base step of the lane change (s): the grid of every trace."""
    lane_duration: float
    """Length of the lane change runs (s)."""
    lane_width: float
    right_lane: float
    """Centre of the right lane (m), where both cars start."""
    left_lane: float
    """Centre of the left lane (m), the lane change's target."""
    gamma2: float
    """lead_y + y_s: the keep-out's upper edge beside the lead car (m)."""
    x_s: float
    """Greibe's safety distance at the overtake's speed and friction (m)."""
    plant_gain: float
    """v^2 / l of eq. (6) for the study's car (1/s^2)."""
    r_last: float
    """The MPC's weight on the last input (``mpc.r_last``) of the lane change."""

    @classmethod
    def from_scenarios(cls) -> StudyValues:
        lane, over = load_scenario("lane-change"), load_scenario("overtake")
        road = over.road
        return cls(base_step=lane.base_step, lane_duration=lane.duration,
                   lane_width=road.lane_width, right_lane=road.lane_centre(0),
                   left_lane=road.lane_centre(1), gamma2=over.lead.y + over.mpc_settings.y_s,
                   x_s=greibe_distance(over.ego_speed, road.friction),
                   plant_gain=over.ego_speed ** 2 / over.vehicle.wheelbase,
                   r_last=lane.mpc_settings.r_last)


STUDY = StudyValues.from_scenarios()


class Missing(Exception):
    """A run the claim needs is not part of this reproduction."""


@dataclass
class Metrics:
    """The measures of one run (see ``measures.DEFINITIONS``)."""

    key: str
    t50: float | None
    t95: float | None
    settle: float | None
    """Lane change: time after which y stays within 2 % of the change (0.1 m) of the lane."""
    overshoot: float
    excess: float
    reversals: int
    y_max: float
    y_end: float
    compute: float
    calls: int
    clearance: float | None
    collision: bool
    fallbacks: int
    failure: str | None
    theta_max: float = math.nan
    """Largest |theta| (rad)."""
    pass_time: float | None = None
    """Overtake: first time y >= gamma2 - 0.25 m (beside the lead car, clear of it)."""
    peak_time: float | None = None
    """Time of the first peak (None: y never turned back above half of the way)."""
    peak_y: float = math.nan
    """y at the first peak: the first overshoot's height (m)."""
    after_peak: float = 0.0
    """Oscillation after the first peak (m)."""
    commence_time: float | None = None
    """First time y left y(0) by more than 0.05 m."""
    commence_gap: float | None = None
    """lead x - ego x at the commencement (m); None without a lead car."""


def run_metrics(run: RunData, target: float, settle: float | None,
                monotone_through: tuple[float, ...] = (), pass_time: float | None = None) -> Metrics:
    """The measures of a run heading for the lane centre ``target``."""
    t, y, s = run.times, run.y, run.summary
    peak = m.first_peak(y, float(y[0]) + 0.5 * (target - float(y[0])))
    start = m.commencement(y, STUDY.lane_width)
    gap = None
    if start is not None and "lead_x" in run.signals:
        gap = float(run.signals["lead_x"][start] - run.signals["x"][start])
    return Metrics(
        key=run.spec.key, t50=m.half_time(t, y, target),
        t95=m.lane_time(t, y, target, STUDY.lane_width), settle=settle,
        overshoot=m.overshoot(y, target), excess=m.excess_variation(y, list(monotone_through)),
        reversals=m.reversals(y), y_max=float(y.max()), y_end=float(y[-1]),
        compute=run.compute_time, calls=len(run.wall_times), clearance=s.get("min_clearance"),
        collision=bool(s.get("collision")), fallbacks=int(s.get("fallbacks", 0)),
        failure=run.failure, theta_max=float(np.max(np.abs(run.signals["theta"]))),
        pass_time=pass_time, peak_time=None if peak is None else float(t[peak]),
        peak_y=math.nan if peak is None else float(y[peak]), after_peak=m.after_peak_oscillation(y, peak),
        commence_time=None if start is None else float(t[start]), commence_gap=gap)


def lane_change_metrics(run: RunData, target: float = STUDY.left_lane) -> Metrics:
    t, y = run.times, run.y
    outside = np.flatnonzero(np.abs(y - target) > 0.02 * abs(target - y[0]))
    if not len(outside):
        settle = 0.0
    elif outside[-1] == len(y) - 1:
        settle = None
    else:
        settle = float(t[outside[-1] + 1])
    return run_metrics(run, target, settle)


def overtake_metrics(run: RunData) -> Metrics:
    beside = m.first_time(run.times, run.y >= STUDY.gamma2 - 0.05 * STUDY.lane_width)
    # A car that never gets up to gamma2 is measured against its own peak, not scored for the
    # monotone travel it did not make.
    return run_metrics(run, STUDY.left_lane, None, (min(STUDY.gamma2, float(run.y.max())),), beside)


class Evidence:
    """The runs of a reproduction and their measures, looked up by what a claim needs."""

    def __init__(self, runs: dict[str, RunData], settings: ReproduceSettings,
                 timing: list[TimingRow] | None = None, R: float = 0.0,
                 tools: list[TimingRow] | None = None) -> None:
        self.runs = runs
        self.settings = settings
        self.R = R
        """The reading of the Fig. 8/9 MPC runs: eq. (11)'s input weight (0 = eq. (12))."""
        self.timing = {row.controller: row for row in timing or []}
        self.tools = {row.controller: row for row in tools or []}
        """Table II with ipopt / bonmin through CasADi, rebuilt per call (``table2_tools``)."""
        self._cache: dict[str, Metrics] = {}

    def run(self, spec: RunSpec, why: str = "") -> RunData:
        run = self.runs.get(spec.key)
        if run is None:
            form = "the reduced form" if self.settings.reduced else "this reproduction"
            raise Missing(f"{why or spec.key} is not run in {form}")
        return run

    def lane(self, spec: RunSpec, why: str = "") -> Metrics:
        if spec.key not in self._cache:
            self._cache[spec.key] = lane_change_metrics(self.run(spec, why))
        return self._cache[spec.key]

    def over(self, spec: RunSpec, why: str = "") -> Metrics:
        if spec.key not in self._cache:
            self._cache[spec.key] = overtake_metrics(self.run(spec, why))
        return self._cache[spec.key]

    def lane_spec(self, N: int, T: float, q: float, duration: float | None = None) -> RunSpec:
        """The Fig. 8/9 MPC run of this evidence's reading."""
        return lane_change_mpc(N, T, q, self.R, duration)

    def q(self, q: float) -> Metrics:
        return self.lane(self.lane_spec(10, 0.1, q), f"q = {q:g}")

    def qs(self) -> list[tuple[float, Metrics]]:
        """Fig. 8's q values that were run, ascending."""
        found = []
        for q in sorted(self.settings.q_values):
            try:
                found.append((q, self.q(q)))
            except Missing:
                pass
        return found

    def horizons(self) -> list[tuple[int, float, Metrics]]:
        """Fig. 9's (N, T) pairs that were run, by ascending T."""
        out = []
        for N, T in sorted(self.settings.horizons, key=lambda p: p[1]):
            try:
                out.append((N, T, self.lane(self.lane_spec(N, T, 1.0))))
            except Missing:
                pass
        return out

    def pid(self) -> Metrics:
        return self.lane(lane_change_pid(), "the PID lane change")

    def mpc(self) -> Metrics:
        return self.q(1.0)

    def formulation(self, controller: str) -> Metrics:
        return self.over(overtake(controller, self.settings.overtake_duration),
                         FORMULATION_LABELS[controller])

    def curve_distance(self, a: RunSpec, b: RunSpec) -> float:
        return m.curve_distance(self.run(a).y, self.run(b).y)

    def tools_row(self, controller: str) -> TimingRow:
        row = self.tools.get(controller)
        if row is None:
            raise Missing(f"Table II timing of {FORMULATION_LABELS[controller]} with CasADi is not run")
        return row

    def timing_row(self, controller: str) -> TimingRow:
        row = self.timing.get(controller)
        if row is None:
            raise Missing(f"Table II timing of {FORMULATION_LABELS[controller]} is not run")
        return row


@dataclass
class Outcome:
    measured: str
    verdict: str
    reason: str = ""


@dataclass
class Claim:
    """One statement of the paper and how we test it."""

    id: str
    where: str
    """Figure or section of the paper."""
    quote: str
    measure: str
    check: Callable[[Evidence], Outcome]
    structural: bool = False
    """Asserted by the reduced form in CI."""


@dataclass
class ClaimResult:
    claim: Claim
    outcome: Outcome
    reading: float | None = None
    """R of eq. (11) the claim was judged under (Figs. 8/9), None where the reading does not apply."""

    @property
    def verdict(self) -> str:
        return self.outcome.verdict

    @property
    def key(self) -> str:
        """The claim's id, with its reading for the Fig. 8/9 claims: ``F8-lane@R1``."""
        return self.claim.id if self.reading is None else f"{self.claim.id}@R{self.reading:g}"


def claim_list() -> tuple[list[Claim], Callable]:
    """A list of claims and the decorator that adds a check function to it, in order."""
    claims: list[Claim] = []

    def claim(id: str, where: str, quote: str, measure: str, structural: bool = False) -> Callable:
        def register(check: Callable[[Evidence], Outcome]) -> Callable[[Evidence], Outcome]:
            claims.append(Claim(id, where, quote, measure, check, structural))
            return check

        return register

    return claims, claim


def fmt(value: float | None) -> str:
    """A time in seconds as the report writes it ("-" for none)."""
    return m.fmt_time(value)


def verdict(ok: bool, reason: str) -> tuple[str, str]:
    """(holds, "") or (differs, reason)."""
    return (HOLDS, "") if ok else (DIFFERS, reason)


def tie(measured: str, why: str) -> Outcome:
    """A comparison that is a tie in our runs: "not shown", never "holds"."""
    return Outcome(measured, NOT_SHOWN, why)
