"""The still arm: the TCP's speed over the window before a tick, and the force check that arms
once the arm has settled, reading the change from there; the fused row or's it with the tanks."""

from __future__ import annotations

import numpy as np
import pytest

from tankguard.analysis.battery.body_trace import BodyTrace
from tankguard.analysis.battery.detector_study import RunSignals
from tankguard.analysis.battery.detector_table import (
    TANK_ROW,
    DetectorRow,
    collision_result,
    tuned_thresholds,
)
from tankguard.analysis.battery.still_arm import (
    STILL_SETTLE_NS,
    settled_change,
    still_ticks,
    tcp_speeds_mm_s,
)
from tankguard.protocol.robot import NUM_JOINTS

_TICKS = 2000  # 1 ms apart
_TIME = np.arange(_TICKS, dtype=np.int64) * 1_000_000


def _tcp(moving: tuple[int, int], speed_mm_s: float) -> np.ndarray:
    """A TCP still but for ticks [start, stop), where it moves along x at speed_mm_s."""
    step = np.zeros(_TICKS)
    step[moving[0] : moving[1]] = speed_mm_s * 1e-6  # [m] a 1 ms tick
    return np.column_stack([np.cumsum(step), np.zeros(_TICKS), np.zeros(_TICKS)])


def test_the_speed_is_the_mean_over_the_window_before_each_tick() -> None:
    speeds = tcp_speeds_mm_s(_TIME, _tcp((500, 1000), 50.0))
    assert speeds[0] == 0.0
    assert speeds[400] == 0.0
    assert speeds[800] == pytest.approx(50.0)
    assert speeds[1010] == pytest.approx(50.0 * 9 / 20)  # ticks 991-999 of the window moved
    assert speeds[1100] == 0.0
    still = still_ticks(_TIME, _tcp((500, 1000), 50.0))
    assert still[:500].all()
    assert not still[800]
    assert still[1100:].all()


def test_the_check_reads_the_change_since_the_arm_settled() -> None:
    tcp = _tcp((500, 1000), 50.0)  # still until 0.5 s, moving, still again from ~1.02 s
    signal = np.full((_TICKS, 1), 2.0)  # a bias the check must not read
    signal[300:, 0] = 5.0  # a step while still and armed
    signal[1100:, 0] = 9.0  # a step before the arm settled again: the new baseline
    signal[1500:, 0] = 10.0
    change = settled_change(_TIME, tcp, signal)
    settle = STILL_SETTLE_NS // 1_000_000
    assert (change[:settle] == 0.0).all()  # not yet armed: the bias is no change
    assert (change[settle:300] == 0.0).all()
    assert change[300:500, 0] == pytest.approx(3.0)
    assert (change[510 : 1020 + settle] == 0.0).all()  # moving, then settling again
    assert change[1400, 0] == 0.0  # armed at 9
    assert change[1500, 0] == pytest.approx(1.0)


def _run(tank_over_ms: int | None, observer_step_ms: int | None) -> RunSignals:
    """A still arm touched at 1 s: the tanks out of bounds from tank_over_ms, the observer's
    estimate up by 3 N m on joint 1 from observer_step_ms (None: never)."""
    tank = np.full((_TICKS, NUM_JOINTS), -0.01)
    if tank_over_ms is not None:
        tank[tank_over_ms:, 2] = 0.002
    observer = np.full((_TICKS, NUM_JOINTS), 1.5)  # the estimate's bias
    if observer_step_ms is not None:
        observer[observer_step_ms:, 0] = 4.5
    return RunSignals(
        path="synthetic",
        time_ns=_TIME,
        signals={"tank": tank, "observer": observer},
        tcp_position=np.zeros((_TICKS, 3)),
        fci_collision=np.zeros(_TICKS, dtype=bool),
        onset_ns=1_000_000_000,
        body=BodyTrace.empty(),
        compliant_ns=None,
        detected_ns=None,
    )


def test_the_fused_row_alarms_when_either_does() -> None:
    nominal = _run(None, None)
    nominal.signals["observer"][700:, 3] = 1.8  # the training runs' own change: 0.3 N m
    thresholds = tuned_thresholds([nominal], "still_observer")
    assert thresholds[3] == pytest.approx(1.1 * 0.3)
    fused = DetectorRow("tank_or_still_force", "still_observer", thresholds, ored=TANK_ROW)
    still_touch = _run(None, 1_004)
    assert collision_result(still_touch, TANK_ROW).latency_ms is None
    assert collision_result(still_touch, fused).latency_ms == pytest.approx(4.0)
    moving_touch = _run(1_007, None)
    assert collision_result(moving_touch, fused).latency_ms == pytest.approx(7.0)
    assert collision_result(_run(1_009, 1_002), fused).latency_ms == pytest.approx(2.0)
    assert collision_result(_run(None, None), fused).latency_ms is None
