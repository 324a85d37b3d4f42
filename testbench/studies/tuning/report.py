"""What ``testbench tune pid`` writes: the text report, the CSV of the step responses and
their figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from testbench.studies.tuning.analysis import PidTuningReport


def format_report(report: PidTuningReport) -> str:
    """The plain-text answer of ``testbench tune pid``."""
    s = report.setup
    lines = [
        f"PID tuning for scenario '{s.scenario}': v = {s.v:g} m/s, l = {s.l:g} m, Ts = {s.Ts:g} s, "
        f"step {s.y0:g} -> {s.y_ref:g} m, |delta| <= {s.delta_max:.4g} rad",
        f"plant eq. (6): G(s) = {s.plant_gain:.6g} / s^2;  ZOH at {s.Ts:g} s: G(z) = {report.plant_z}",
        "PID block as C(z) = Kc + Ki Ts z/(z-1) + Kd (z-1)/(Ts z)  (forward-sum integral, "
        "derivative of the measurement)",
        f"method: {report.tuning.method}",
        "",
    ]
    header = f"{'':<34}{'ours':>14}{'paper':>14}"
    a, b = report.ours, report.paper

    def row(label: str, x: float, y: float, fmt: str = ".4g") -> str:
        return f"{label:<34}{format(x, fmt):>14}{format(y, fmt):>14}"

    lines += [
        header,
        row("Kc (rad/m)", a.gains.kc, b.gains.kc, ".5g"),
        row("Ki (rad/(m s))", a.gains.ki, b.gains.ki, ".5g"),
        row("Kd (rad s/m)", a.gains.kd, b.gains.kd, ".5g"),
        row("discrete gain margin (dB)", a.discrete.gain_margin_db, b.discrete.gain_margin_db, ".3g"),
        row("  at (rad/s)", a.discrete.phase_crossover, b.discrete.phase_crossover, ".3g"),
        row("discrete phase margin (deg)", a.discrete.phase_margin, b.discrete.phase_margin, ".3g"),
        row("  crossover w_c (rad/s)", a.discrete.gain_crossover, b.discrete.gain_crossover, ".3g"),
        row("continuous phase margin (deg)", a.continuous.phase_margin, b.continuous.phase_margin, ".3g"),
        row("  crossover (rad/s)", a.continuous.gain_crossover, b.continuous.gain_crossover, ".3g"),
        f"linear discrete loop, {s.step:g} m step:",
        row("  rise time 10-90 % (s)", a.linear.figures.rise_time, b.linear.figures.rise_time, ".3g"),
        row("  overshoot (%)", a.linear.figures.overshoot, b.linear.figures.overshoot, ".3g"),
        row("  settling time 2 % (s)", a.linear.figures.settling_time, b.linear.figures.settling_time, ".3g"),
        row("  peak |delta| (rad)", a.linear.figures.peak_delta, b.linear.figures.peak_delta, ".3g"),
        f"real plant (testbench.run, FMU, saturation {s.delta_max:.4g} rad):",
        row("  rise time 10-90 % (s)", a.real.figures.rise_time, b.real.figures.rise_time, ".3g"),
        row("  overshoot (%)", a.real.figures.overshoot, b.real.figures.overshoot, ".3g"),
        row("  settling time 2 % (s)", a.real.figures.settling_time, b.real.figures.settling_time, ".3g"),
        row("  peak |delta| (rad)", a.real.figures.peak_delta, b.real.figures.peak_delta, ".3g"),
        row("  calls at the steering limit", a.real.figures.saturated_calls,
            b.real.figures.saturated_calls, "d"),
    ]
    if report.tradeoff:
        lines += ["", "trade-off (same method, other phase margins):"]
        for pm, wc, g, lin, real in report.tradeoff:
            lines.append(f"  PM {pm:g} deg: w_c = {wc:.3g} rad/s, Kc = {g.kc:.4g}, Ki = {g.ki:.3g}, "
                         f"Kd = {g.kd:.4g}; rise time linear {lin:.3g} s, real plant {real:.3g} s")
    lines += ["", *notes(report)]
    return "\n".join(lines)


def notes(report: PidTuningReport) -> list[str]:
    """What the figures mean, in sentences computed from them."""
    a, b, s = report.ours, report.paper, report.setup
    kick = b.gains.kc * s.step
    return [
        f"- The paper's gains have {b.continuous.phase_margin:.0f} deg of phase margin in continuous "
        f"time (at {b.continuous.gain_crossover:.2g} rad/s), the Simulink Tuner's 60 deg target, but only "
        f"{b.discrete.phase_margin:.0f} deg in the {s.Ts:g} s loop: the hold and the sampled derivative "
        f"cost about {b.continuous.phase_margin - b.discrete.phase_margin:.0f} deg at that crossover.",
        f"- Saturation shapes the paper's PID on the {s.step:g} m lane change: its first output "
        f"Kc * {s.step:g} m = {kick:.3g} rad is {kick / s.delta_max:.2g} times the {s.delta_max:.4g} rad "
        f"limit, and {b.real.figures.saturated_calls} of its calls, the last at "
        f"t = {b.real.figures.last_saturated:.2g} s, are clipped, all within the rise; the linear loop "
        f"({b.linear.figures.overshoot:.3g} % overshoot) does not describe that run "
        f"({b.real.figures.overshoot:.3g} % on the plant).",
        f"- Ours keeps |delta| <= {a.real.figures.peak_delta:.3g} rad, so the linear design holds on the "
        f"plant (overshoot {a.linear.figures.overshoot:.3g} % linear vs {a.real.figures.overshoot:.3g} % "
        f"real), at the price of a slower lane change (rise {a.real.figures.rise_time:.3g} s vs "
        f"{b.real.figures.rise_time:.3g} s).",
    ]


def write_csv(report: PidTuningReport, path: Path) -> None:
    """The four step responses side by side (linear loops on the PID grid, real on the plant's)."""
    columns: dict[str, np.ndarray] = {}
    for who in (report.ours, report.paper):
        tag = "ours" if who is report.ours else "paper"
        columns[f"linear_{tag}_time"] = who.linear.time
        columns[f"linear_{tag}_y"] = who.linear.y
        columns[f"linear_{tag}_delta"] = who.linear.delta
        columns[f"real_{tag}_time"] = who.real.time
        columns[f"real_{tag}_y"] = who.real.y
        columns[f"real_{tag}_delta"] = who.real.delta
    n = max(len(c) for c in columns.values())
    with path.open("w", encoding="utf-8") as f:
        f.write(",".join(columns) + "\n")
        for i in range(n):
            f.write(",".join(repr(float(c[i])) if i < len(c) else "" for c in columns.values()) + "\n")


def plot_report(report: PidTuningReport, path: Path) -> None:
    """Step responses, ours next to the paper's: linear loop and real plant, y and delta."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 6.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex="col")
    colours = {"ours": "tab:blue", "paper": "tab:red"}
    for col, kind in enumerate(("linear", "real")):
        for who, tag in ((report.ours, "ours"), (report.paper, "paper")):
            resp = getattr(who, kind)
            g = who.gains
            label = f"{'ours' if tag == 'ours' else 'paper'}: Kc={g.kc:.3g}, Ki={g.ki:.2g}, Kd={g.kd:.3g}"
            marker = {"marker": ".", "ms": 4} if kind == "linear" else {}  # samples only
            axes[0, col].plot(resp.time, resp.y + report.setup.y0, color=colours[tag], label=label,
                              **marker)
            axes[1, col].step(resp.time, resp.delta, where="post", color=colours[tag])
        limit = report.setup.delta_max
        axes[1, col].axhline(limit, color="grey", ls=":", lw=1)
        axes[1, col].axhline(-limit, color="grey", ls=":", lw=1, label="steering limit")
        axes[0, col].axhline(report.setup.y_ref, color="grey", ls="--", lw=1)
        axes[0, col].set_title("linear discrete loop (no saturation)" if kind == "linear"
                               else "real plant (testbench.run, saturated)")
        axes[0, col].set_ylabel("y [m]")
        axes[1, col].set_ylabel("delta [rad]")
        axes[1, col].set_xlabel("Time [s]")
        axes[1, col].set_xlim(0.0, min(5.0, report.settings.real_duration))
        axes[0, col].legend(fontsize=8, loc="lower right")
        axes[0, col].grid(alpha=0.3)
        axes[1, col].grid(alpha=0.3)
    axes[1, 1].legend(fontsize=8, loc="upper right")
    fig.suptitle(f"PID step responses, {report.setup.step:g} m lane change at {report.setup.v:g} m/s, "
                 f"Ts = {report.setup.Ts:g} s")
    fig.savefig(path, dpi=120)
