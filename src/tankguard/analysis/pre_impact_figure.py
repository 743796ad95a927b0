"""A run's points of interest against their pre-impact limits: the report's pre_impact.png.

Each point of interest's speed and reflected mass along its motion (control.points_of_interest)
from the recorded q and dq, sampled at the plan's grid (100 Hz by default), with the speed
limit of the least forgiving body region its phase names (control.pre_impact); where a phase
names none there is no limit to draw. Below 2 mm/s the measured velocity's direction is the
sensors' noise, not a motion that meets anyone: the mass and the limit are left out there. The
payload's weight follows the task's schedule, as the plan's does.
"""

from __future__ import annotations

from typing import Final

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from tankguard.analysis.run_data import RunData, row_at
from tankguard.analysis.run_figures import DPI, Array, event_lines
from tankguard.control.planning.peg_in_hole import problem_from_task
from tankguard.control.points_of_interest import poi_motion
from tankguard.control.pre_impact import speed_limit
from tankguard.control.task_schema import Task

_MOVING: Final = 2e-3  # [m/s] slower than this a point has no direction of motion to draw

__all__ = ["pre_impact_figure", "task_names_regions"]


def task_names_regions(task: Task) -> bool:
    """Whether any phase of task names a body region (else there is no limit to draw)."""
    return any(phase.regions for phase in task.phases)


def pre_impact_figure(run: RunData, task: Task, t: Array) -> Figure:
    """The figure of run (task time t [s] per state) against task's phases and regions."""
    problem = problem_from_task(task)
    phases = problem.phase_regions()
    pois = () if problem.pre_impact is None else problem.pre_impact.pois
    grid = np.arange(problem.n_steps + 1, dtype=np.float64) * problem.dt
    rows = np.unique(row_at(t, grid))
    rows = rows[(t[rows] >= 0.0) & (t[rows] <= grid[-1])]
    times = t[rows]
    payload = np.interp(times, grid, problem.payload)
    motion = poi_motion(
        problem.bare,
        problem.loaded,
        pois,
        run.states["q"][rows].astype(np.float64),
        run.states["dq"][rows].astype(np.float64),
        payload,
    )
    ends = np.array(problem.phase_end_steps) * problem.dt
    phase_of = row_at(ends, times)
    regions = [phase.regions for phase in phases]
    names = motion.names
    figure, axes = plt.subplots(len(names), 2, sharex=True, figsize=(11.0, 11.0), dpi=DPI)
    for i, name in enumerate(names):
        present = motion.present[:, i]
        moving = np.logical_and(present, motion.speed[:, i] >= _MOVING)
        limit = np.array(
            [
                min((speed_limit(r, m) for r in regions[p]), default=np.nan)
                if np.isfinite(m)
                else np.nan
                for p, m in zip(phase_of, motion.mass[:, i], strict=True)
            ]
        )
        speed = np.where(present, motion.speed[:, i], np.nan)
        limit = np.where(moving, limit, np.nan)
        left, right = axes[i]
        left.plot(times, speed, color="tab:blue", lw=1.0, label="speed")
        left.plot(times, limit, "--", color="black", lw=0.8, label="limit (its phase's regions)")
        # logarithmic where the speeds are (mm/s to m/s), linear through a still point's zero
        left.set_yscale("symlog", linthresh=_MOVING)
        left.set_ylabel(f"{name}\n[m/s]", fontsize=8)
        right.plot(times, np.where(moving, motion.mass[:, i], np.nan), color="tab:orange", lw=1.0)
        right.set_ylabel("[kg]", fontsize=8)
        for ax in (left, right):
            event_lines(ax, run.events, label=False)
            ax.tick_params(labelsize=7)
            ax.grid(True, lw=0.3)
    axes[0, 0].set_title("Speed of each point of interest against its limit", fontsize=10)
    axes[0, 1].set_title("Its reflected mass along its motion", fontsize=10)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("task time [s]")
    figure.subplots_adjust(left=0.09, right=0.98, top=0.96, bottom=0.05, hspace=0.15, wspace=0.2)
    return figure
