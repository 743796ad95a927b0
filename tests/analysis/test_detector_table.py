"""The detector table over synthetic runs whose alarms are known: the counts, the per-hour rate
of the alarm episodes, the latency quantiles, the Wilson intervals; and its rows."""

from __future__ import annotations

import numpy as np
import pytest

from tankguard.analysis.battery.body_trace import BodyTrace
from tankguard.analysis.battery.detector_study import RunSignals, alarm_episodes
from tankguard.analysis.battery.detector_table import DetectorRow, detector_rows, table
from tankguard.analysis.battery.statistics import wilson_interval
from tankguard.control.detection import FRANKA_ROS_THRESHOLDS, LIBFRANKA_EXAMPLES_THRESHOLDS
from tankguard.protocol.robot import NUM_JOINTS

_TICKS = 10_001  # 1 ms apart: 10 s from the first tick to the last
_ONSET_MS = 2_000


def _run(over: tuple[tuple[int, int], ...] = (), onset_ms: int | None = None) -> RunSignals:
    """A run whose built-in signal is 15 N m on joint 1 over the tick ranges [start, stop), 0
    elsewhere: over libfranka's examples' 10 N m, under franka_ros's 20 N m."""
    signal = np.zeros((_TICKS, NUM_JOINTS + 6))
    for start, stop in over:
        signal[start:stop, 0] = 15.0
    return RunSignals(
        path="synthetic",
        time_ns=np.arange(_TICKS, dtype=np.int64) * 1_000_000,
        signals={"builtin": signal},
        tcp_position=np.zeros((_TICKS, 3)),
        fci_collision=np.zeros(_TICKS, dtype=bool),
        onset_ns=None if onset_ms is None else onset_ms * 1_000_000,
        body=BodyTrace.empty(),
        compliant_ns=None,
        detected_ns=None,
    )


# Alarm episodes 2, 0, 1 (to the end), 1 (from the first tick): 4 in 3 of 4 runs, 40 s.
JUDGED = (
    _run(((1_000, 1_010), (5_000, 5_020))),
    _run(),
    _run(((9_000, _TICKS),)),
    _run(((0, 5),)),
)
# Detected after 0, 10, 20 and 30 ms; an early alarm; a miss; a run without contact (no count).
COLLISIONS = (
    *(_run(((_ONSET_MS + ms, _TICKS),), _ONSET_MS) for ms in (0, 10, 20, 30)),
    _run(((1_000, _TICKS),), _ONSET_MS),
    _run((), _ONSET_MS),
    _run(((_ONSET_MS, _TICKS),)),
)
ROWS = (
    DetectorRow("libfranka", "builtin", LIBFRANKA_EXAMPLES_THRESHOLDS),
    DetectorRow("franka_ros", "builtin", FRANKA_ROS_THRESHOLDS),
)


def test_each_stretch_over_a_threshold_is_one_alarm() -> None:
    thresholds = LIBFRANKA_EXAMPLES_THRESHOLDS
    assert [alarm_episodes(run, "builtin", thresholds) for run in JUDGED] == [2, 0, 1, 1]
    assert JUDGED[0].duration_s == pytest.approx(10.0)


def test_a_detector_that_alarms_counts_its_alarms_delays_and_intervals() -> None:
    row = table(ROWS, JUDGED, COLLISIONS)["libfranka"]
    # The survey's metrics.
    assert row.detection_failures == 2  # the early alarm and the miss
    assert row.false_alarms == 4
    delay = row.detection_delay_ms
    assert delay is not None
    assert (delay.median, delay.p90, delay.max) == pytest.approx((15.0, 27.0, 30.0))
    # The table's own, each rate with its interval.
    assert row.collisions == 6
    assert row.detection_rate == pytest.approx(4 / 6)
    assert row.detection_rate_ci == pytest.approx(wilson_interval(4, 6))
    assert row.early_alarms == 1
    assert (row.median_latency_ms, row.max_latency_ms) == (15.0, 30.0)
    assert (row.false_positives, row.nominal_runs) == (3, 4)
    assert row.false_positive_rate == pytest.approx(0.75)
    assert row.false_positive_rate_ci == pytest.approx(wilson_interval(3, 4))
    assert row.nominal_hours == pytest.approx(40.0 / 3600.0)
    assert row.false_alarms_per_hour == pytest.approx(360.0)


def test_a_detector_that_never_alarms_has_rates_of_zero_with_their_intervals() -> None:
    row = table(ROWS, JUDGED, COLLISIONS)["franka_ros"]
    assert (row.detection_rate, row.false_positive_rate, row.false_alarms_per_hour) == (0, 0, 0)
    assert row.detection_rate_ci == pytest.approx((0.0, 0.3903), abs=1e-4)
    assert row.false_positive_rate_ci == pytest.approx((0.0, 0.4899), abs=1e-4)
    assert row.detection_delay_ms is None
    assert row.median_latency_ms is None
    assert row.detection_failures == 6


def test_without_runs_the_rates_and_their_intervals_are_none() -> None:
    row = table(ROWS, (), ())["libfranka"]
    assert (row.detection_rate, row.detection_rate_ci) == (None, None)
    assert (row.false_positive_rate, row.false_positive_rate_ci) == (None, None)
    assert (row.nominal_hours, row.false_alarms_per_hour) == (0.0, None)


def test_the_builtin_detector_is_judged_at_both_fixed_settings() -> None:
    tuned = {
        "builtin": np.ones(NUM_JOINTS + 6),
        "observer": np.ones(NUM_JOINTS),
        "still_observer": np.ones(NUM_JOINTS),
    }
    rows = {row.name: row for row in detector_rows(tuned)}
    assert list(rows) == [
        "tank",
        "builtin_franka_ros",
        "builtin_libfranka_examples",
        "builtin_tuned",
        "observer_tuned",
        "tank_or_still_force",
    ]
    libfranka = rows["builtin_libfranka_examples"]
    assert libfranka.source == "builtin"
    np.testing.assert_array_equal(libfranka.thresholds, np.full(13, 10.0))
