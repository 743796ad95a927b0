"""A guarded run that pressed harder than its blind run is found, and the moment of its peak says
what did it: the drain, the compliant arm pressed, or a new contact after the contact broke."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tankguard.analysis.battery.body_trace import BodyTrace
from tankguard.analysis.battery.detector_study import RunSignals
from tankguard.analysis.battery.harder_runs import harder_run
from tankguard.analysis.battery.index import BodyPart
from tankguard.analysis.battery.probe import ProbeRamp

_TICKS = 3000  # 1 ms each
_CHEST = BodyPart(name="chest", region="chest", constrained=False, phase="approach")  # 25 N/mm
_ONSET, _DETECTED, _COMPLIANT = 1_000_000_000, 1_010_000_000, 1_100_000_000


def _run(pressed: dict[tuple[int, int], float]) -> RunSignals:
    """A chest touched at 1 s, detected at 1.01 s, compliant at 1.1 s; pressed: the spring's
    compression [m] over tick ranges (the pad touched there, nowhere else)."""
    time_ns = np.arange(_TICKS, dtype=np.int64) * 1_000_000
    contact, compression = np.zeros(_TICKS), np.zeros(_TICKS)
    for (start, end), depth in pressed.items():
        compression[start:end], contact[start:end] = depth, 25_000.0 * depth
    return RunSignals(
        path="synthetic",
        time_ns=time_ns,
        signals={},
        tcp_position=np.zeros((_TICKS, 3)),
        fci_collision=np.zeros(_TICKS, dtype=bool),
        onset_ns=_ONSET,
        body=BodyTrace(time_ns, contact, compression, np.zeros(_TICKS)),
        compliant_ns=_COMPLIANT,
        detected_ns=_DETECTED,
    )


_BLIND = _run({(1000, 1040): 0.002})  # 50 N


def test_a_peak_while_draining_is_the_drains() -> None:
    row = harder_run(_BLIND, _run({(1000, 1020): 0.002, (1020, 1060): 0.003}), _CHEST, None)
    assert row is not None
    assert (row.blind_force_n, row.guarded_force_n) == (pytest.approx(50.0), pytest.approx(75.0))
    assert (row.peak_ms, row.detected_ms, row.compliant_ms) == (20.0, 10.0, 100.0)
    assert row.when == "draining"


def test_a_peak_before_the_detection_is_not_the_reactions() -> None:
    row = harder_run(_BLIND, _run({(1000, 1005): 0.003}), _CHEST, None)
    assert row is not None
    assert row.when == "before detection"


def test_a_contact_held_into_compliance_is_the_same_contact() -> None:
    row = harder_run(_BLIND, _run({(1000, 1150): 0.002, (1150, 1200): 0.003}), _CHEST, None)
    assert row is not None
    assert row.when == "compliant, same contact"


def test_a_contact_broken_and_met_again_is_a_new_contact() -> None:
    # Broken for 100 ms (over NEW_CONTACT_GAP_NS), then a harder second touch.
    row = harder_run(_BLIND, _run({(1000, 1040): 0.002, (1140, 1160): 0.004}), _CHEST, None)
    assert row is not None
    assert row.when == "compliant, new contact"
    assert row.peak_ms == 140.0


def test_the_same_impact_within_the_tolerance_or_after_the_probe_is_not_harder() -> None:
    assert harder_run(_BLIND, _run({(1000, 1040): 0.00204}), _CHEST, None) is None  # +1 N
    probe = ProbeRamp(start_s=2.0, direction=(1.0, 0.0, 0.0))
    after_probe = _run({(1000, 1040): 0.002, (2100, 2200): 0.010})
    assert harder_run(_BLIND, after_probe, _CHEST, probe) is None
    assert harder_run(_BLIND, after_probe, _CHEST, None) is not None


def test_a_run_without_contact_is_not_judged() -> None:
    untouched = dataclasses.replace(_run({}), onset_ns=None)
    assert harder_run(_BLIND, untouched, _CHEST, None) is None


def test_the_longest_untouched_stretch_counts_control_periods() -> None:
    body = _run({(1000, 1040): 0.002, (1140, 1160): 0.004}).body
    assert body.untouched_ns(1_000_000_000, 1_160_000_000) == 100_000_000
    assert body.untouched_ns(1_000_000_000, 1_040_000_000) == 0
