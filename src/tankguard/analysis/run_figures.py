"""The figures of one run, after the thesis's Figs. 9-13, as PNG files (matplotlib, Agg).

Every line is decimated to at most MAX_POINTS points by keeping each bucket's minimum and
maximum, so a 30,000-tick run draws as fast as a short one and no peak (a tank's dip at a
collision) is smoothed away. Vertical event lines: collision detected (red), drain started
(orange), compliant (green), as the thesis's Figs. 12-13.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Final

import matplotlib as mpl

mpl.use("Agg")  # no display: files only; before pyplot is imported

import matplotlib.pyplot as plt
import numpy as np
import numpy.typing as npt
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from tankguard.protocol.messages import SafetyEvent, SafetyEventKind
from tankguard.protocol.robot import NUM_JOINTS

__all__ = [
    "DPI",
    "MAX_POINTS",
    "Series",
    "decimate",
    "event_lines",
    "joint_figure",
    "save",
    "xyz_figure",
]

MAX_POINTS: Final = 2000
DPI: Final = 90
"""Every figure's resolution, the battery's too."""
_EVENT_STYLE: Final = {
    SafetyEventKind.COLLISION_DETECTED: ("red", "collision detected"),
    SafetyEventKind.DRAIN_STARTED: ("orange", "drain started"),
    SafetyEventKind.COMPLIANT: ("green", "compliant"),
}

Array = npt.NDArray[np.float64]


def decimate(t: Array, y: Array, max_points: int = MAX_POINTS) -> tuple[Array, Array]:
    """t, y (n,) or (n, m) reduced to about max_points rows: each bucket's min and max rows
    per column, in time order (the envelope is kept). For a 2-D y the times are 2-D too (each
    column keeps its own samples)."""
    n = len(t)
    if n <= max_points:
        return (t, y) if y.ndim == 1 else (np.repeat(t[:, None], y.shape[1], axis=1), y)
    width = -(-2 * n // max_points)  # two points a bucket
    buckets = n // width
    head = y[: buckets * width].reshape(buckets, width, *y.shape[1:])
    low, high = head.argmin(axis=1), head.argmax(axis=1)
    first, second = np.minimum(low, high), np.maximum(low, high)
    base = (np.arange(buckets) * width).reshape(-1, *([1] * (y.ndim - 1)))
    index = np.stack([base + first, base + second], axis=1).reshape(2 * buckets, *y.shape[1:])
    tail = np.arange(buckets * width, n)
    if y.ndim == 1:
        rows = np.concatenate([index, tail])
        return t[rows], y[rows]
    # Columns keep their own extremes; each takes the time of its own samples.
    columns = [np.concatenate([index[:, j], tail]) for j in range(y.shape[1])]
    times = np.stack([t[c] for c in columns], axis=1)
    values = np.stack([y[c, j] for j, c in enumerate(columns)], axis=1)
    return times, values


@dataclass(frozen=True)
class Series:
    """One line on every joint's axes: t [s], values (n, NUM_JOINTS), its look."""

    label: str
    t: Array
    values: Array
    color: str
    style: str = "-"
    width: float = 1.0

    def until(self, t_end: float) -> Series:
        """The series up to t_end [s]: a reference drawn over a run's own span, not past it."""
        shown = self.t <= t_end
        return replace(self, t=self.t[shown], values=self.values[shown])


def event_lines(axes: Axes, events: Sequence[SafetyEvent], *, label: bool) -> None:
    """The safety layer's transitions as vertical lines at their task times."""
    for event in events:
        style = _EVENT_STYLE.get(SafetyEventKind(event.kind))
        if style is not None:
            color, name = style
            axes.axvline(event.task_time * 1e-9, color=color, lw=1.0, label=name if label else None)


def joint_figure(
    title: str, unit: str, series: Sequence[Series], events: Sequence[SafetyEvent] = ()
) -> Figure:
    """Seven stacked axes, one per joint, sharing the time axis."""
    figure, axes = plt.subplots(NUM_JOINTS, 1, sharex=True, figsize=(9.0, 11.0), dpi=DPI)
    for j, ax in enumerate(axes):
        for line in series:
            t, y = decimate(line.t, line.values[:, j])
            ax.plot(t, y, line.style, color=line.color, lw=line.width, label=line.label)
        event_lines(ax, events, label=j == 0)
        ax.set_ylabel(f"joint {j + 1}\n[{unit}]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3)
    axes[0].legend(fontsize=7, ncol=4, loc="upper right")
    axes[0].set_title(title, fontsize=10)
    axes[-1].set_xlabel("task time [s]")
    # Fixed margins: tight_layout draws the figure once more to measure it (a third of the time).
    figure.subplots_adjust(left=0.1, right=0.98, top=0.96, bottom=0.05, hspace=0.12)
    return figure


def xyz_figure(title: str, t: Array, position: Array, events: Sequence[SafetyEvent] = ()) -> Figure:
    """The TCP's x, y, z against time (Fig. 13), and its path seen from above."""
    figure = plt.figure(figsize=(11.0, 7.0), dpi=DPI)
    grid = figure.add_gridspec(3, 2, width_ratios=(1.6, 1.0))
    td, pd = decimate(t, position)
    for k, name in enumerate("xyz"):
        ax = figure.add_subplot(grid[k, 0])
        ax.plot(td[:, k], pd[:, k], color="tab:blue", lw=1.0)
        event_lines(ax, events, label=k == 0)
        ax.set_ylabel(f"{name} [m]", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, lw=0.3)
        if k == 0:
            ax.set_title(title, fontsize=10)
            if ax.get_legend_handles_labels()[0]:  # the events drawn may all be unlabelled
                ax.legend(fontsize=7, loc="upper right")
    ax.set_xlabel("task time [s]")
    top = figure.add_subplot(grid[:, 1])
    # The path as drawn needs its order, not its envelope: a plain stride.
    stride = max(1, len(t) // MAX_POINTS)
    top.plot(position[::stride, 0], position[::stride, 1], color="tab:blue", lw=1.0)
    top.plot(position[0, 0], position[0, 1], "o", color="black", label="start")
    top.plot(position[-1, 0], position[-1, 1], "s", color="black", label="end")
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_aspect("equal", adjustable="datalim")
    top.set_title("seen from above", fontsize=9)
    top.legend(fontsize=7)
    top.grid(True, lw=0.3)
    figure.subplots_adjust(left=0.07, right=0.98, top=0.94, bottom=0.08, hspace=0.25, wspace=0.2)
    return figure


def save(figure: Figure, path: Path) -> Path:
    """Write figure as PNG and release it."""
    figure.savefig(path, format="png")
    plt.close(figure)
    return path
