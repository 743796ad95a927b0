"""misses.png: every touched collision by the energy it moved and how fast the arm went, the
tanks' misses and late detections marked, with the lines that bound what an energy detector
can see (analysis.battery.miss_analysis)."""

from __future__ import annotations

from pathlib import Path
from typing import Final

import matplotlib as mpl

mpl.use("Agg")  # no display: files only; before pyplot is imported

import matplotlib.pyplot as plt

from tankguard.analysis.battery.detector_table import TANK_FLOOR_J
from tankguard.analysis.battery.miss_analysis import LATE_MS, MissAnalysis, MissCause
from tankguard.analysis.battery.still_arm import STILL_MM_S
from tankguard.analysis.run_figures import DPI, save

__all__ = ["write_miss_figure"]

_FLOOR_MJ: Final = 0.01
"""Where a touch that moved (almost) nothing is drawn on the log axis [mJ]."""
_STILL_FLOOR: Final = 0.1
"""Where a still arm's speed is drawn on the log axis [mm/s]."""


def _points(rows: list[MissCause]) -> tuple[list[float], list[float]]:
    return (
        [max(r.energy_mj, _FLOOR_MJ) for r in rows],
        [max(r.tcp_speed_mm_s, _STILL_FLOOR) for r in rows],
    )


def write_miss_figure(analysis: MissAnalysis, path: Path) -> Path | None:
    """The figure at path (its directory created); None without a touched collision."""
    if not analysis.rows:
        return None
    groups = {
        f"detected within {LATE_MS:.0f} ms": ([r for r in analysis.rows if not r.flagged], "o"),
        f"late (> {LATE_MS:.0f} ms)": (
            [r for r in analysis.rows if r.flagged and r.latency_ms is not None],
            "s",
        ),
        "missed": ([r for r in analysis.rows if r.latency_ms is None], "X"),
    }
    colors = ("0.6", "tab:orange", "tab:red")
    figure, ax = plt.subplots(figsize=(7.0, 5.0), dpi=DPI)
    for (label, (rows, marker)), color in zip(groups.items(), colors, strict=True):
        if rows:
            energy, speed = _points(rows)
            ax.scatter(
                energy, speed, marker=marker, color=color, s=28, label=f"{label}: {len(rows)}"
            )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.axvline(1e3 * TANK_FLOOR_J, color="black", lw=0.8, ls="--")
    ax.axhline(STILL_MM_S, color="black", lw=0.8, ls=":")
    ax.text(1e3 * TANK_FLOOR_J, ax.get_ylim()[1], " the tanks' floor", fontsize=7, va="top")
    ax.text(ax.get_xlim()[1], STILL_MM_S, "still arm ", fontsize=7, ha="right", va="bottom")
    ax.set_xlabel("energy transferred to the body over the detection window [mJ]")
    ax.set_ylabel("TCP speed before the contact [mm/s]")
    ax.set_title(
        f"The tanks on battery {analysis.battery}: {analysis.collisions} touched, "
        f"{analysis.invisible} invisible to an energy detector",
        fontsize=10,
    )
    ax.grid(True, which="major", lw=0.3)
    ax.legend(fontsize=7, loc="lower right")
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    return save(figure, path)
