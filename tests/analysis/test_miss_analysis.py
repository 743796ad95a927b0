"""A miss's causes: a still arm and a touch below the tanks' floor make it invisible to any
energy detector; a moving arm or energy enough leave it to the bounds."""

from __future__ import annotations

import numpy as np
import pytest

from tankguard.analysis.battery.body_trace import BodyTrace
from tankguard.analysis.battery.detector_study import RunSignals
from tankguard.analysis.battery.detector_table import CollisionResult
from tankguard.analysis.battery.index import BodyPart
from tankguard.analysis.battery.miss_analysis import miss_cause

_TICKS = 3000
_ONSET = 1000  # [ms]
_LOWER_ARM = BodyPart(name="lower_arm", region="lower_arm", constrained=False, phase="lift")


def _run(speed_m_s: float, energy_j: float) -> RunSignals:
    """The TCP moving at speed_m_s along x; a touch at 1 s that moves energy_j into the body
    over 10 ms and presses it 1 mm; the tanks 2 mJ inside their bounds at their nearest."""
    time_ns = np.arange(_TICKS, dtype=np.int64) * 1_000_000
    tcp = np.zeros((_TICKS, 3))
    tcp[:, 0] = speed_m_s * time_ns * 1e-9
    tank = np.full((_TICKS, 7), -0.05)
    tank[_ONSET + 5, 3] = -0.002
    contact, compression = np.zeros(_TICKS), np.zeros(_TICKS)
    contact[_ONSET : _ONSET + 10], compression[_ONSET : _ONSET + 10] = 20.0, 0.001
    energy = np.clip((np.arange(_TICKS) - _ONSET + 1) / 10, 0.0, 1.0) * energy_j
    return RunSignals(
        path="synthetic",
        time_ns=time_ns,
        signals={"tank": tank},
        tcp_position=tcp,
        fci_collision=np.zeros(_TICKS, dtype=bool),
        onset_ns=_ONSET * 1_000_000,
        body=BodyTrace(time_ns, contact, compression, energy),
        compliant_ns=None,
        detected_ns=None,
    )


def test_a_still_arm_touched_below_the_floor_is_invisible() -> None:
    cause = miss_cause(_run(0.001, 0.0004), _LOWER_ARM, CollisionResult(None, early=False))
    assert cause.causes == ("still arm", "below the floor")
    assert cause.invisible
    assert cause.flagged
    assert cause.tcp_speed_mm_s == pytest.approx(1.0)
    assert cause.energy_mj == pytest.approx(0.4)
    assert cause.tank_excess_mj == pytest.approx(-2.0)
    assert cause.contact_ms == pytest.approx(10.0)
    assert cause.peak_force_n == pytest.approx(40.0)  # the lower arm's 40 N/mm at 1 mm


def test_a_miss_with_energy_on_a_moving_arm_is_the_bounds() -> None:
    cause = miss_cause(_run(0.2, 0.05), _LOWER_ARM, CollisionResult(None, early=False))
    assert cause.causes == ()
    assert cause.flagged
    assert not cause.invisible


def test_a_late_detection_is_explained_and_one_in_time_is_not() -> None:
    late = miss_cause(_run(0.001, 0.05), _LOWER_ARM, CollisionResult(80.0, early=False))
    assert late.flagged
    assert late.causes == ("still arm",)
    in_time = miss_cause(_run(0.001, 0.0004), _LOWER_ARM, CollisionResult(12.0, early=False))
    assert not in_time.flagged
    assert in_time.causes == ()
