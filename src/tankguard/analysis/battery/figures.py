"""The figures of a battery's detector comparison (`tankguard compare DIR`), and a page of them.

From compare's result and sweep's ROC curves: roc.png (each curve's false-positive rate against
its detection rate), latency.png (each detector's latency per collision scenario, with misses and
early alarms in a strip of their own above it), forces.png (the blind and the guarded run's peak
body force, K x before the probe, per scenario against the region's ISO/TS 15066 limit) and
summary.png (detection and false-positive rate with their 95 % Wilson intervals, median, p90 and
max latency per detector). A figure whose data is absent (no curves, no collision runs) is not
written: an empty plot would read as a result.
"""

from __future__ import annotations

import html
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Final

import matplotlib as mpl

mpl.use("Agg")  # no display: files only; before pyplot is imported

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from tankguard.analysis.battery.detector_table import DetectorSummary, RocPoint, SweepCurves
from tankguard.analysis.battery.results import CollisionRow, Comparison, GuardedOutcome
from tankguard.analysis.battery.statistics import percent_with_interval
from tankguard.analysis.run_figures import DPI, save

__all__ = ["write_battery_figures", "write_battery_page"]

_TICK_PT: Final = 7.0
_COLORS: Final = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")
_MARKERS: Final = ("o", "s", "D", "^", "v", "P")
_LATENCY_HEADROOM: Final = 10.0
"""The latency axis ends a decade above the largest latency: room for the legend."""
_SLANT: Final = math.radians(40)  # the scenario labels' rotation
_NEAR: Final = 0.08
"""ROC points closer than this (in rates) share one label of their scales."""


def _style(k: int) -> tuple[str, str]:
    """The k-th series' colour and marker."""
    return _COLORS[k % len(_COLORS)], _MARKERS[k % len(_MARKERS)]


def _margin(labels: Sequence[str], figure_in: float, *, slant: float = 1.0) -> float:
    """The figure fraction a row or column of tick labels needs: fixed margins, because
    tight_layout draws the figure once more to measure it. slant: the labels' extent into the
    margin per unit of their length (the sine or cosine of their rotation)."""
    char_in = 0.6 * _TICK_PT / 72  # an average glyph's width
    longest = max((len(s) for s in labels), default=0)
    return min(0.5, (0.25 + longest * char_in * slant) / figure_in)


def _scenario_axis(
    ax: Axes, labels: Sequence[str], size: tuple[float, float]
) -> tuple[float, float]:
    """The scenarios' labels under ax, slanted; the left and bottom figure fractions they need
    (the first label reaches out left of the axes)."""
    rotation = math.degrees(_SLANT)
    ax.set_xticks(range(len(labels)), labels, rotation=rotation, ha="right", rotation_mode="anchor")
    ax.tick_params(labelsize=_TICK_PT)
    ax.set_xlim(-0.6, len(labels) - 0.4)
    width, height = size
    left = _margin(labels[:1], width, slant=math.cos(_SLANT))
    return left, _margin(labels, height, slant=math.sin(_SLANT))


def _scale_labels(points: Sequence[RocPoint]) -> list[tuple[tuple[float, float], str]]:
    """Where to write the points' scales, and what: one label for the points within _NEAR of
    each other (neighbouring scales often land on one point: all detected, none false)."""
    groups: list[tuple[tuple[float, float], list[float]]] = []
    for p in points:
        xy = (p.false_positive_rate, p.detection_rate)
        near = next((g for g in groups if math.dist(g[0], xy) < _NEAR), None)
        if near is None:
            groups.append((xy, [p.scale]))
        else:
            near[1].append(p.scale)
    return [
        (xy, f"×{min(at):.2g}" if min(at) == max(at) else f"×{min(at):.2g}–{max(at):.2g}")
        for xy, at in groups
    ]


def _roc_figure(curves: Mapping[str, Sequence[RocPoint]]) -> Figure:
    figure, ax = plt.subplots(figsize=(6.5, 6.0), dpi=DPI)
    ax.plot([0, 1], [0, 1], ":", color="0.6", lw=0.8, label="chance")
    for k, (name, points) in enumerate(curves.items()):
        color, marker = _style(k)
        fpr = [p.false_positive_rate for p in points]
        rate = [p.detection_rate for p in points]
        ax.plot(fpr, rate, "-", marker=marker, color=color, lw=1.0, ms=4, label=name)
        # Offset per curve: curves that share a point do not print over each other.
        for xy, text in _scale_labels(points):
            ax.annotate(
                text,
                xy,
                xytext=(4, 3 - 8 * k),
                textcoords="offset points",
                fontsize=6,
                color=color,
                alpha=0.75,
            )
    ax.set_xlim(-0.03, 1.03)
    ax.set_ylim(-0.03, 1.03)
    ax.set_aspect("equal")
    ax.set_xlabel("false-positive rate (nominal runs)")
    ax.set_ylabel("detection rate (collision runs)")
    ax.set_title("ROC: thresholds scaled from the tuned ones", fontsize=10)
    ax.legend(fontsize=7, loc="lower right")
    ax.grid(True, lw=0.3)
    figure.subplots_adjust(left=0.1, right=0.97, top=0.94, bottom=0.09)
    return figure


def _nan(value: float | None) -> float:
    """None as NaN, which matplotlib leaves out of a line: one plot call for a whole series."""
    return math.nan if value is None else value


def _latency_figure(detectors: Sequence[str], runs: Sequence[CollisionRow]) -> Figure:
    width, height = max(7.0, 1.5 + 0.55 * len(runs)), 5.5
    figure, (flags, ax) = plt.subplots(
        2, 1, sharex=True, figsize=(width, height), dpi=DPI, height_ratios=(1, 5)
    )
    step = 0.8 / max(len(detectors), 1)
    for k, name in enumerate(detectors):
        color, marker = _style(k)
        x = np.arange(len(runs)) + (k - (len(detectors) - 1) / 2) * step
        latency = [_nan(r.latency_ms.get(name)) for r in runs]
        # Missed: judged (the key is there) and not found; early: alarmed before the contact.
        missed = [name in r.latency_ms and r.latency_ms[name] is None for r in runs]
        early = [r.early_alarm.get(name, False) for r in runs]
        ax.plot(x, latency, marker, color=color, ms=5, ls="none", label=name)
        flags.plot(x[missed], np.ones(sum(missed)), "x", color=color, ms=6, mew=1.5)
        flags.plot(x[early], np.zeros(sum(early)), "v", color=color, ms=5, mfc="none")
    # symlog: an alarm on the onset tick (0 ms) stays on the axis (log above 1 ms), and the
    # axis starts a little below 0 so that its marker shows whole.
    ax.set_yscale("symlog", linthresh=1.0)
    found = [v for r in runs for n in detectors if (v := r.latency_ms.get(n)) is not None]
    ax.set_ylim(-0.5, _LATENCY_HEADROOM * max(max(found, default=10.0), 1.0))
    ax.set_ylabel("detection latency [ms]")
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7, ncol=min(len(detectors), 5), loc="upper left")
    left, bottom = _scenario_axis(ax, [r.name for r in runs], (width, height))
    flags.set_yticks([0, 1], ["early alarm", "missed"])
    flags.set_ylim(-0.6, 1.6)
    flags.tick_params(labelsize=_TICK_PT)
    flags.grid(True, axis="x", lw=0.3)
    flags.set_title("Detection latency per collision scenario (blind runs)", fontsize=10)
    left = max(left, _margin(["early alarm"], width))
    figure.subplots_adjust(left=left, right=0.98, top=0.94, bottom=bottom, hspace=0.08)
    return figure


def _forces_label(name: str, run: CollisionRow | None) -> str:
    """The scenario and what sets its limit: the body region, and whether it was clamped."""
    if run is None:
        return name
    return f"{name} ({run.region}{', constrained' if run.constrained else ''})"


def _forces_figure(runs: Sequence[CollisionRow], outcomes: Sequence[GuardedOutcome]) -> Figure:
    blind = {r.name: r for r in runs}
    guarded = {o.name: o for o in outcomes}
    names = list(dict.fromkeys([*blind, *guarded]))  # the collision runs' order, then the rest
    before = [_nan(blind[n].peak_force_n if n in blind else None) for n in names]
    after = [_nan(guarded[n].peak_force_n if n in guarded else None) for n in names]
    # One region, one limit: the guarded run's where the blind run lacks it.
    limits = [
        _nan(next((s[n].force_limit_n for s in (guarded, blind) if n in s), None)) for n in names
    ]
    labels = [_forces_label(n, blind.get(n)) for n in names]
    width, height = max(7.0, 1.5 + 0.55 * len(names)), 5.0
    figure, ax = plt.subplots(figsize=(width, height), dpi=DPI)
    x = np.arange(len(names))
    ax.vlines(x, before, after, color="0.75", lw=1.0)
    ax.plot(x, before, "o", color="0.45", ms=6, ls="none", label="blind run (no reaction)")
    ax.plot(x, after, "D", color="tab:blue", ms=6, ls="none", label="guarded run (tanks react)")
    ax.plot(x, limits, "_", color="black", ms=16, mew=2, ls="none", label="ISO/TS 15066 limit")
    # A fifth above the highest point: the legend's row, clear of the data.
    ax.set_ylim(0.0, 1.2 * float(np.nanmax([*before, *after, *limits])))
    ax.set_ylabel("peak force on the body (its spring, K x) [N]")
    ax.set_title("Peak body force per collision scenario, before any probe", fontsize=10)
    ax.grid(True, axis="y", lw=0.3)
    ax.legend(fontsize=7, ncol=3, loc="upper left")
    left, bottom = _scenario_axis(ax, labels, (width, height))
    figure.subplots_adjust(left=max(left, 0.08), right=0.98, top=0.93, bottom=bottom)
    return figure


def _bars(
    ax: Axes,
    values: Sequence[float | None],
    offset: float,
    height: float,
    color: str,
    label: str,
    intervals: Sequence[tuple[float, float] | None] | None = None,
) -> None:
    """One horizontal bar a detector at its row + offset, with its interval's whiskers if given;
    "n/a" where the value is None (an absent bar would read as 0)."""
    y = np.arange(len(values)) + offset
    xerr = None
    if intervals is not None:
        xerr = np.array(
            [
                (math.nan, math.nan) if v is None or ci is None else (v - ci[0], ci[1] - v)
                for v, ci in zip(values, intervals, strict=True)
            ]
        ).T
    ax.barh(
        y,
        [_nan(v) for v in values],
        height=height,
        color=color,
        label=label,
        xerr=xerr,
        error_kw={"ecolor": "black", "elinewidth": 0.8, "capsize": 2},
    )
    for yi, v in zip(y, values, strict=True):
        if v is None:
            ax.text(0, yi, " n/a", va="center", fontsize=_TICK_PT, color="0.4")


def _summary_figure(detectors: Mapping[str, DetectorSummary]) -> Figure:
    names = list(detectors)
    rows = list(detectors.values())
    width, height = 10.0, max(3.0, 1.2 + 0.45 * len(names))
    figure, (rates, latency) = plt.subplots(1, 2, sharey=True, figsize=(width, height), dpi=DPI)
    detected, false = [d.detection_rate for d in rows], [d.false_positive_rate for d in rows]
    detected_ci = [d.detection_rate_ci for d in rows]
    false_ci = [d.false_positive_rate_ci for d in rows]
    _bars(rates, detected, -0.2, 0.38, "tab:blue", "detection rate", detected_ci)
    _bars(rates, false, 0.2, 0.38, "tab:red", "false-positive rate", false_ci)
    rates.set_xlim(0.0, 1.0)
    rates.set_xlabel("rate (whiskers: 95 % Wilson interval)")
    median = [d.median_latency_ms for d in rows]
    _bars(latency, median, 0.0, 0.5, "tab:green", "median")
    p90 = [_nan(None if d.detection_delay_ms is None else d.detection_delay_ms.p90) for d in rows]
    highest = [_nan(d.max_latency_ms) for d in rows]
    for at, label, shade in ((p90, "p90", "0.5"), (highest, "max", "black")):
        latency.plot(at, range(len(names)), "|", color=shade, ms=12, mew=2, label=label)
    latency.set_xlim(left=0.0)
    latency.set_xlabel("detection latency [ms]")
    rates.set_yticks(range(len(names)), names)
    rates.invert_yaxis()  # the table's order, top to bottom
    for ax in (rates, latency):
        ax.legend(fontsize=7, loc="lower right")
        ax.tick_params(labelsize=_TICK_PT)
        ax.grid(True, axis="x", lw=0.3)
    figure.suptitle("Detectors: rates and latency", fontsize=10)
    left = _margin(names, width)
    top, bottom = 1 - 0.35 / height, 0.55 / height
    figure.subplots_adjust(left=left, right=0.98, top=top, bottom=bottom, wspace=0.08)
    return figure


def write_battery_figures(result: Comparison, curves: SweepCurves, out_dir: Path) -> list[Path]:
    """roc.png, latency.png, forces.png and summary.png into out_dir (created if missing), those
    that have data; their paths."""
    runs, outcomes = result.collision_runs, result.guarded_outcomes
    roc = curves.by_detector()
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    if any(roc.values()):
        paths.append(save(_roc_figure(roc), out_dir / "roc.png"))
    if runs and result.detectors:
        figure = _latency_figure(list(result.detectors), runs)
        paths.append(save(figure, out_dir / "latency.png"))
    if runs or outcomes:
        paths.append(save(_forces_figure(runs, outcomes), out_dir / "forces.png"))
    if result.detectors:
        paths.append(save(_summary_figure(result.detectors), out_dir / "summary.png"))
    return paths


_COLUMNS: Final = (
    "detector",
    "detected [95 % CI]",
    "detection failures",
    "median latency [ms]",
    "p90 latency [ms]",
    "max latency [ms]",
    "false positives",
    "false-positive rate [95 % CI]",
    "false alarms (per nominal hour)",
    "median peak body force [N]",
    "thresholds",
)


def _cell(value: float | None, form: str = "{:.1f}") -> str:
    return "–" if value is None else form.format(value)


def _tr(cells: Sequence[str], tag: str = "td") -> str:
    """A table row; its first cell a header (the row's name)."""
    first, *rest = (html.escape(c) for c in cells)
    return f"<tr><th>{first}</th>{''.join(f'<{tag}>{c}</{tag}>' for c in rest)}</tr>"


def _detector_row(name: str, d: DetectorSummary) -> str:
    delay = d.detection_delay_ms
    per_hour = _cell(d.false_alarms_per_hour)
    thresholds = " ".join(f"{t:g}" for t in d.thresholds)
    return _tr(
        [
            name,
            percent_with_interval(d.detection_rate, d.detection_rate_ci),
            f"{d.detection_failures}/{d.collisions}",
            _cell(d.median_latency_ms),
            _cell(None if delay is None else delay.p90),
            _cell(d.max_latency_ms),
            f"{d.false_positives}/{d.nominal_runs}",
            percent_with_interval(d.false_positive_rate, d.false_positive_rate_ci),
            f"{d.false_alarms} ({per_hour}/h)",
            _cell(d.median_peak_force_n),
            thresholds,
        ]
    )


def write_battery_page(result: Comparison, figures: Sequence[Path], out_dir: Path) -> Path:
    """index.html in out_dir (created if missing): the battery's detector table and the figures,
    linked relative to out_dir so that the directory moves as one. Its path."""
    battery = html.escape(result.battery)
    counts = (
        f"{result.nominal_training} nominal training runs, {result.nominal_judged} judged "
        f"nominal runs, {result.collisions} collision runs"
    )
    table = _tr(_COLUMNS, "th") + "".join(
        _detector_row(name, d) for name, d in result.detectors.items()
    )
    images = "".join(
        f'<figure><img src="{html.escape(Path(os.path.relpath(p, out_dir)).as_posix())}" '
        f'alt="{html.escape(p.stem)}"></figure>'
        for p in figures
    )
    page = (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>tankguard compare: {battery}</title>"
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "th,td{text-align:left;padding-right:1em}img{max-width:100%}</style></head><body>"
        f"<h1>Battery {battery}</h1><p>{html.escape(counts)}.</p>"
        f"<h2>Detectors</h2><table>{table}</table>{images}</body></html>"
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    index = out_dir / "index.html"
    index.write_text(page, encoding="utf-8")
    return index
