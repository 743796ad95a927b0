"""A collision's forces: the body's (its spring's K x) against the limit, the pad's contact force
beside it, and before the probe, whose own contact is reported apart."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tankguard.analysis.battery.body_trace import BodyTrace
from tankguard.analysis.battery.comparison import collision_outcome, collision_row
from tankguard.analysis.battery.detector_study import RunSignals
from tankguard.analysis.battery.index import BodyPart
from tankguard.analysis.battery.probe import ProbeRamp

_TICKS = 3000  # 1 ms each
_CHEST = BodyPart(name="chest", region="chest", constrained=True, phase="approach")  # 25 N/mm
_PROBE = ProbeRamp(start_s=2.0, direction=(1.0, 0.0, 0.0))


def _guarded_run() -> RunSignals:
    """A clamped chest struck at 1 s: the pad's first tick carries 300 N while its spring is
    pressed 2 mm, 4 mm (100 N) at its deepest; the robot's reflex at 1.5 s. From the probe's
    start at 2 s its push presses the chest 10 mm with 500 N on the contact, and trips the
    reflex again."""
    time_ns = np.arange(_TICKS, dtype=np.int64) * 1_000_000
    contact, compression = np.zeros(_TICKS), np.zeros(_TICKS)
    contact[1000], compression[1000] = 300.0, 0.002
    contact[1001:1100], compression[1001:1100] = 90.0, 0.004
    contact[2300], compression[2300] = 500.0, 0.010
    reflex = np.zeros(_TICKS, dtype=bool)
    reflex[[1500, 2400]] = True
    return RunSignals(
        path="synthetic",
        time_ns=time_ns,
        signals={},
        tcp_position=np.zeros((_TICKS, 3)),
        fci_collision=reflex,
        onset_ns=1_000_000_000,
        body=BodyTrace(time_ns, contact, compression, np.linspace(0.0, 0.3, _TICKS)),
        compliant_ns=1_050_000_000,
        detected_ns=1_010_000_000,
    )


def test_the_guarded_outcome_is_the_bodys_force_before_the_probe() -> None:
    outcome = collision_outcome(_guarded_run(), _CHEST, _PROBE)
    assert outcome.peak_force_n == pytest.approx(100.0)  # K x at 4 mm, not the pad's impulse
    assert outcome.contact_force_n == pytest.approx(300.0)
    assert outcome.probe_contact_force_n == pytest.approx(500.0)
    assert outcome.force_limit_n == 140.0  # a clamped chest: the quasi-static limit
    assert outcome.within_limit
    assert outcome.time_to_compliance_ms == pytest.approx(50.0)
    assert outcome.energy_before_compliant_j == pytest.approx(0.3 * 1050 / (_TICKS - 1), abs=1e-4)
    assert outcome.fci_reflex  # at 1.5 s, before the probe


def test_without_a_probe_the_whole_run_counts() -> None:
    outcome = collision_outcome(_guarded_run(), _CHEST, None)
    assert outcome.peak_force_n == pytest.approx(250.0)
    assert outcome.contact_force_n == pytest.approx(500.0)
    assert outcome.probe_contact_force_n is None
    assert not outcome.within_limit


def test_a_blind_row_reports_both_forces_over_the_run() -> None:
    row = collision_row(_guarded_run(), _CHEST, {})
    assert (row.peak_force_n, row.contact_force_n) == (pytest.approx(250.0), 500.0)


def test_a_run_without_a_body_part_felt_nothing() -> None:
    bare = dataclasses.replace(_guarded_run(), body=BodyTrace.empty(), onset_ns=None)
    outcome = collision_outcome(bare, _CHEST, _PROBE)
    assert (outcome.peak_force_n, outcome.contact_force_n) == (0.0, 0.0)
    assert outcome.energy_before_compliant_j is None
