"""The detector comparison over a battery's recordings: tuned on nominal training runs, judged on
the other nominal runs and the collision runs; and threshold sweeps for each detector's ROC.

The rows (each a detector at one set of thresholds):

- tank: the controller's tanks against the calibrated bounds (threshold 0 J, as live);
- builtin_franka_ros: the FCI estimate at franka_ros's collision thresholds;
- tank_tuned: the tanks with bounds tuned as the others' thresholds: each tank's half-width
  1.1 x the farthest its tank strayed from the bounds' middle in the training runs (the live
  bounds are the calibration run's spread plus a fixed 0.1 J margin, set before any training);
- builtin_tuned, observer_tuned: per channel, 1.1 x the largest signal in the training runs, the
  lowest thresholds with no false positive there (TUNING_MARGIN above it).

A collision run is detected when an alarm comes at or after the true contact onset and within
DETECTION_WINDOW_NS; latency is alarm - onset. The detection runs are blind (the safety layer
monitors but does not react) so that every detector sees the same, unanswered collision; the
physical outcome (forces, energy, compliance) comes from the run where the tanks react.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np

from tankguard.analysis.detector_study import RunSignals, first_alarm
from tankguard.control.detection import FRANKA_ROS_THRESHOLDS
from tankguard.protocol.robot import NUM_JOINTS, Vector

__all__ = [
    "DETECTION_WINDOW_NS",
    "TUNING_MARGIN",
    "DetectorRow",
    "collision_result",
    "detector_rows",
    "sweep",
    "table",
    "tuned_thresholds",
]

TUNING_MARGIN: Final = 1.1
DETECTION_WINDOW_NS: Final = 2_000_000_000
_TANK_ZERO: Final = np.zeros(NUM_JOINTS)
_SWEPT: Final = (("tank", "tank_deviation"), ("builtin", "builtin"), ("observer", "observer"))
"""(curve name, signal source): the tanks are swept on their deviation, so that bounds
narrower than the live ones are on the curve too."""


@dataclass(frozen=True)
class DetectorRow:
    """One detector at one set of thresholds, and the signals it reads."""

    name: str
    source: str
    thresholds: Vector


def tuned_thresholds(training: Sequence[RunSignals], source: str) -> Vector:
    """Per channel, TUNING_MARGIN x the largest training signal."""
    peak: Vector = np.max([run.signals[source].max(axis=0) for run in training], axis=0)
    tuned: Vector = peak * TUNING_MARGIN
    return tuned


def detector_rows(training: Sequence[RunSignals]) -> list[DetectorRow]:
    """The table's rows, tuned on the training runs."""
    return [
        DetectorRow("tank", "tank", _TANK_ZERO),
        DetectorRow("tank_tuned", "tank_deviation", tuned_thresholds(training, "tank_deviation")),
        DetectorRow("builtin_franka_ros", "builtin", FRANKA_ROS_THRESHOLDS),
        DetectorRow("builtin_tuned", "builtin", tuned_thresholds(training, "builtin")),
        DetectorRow("observer_tuned", "observer", tuned_thresholds(training, "observer")),
    ]


def collision_result(run: RunSignals, row: DetectorRow) -> float | None:
    """[ms] the detection latency in a collision run, None when missed (or no contact)."""
    if run.onset_ns is None:
        return None
    alarm = first_alarm(run, row.source, row.thresholds, after_ns=run.onset_ns)
    if alarm is None or alarm - run.onset_ns > DETECTION_WINDOW_NS:
        return None
    return (alarm - run.onset_ns) * 1e-6


def _summary(
    row: DetectorRow, judged: Sequence[RunSignals], collisions: Sequence[RunSignals]
) -> dict[str, Any]:
    latencies = [collision_result(run, row) for run in collisions]
    found = [x for x in latencies if x is not None]
    false_positives = sum(
        first_alarm(run, row.source, row.thresholds) is not None for run in judged
    )
    return {
        "detection_rate": len(found) / len(collisions) if collisions else None,
        "median_latency_ms": float(np.median(found)) if found else None,
        "max_latency_ms": float(np.max(found)) if found else None,
        "false_positives": false_positives,
        "nominal_runs": len(judged),
        "thresholds": [round(float(x), 4) for x in row.thresholds],
    }


def table(
    training: Sequence[RunSignals], judged: Sequence[RunSignals], collisions: Sequence[RunSignals]
) -> dict[str, dict[str, Any]]:
    """Per detector row: detection_rate, median/max latency [ms], false positives on judged."""
    return {row.name: _summary(row, judged, collisions) for row in detector_rows(training)}


def sweep(
    training: Sequence[RunSignals],
    nominal: Sequence[RunSignals],
    collisions: Sequence[RunSignals],
    scales: Sequence[float] = tuple(np.geomspace(0.25, 4.0, 13)),
) -> dict[str, list[dict[str, float]]]:
    """Each detector's ROC: thresholds = scale x tuned (the tanks: scale x the tuned bounds'
    half-widths, below and above the live bounds), false-positive rate on nominal runs against
    the detection rate on collision runs."""
    curves: dict[str, list[dict[str, float]]] = {}
    for name, source in _SWEPT:
        base = tuned_thresholds(training, source)
        points = []
        for scale in scales:
            row = DetectorRow(name, source, base * scale)
            summary = _summary(row, nominal, collisions)
            points.append(
                {
                    "scale": float(scale),
                    "false_positive_rate": summary["false_positives"] / max(len(nominal), 1),
                    "detection_rate": summary["detection_rate"] or 0.0,
                }
            )
        curves[name] = points
    return curves
