"""The learning's iterations in one figure (`tankguard run --iterations` writes it beside its
runs): per iteration, each phase end's distance from its target and the worst of them, the
task-free torque the run needed (what the next iteration learns from), and, for runs through
the tanks, their smallest margin to a bound."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final, NamedTuple

import matplotlib.pyplot as plt
from matplotlib.figure import Figure

from tankguard.analysis.run_figures import DPI

__all__ = ["IterationSeries", "iteration_figure"]

_GOAL_MM: Final = 0.6  # [mm] the plan's own phase-end tolerance, the learning's aim


class IterationSeries(NamedTuple):
    """The figures of the iterations, in order: phase_end_errors_mm (per phase, per
    iteration) [mm], feedback_rms_nm [N m] (None: a run that could not teach),
    min_tank_margin_j [J] (None: no bounds)."""

    phase_end_errors_mm: Sequence[Sequence[float]]
    feedback_rms_nm: Sequence[float | None]
    min_tank_margin_j: Sequence[float | None]


def iteration_figure(series: IterationSeries) -> Figure:
    """Phase ends (log scale), the task-free torque (log scale) and the tanks' margin."""
    iterations = list(range(len(series.phase_end_errors_mm)))
    margins = [m for m in series.min_tank_margin_j if m is not None]
    rows = 3 if margins else 2
    figure, axes = plt.subplots(rows, 1, sharex=True, figsize=(7.0, 2.4 * rows), dpi=DPI)
    ends = axes[0]
    phases = len(series.phase_end_errors_mm[0]) if iterations else 0
    for phase in range(phases):
        values = [errors[phase] for errors in series.phase_end_errors_mm]
        ends.plot(iterations, values, lw=0.8, alpha=0.5)
    worst = [max(errors) for errors in series.phase_end_errors_mm]
    ends.plot(iterations, worst, "o-", color="black", lw=1.5, label="worst phase end")
    ends.axhline(_GOAL_MM, color="tab:green", ls="--", lw=1.0, label=f"{_GOAL_MM} mm")
    ends.set_yscale("log")
    ends.set_ylabel("phase end from target [mm]")
    ends.legend(fontsize=7)
    feedback = axes[1]
    taught = [
        (k, v) for k, v in zip(iterations, series.feedback_rms_nm, strict=True) if v is not None
    ]
    feedback.plot([k for k, _ in taught], [v for _, v in taught], "o-", color="tab:blue")
    feedback.set_yscale("log")
    feedback.set_ylabel("task-free torque, RMS [N m]")
    if margins:
        tanks = axes[2]
        shown = [
            (k, m)
            for k, m in zip(iterations, series.min_tank_margin_j, strict=True)
            if m is not None
        ]
        tanks.plot([k for k, _ in shown], [m for _, m in shown], "o-", color="tab:orange")
        tanks.axhline(0.0, color="tab:red", lw=1.0)
        tanks.set_ylabel("tanks' smallest margin [J]")
    for ax in axes:
        ax.grid(True, lw=0.3)
        ax.tick_params(labelsize=7)
    axes[-1].set_xlabel("iteration")
    axes[-1].set_xticks(iterations)
    axes[0].set_title("The feed-forward learned run after run", fontsize=10)
    figure.tight_layout()
    return figure
