"""The detector comparison over a battery's recordings: tuned on nominal training runs, judged on
the other nominal runs and the collision runs; and threshold sweeps for each detector's ROC.

The rows (each a detector at one set of thresholds, all set from the same nominal training runs):

- tank: the controller's tanks against their bounds (threshold 0 J, as live); the bounds are
  calibrated on the training runs (workflows.battery): E_TF -/+ (TANK_FLOOR_J + TUNING_MARGIN
  x the farthest a training run's tank strayed), the rule the other rows follow;
- builtin_franka_ros, builtin_libfranka_examples: the FCI estimate at a fixed setting
  (BUILTIN_SETTINGS), the thresholds a Panda ships with in franka_ros and in libfranka's examples;
- builtin_tuned, observer_tuned: per channel, TUNING_MARGIN x the largest signal in the training
  runs, the lowest thresholds with no false positive there;
- tank_or_still_force: the tanks, or'ed with a force check where they are blind, on a still arm
  (the observer's change since the arm settled, analysis.battery.still_arm), tuned by the same
  rule on the training runs. A fourth detector beside the tanks, never in their place: only the
  tanks react live.

A collision run is detected when the first alarm of the run comes at or after the true contact
onset and within DETECTION_WINDOW_NS (a run without contact counts for no detector); latency is
alarm - onset. An alarm before the onset is an early alarm: a false alarm in that run, not a
detection. The detection runs are blind (the safety layer monitors but does not react) so that
every detector sees the same, unanswered collision; the physical outcome (forces, energy,
compliance) comes from the run where the tanks react.

Each rate has its 95 % Wilson interval (analysis.battery.statistics): a battery's tens of runs
bound a real Panda's rates only that far. False alarms count twice: the judged nominal runs with
one (the false-positive rate, per run), and every alarm episode in them over their recorded
hours (per hour of nominal operation, as the literature counts them). The survey's metrics
(Haddadin et al., "Robot Collisions: A Survey on Detection, Isolation, and Identification",
T-RO 2017) go by its names: detection delay, detection failures, false alarms.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from tankguard.analysis.battery.detector_study import (
    RunSignals,
    episodes,
    first_tick,
    over_threshold,
    signal_of,
)
from tankguard.analysis.battery.statistics import wilson_interval
from tankguard.control.detection import FRANKA_ROS_THRESHOLDS, LIBFRANKA_EXAMPLES_THRESHOLDS
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.robot import NUM_JOINTS, Vector

__all__ = [
    "BUILTIN_SETTINGS",
    "DETECTION_WINDOW_NS",
    "TANK_FLOOR_J",
    "TANK_ROW",
    "TUNED_SOURCES",
    "TUNING_MARGIN",
    "CollisionResult",
    "DetectionDelay",
    "DetectorRow",
    "DetectorSummary",
    "RocPoint",
    "SweepCurves",
    "collision_result",
    "detector_rows",
    "per_collision",
    "sweep",
    "table",
    "tells_something",
    "tune",
    "tuned_thresholds",
]

TUNING_MARGIN: Final = 1.1
TANK_FLOOR_J: Final = 0.001
"""[J] the tanks' bounds are never narrower than this beyond E_TF: by estimate ~6 sigma of the
random walk that 1e-3 rad/s of velocity noise on ~1 N m of torque gives a tank over the 30 s
task (0.17 mJ)."""
DETECTION_WINDOW_NS: Final = 2_000_000_000
TUNED_SOURCES: Final = ("builtin", "observer", "still_observer")
BUILTIN_SETTINGS: Final[Mapping[str, Vector]] = {
    "builtin_franka_ros": FRANKA_ROS_THRESHOLDS,
    "builtin_libfranka_examples": LIBFRANKA_EXAMPLES_THRESHOLDS,
}
"""The built-in detector's fixed settings by row name: what a real Panda runs untuned."""


@dataclass(frozen=True)
class DetectorRow:
    """One detector at one set of thresholds, and the signals it reads; or'ed: another row
    whose alarms are this row's too (a fused detector)."""

    name: str
    source: str
    thresholds: Vector
    ored: DetectorRow | None = None

    def alarms(self, run: RunSignals) -> npt.NDArray[np.bool_]:
        """Per tick, whether the detector alarms."""
        over = over_threshold(run, self.source, self.thresholds)
        return over if self.ored is None else over | self.ored.alarms(run)


TANK_ROW: Final = DetectorRow("tank", "tank", np.zeros(NUM_JOINTS))
"""The tanks' row: an alarm once a tank leaves its bounds (tuned through the bounds, not here)."""


def tuned_thresholds(training: Sequence[RunSignals], source: str) -> Vector:
    """Per channel, TUNING_MARGIN x the largest training signal."""
    peak: Vector = np.max([signal_of(run, source).max(axis=0) for run in training], axis=0)
    tuned: Vector = peak * TUNING_MARGIN
    return tuned


def tune(training: Sequence[RunSignals]) -> dict[str, Vector]:
    """The tuned thresholds of the threshold detectors (TUNED_SOURCES) on the training runs."""
    return {source: tuned_thresholds(training, source) for source in TUNED_SOURCES}


def detector_rows(tuned: Mapping[str, Vector]) -> list[DetectorRow]:
    """The table's rows at tune's thresholds (the tanks: tuned through their bounds)."""
    still = np.asarray(tuned["still_observer"])
    return [
        TANK_ROW,
        *(DetectorRow(name, "builtin", at) for name, at in BUILTIN_SETTINGS.items()),
        DetectorRow("builtin_tuned", "builtin", np.asarray(tuned["builtin"])),
        DetectorRow("observer_tuned", "observer", np.asarray(tuned["observer"])),
        DetectorRow("tank_or_still_force", "still_observer", still, ored=TANK_ROW),
    ]


@dataclass(frozen=True)
class CollisionResult:
    """One detector on one collision run: latency [ms] (None: missed), and whether it alarmed
    before the contact began (then it is not a detection)."""

    latency_ms: float | None
    early: bool


def collision_result(run: RunSignals, row: DetectorRow) -> CollisionResult:
    """The detector's result on a collision run (no contact at all: missed)."""
    if run.onset_ns is None:
        return CollisionResult(None, early=False)
    alarm = first_tick(run, row.alarms(run))
    if alarm is None or alarm - run.onset_ns > DETECTION_WINDOW_NS:
        return CollisionResult(None, early=False)
    if alarm < run.onset_ns:
        return CollisionResult(None, early=True)
    return CollisionResult((alarm - run.onset_ns) * 1e-6, early=False)


def tells_something(run: RunSignals, collision: bool, rows: Sequence[DetectorRow]) -> bool:
    """Whether a run's full recording is worth keeping: a nominal run a row alarms on, a
    collision run without contact, or one a row misses or alarms on early."""
    if not collision:
        return any(episodes(row.alarms(run)) for row in rows)
    return run.onset_ns is None or any(
        collision_result(run, row).latency_ms is None for row in rows
    )


@dataclass(frozen=True)
class DetectionDelay(JsonRecord):
    """[ms] the detection delay over the detected collisions: median, 90th percentile (numpy's
    linear interpolation between ranks: p95 of a battery's ~15 collisions is about its max) and
    max."""

    median: float
    p90: float
    max: float

    @classmethod
    def of(cls, latencies_ms: Sequence[float]) -> DetectionDelay | None:
        """The quantiles of latencies_ms, None without any."""
        if not latencies_ms:
            return None
        median, p90, highest = np.quantile(latencies_ms, (0.5, 0.9, 1.0))
        return cls(median=float(median), p90=float(p90), max=float(highest))


@dataclass(frozen=True)
class DetectorSummary(JsonRecord):
    """A detector row of the table: over the collision runs with contact, the detection rate
    (None: no collision run touched) and latencies [ms]; over the judged nominal runs, the runs
    with a false alarm (false_positives, false_positive_rate) and the alarm episodes
    (false_alarms, false_alarms_per_hour); early alarms; each rate's 95 % Wilson interval (low,
    high). The survey's names: detection_delay_ms, detection_failures (the collisions with
    contact it did not detect, early alarms included), false_alarms. median_peak_force_n, the
    comparison's (None until it sets it). Made by of, which derives the rates from the counts."""

    detection_rate: float | None
    collisions: int
    median_latency_ms: float | None
    max_latency_ms: float | None
    false_positives: int
    nominal_runs: int
    early_alarms: int
    thresholds: tuple[float, ...]
    detection_rate_ci: tuple[float, float] | None
    false_positive_rate: float | None
    false_positive_rate_ci: tuple[float, float] | None
    nominal_hours: float
    false_alarms_per_hour: float | None
    detection_delay_ms: DetectionDelay | None
    detection_failures: int
    false_alarms: int
    median_peak_force_n: float | None = None

    @classmethod
    def of(
        cls,
        *,
        thresholds: Vector,
        latencies_ms: Sequence[float],
        collisions: int,
        early_alarms: int,
        false_alarms_by_run: Sequence[int],
        nominal_hours: float,
    ) -> DetectorSummary:
        """The row from its counts: the latencies of the detected collisions among collisions
        (with contact), each judged nominal run's alarm episodes, those runs' hours."""
        detected, runs = len(latencies_ms), len(false_alarms_by_run)
        false_positives = sum(n > 0 for n in false_alarms_by_run)
        false_alarms = sum(false_alarms_by_run)
        delay = DetectionDelay.of(latencies_ms)
        return cls(
            detection_rate=detected / collisions if collisions else None,
            collisions=collisions,
            median_latency_ms=None if delay is None else delay.median,
            max_latency_ms=None if delay is None else delay.max,
            false_positives=false_positives,
            nominal_runs=runs,
            early_alarms=early_alarms,
            thresholds=tuple(round(float(x), 4) for x in thresholds),
            detection_rate_ci=wilson_interval(detected, collisions),
            false_positive_rate=false_positives / runs if runs else None,
            false_positive_rate_ci=wilson_interval(false_positives, runs),
            nominal_hours=nominal_hours,
            false_alarms_per_hour=false_alarms / nominal_hours if nominal_hours > 0 else None,
            detection_delay_ms=delay,
            detection_failures=collisions - detected,
            false_alarms=false_alarms,
        )


def _summary(
    row: DetectorRow, judged: Sequence[RunSignals], collisions: Sequence[RunSignals]
) -> DetectorSummary:
    # A run in which the part never touched the robot tests no detector.
    touched = [run for run in collisions if run.onset_ns is not None]
    results = [collision_result(run, row) for run in touched]
    return DetectorSummary.of(
        thresholds=row.thresholds,
        latencies_ms=[r.latency_ms for r in results if r.latency_ms is not None],
        collisions=len(touched),
        early_alarms=sum(r.early for r in results),
        false_alarms_by_run=[episodes(row.alarms(run)) for run in judged],
        nominal_hours=sum(run.duration_s for run in judged) / 3600.0,
    )


def table(
    rows: Sequence[DetectorRow], judged: Sequence[RunSignals], collisions: Sequence[RunSignals]
) -> dict[str, DetectorSummary]:
    """Per detector row: its DetectorSummary over the judged nominal and the collision runs."""
    return {row.name: _summary(row, judged, collisions) for row in rows}


def per_collision(
    rows: Sequence[DetectorRow], collisions: Sequence[RunSignals]
) -> list[dict[str, CollisionResult]]:
    """Each collision run's result by detector row."""
    return [{row.name: collision_result(run, row) for row in rows} for run in collisions]


@dataclass(frozen=True)
class RocPoint(JsonRecord):
    """One point of a detector's ROC: its thresholds' scale, and the rates there."""

    scale: float
    false_positive_rate: float
    detection_rate: float


@dataclass(frozen=True)
class SweepCurves(JsonRecord):
    """Each detector's ROC (sweep), in the order of the scales."""

    tank: tuple[RocPoint, ...]
    builtin: tuple[RocPoint, ...]
    observer: tuple[RocPoint, ...]

    def by_detector(self) -> dict[str, tuple[RocPoint, ...]]:
        """The curves by detector name, in this order."""
        return {"tank": self.tank, "builtin": self.builtin, "observer": self.observer}


def sweep(
    tuned: Mapping[str, Vector],
    judged: Sequence[RunSignals],
    collisions: Sequence[RunSignals],
    scales: Sequence[float] = tuple(np.geomspace(0.25, 4.0, 13)),
) -> SweepCurves:
    """Each detector's ROC: thresholds = scale x tuned (the tanks: bounds scale x as wide as the
    live ones), the false-positive rate on the judged nominal runs against the detection rate."""

    def curve(name: str, source: str, base: Vector) -> tuple[RocPoint, ...]:
        points = []
        for scale in scales:
            summary = _summary(DetectorRow(name, source, base * scale), judged, collisions)
            points.append(
                RocPoint(
                    scale=float(scale),
                    false_positive_rate=summary.false_positive_rate or 0.0,
                    detection_rate=summary.detection_rate or 0.0,
                )
            )
        return tuple(points)

    return SweepCurves(
        tank=curve("tank", "tank_deviation", np.ones(NUM_JOINTS)),
        builtin=curve("builtin", "builtin", np.asarray(tuned["builtin"])),
        observer=curve("observer", "observer", np.asarray(tuned["observer"])),
    )
