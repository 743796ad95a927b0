"""The records of a battery's comparison (analysis.battery.comparison): each collision's row and
guarded outcome, and the whole result, as `tankguard compare --json` prints them and the figures
draw them. Their own module: the comparison makes them, the figures read them."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from tankguard.analysis.battery.detector_table import DetectorSummary
from tankguard.analysis.battery.index import FailedRun, RefusedScenario
from tankguard.protocol.json_record import INLINE, JsonRecord

__all__ = ["BatteryReport", "CollisionRow", "Comparison", "GuardedOutcome", "TankHalfWidth"]


@dataclass(frozen=True)
class CollisionRow(JsonRecord):
    """A blind collision run: its body part, each detector's latency [ms] (None: missed) and
    whether it alarmed before the contact, the body's peak force (its spring's K x) against the
    part's limit and the contact's on the pad [N] (analysis.battery.body_trace)."""

    name: str
    region: str
    phase: str | None
    constrained: bool
    latency_ms: Mapping[str, float | None]
    early_alarm: Mapping[str, bool]
    peak_force_n: float
    contact_force_n: float
    force_limit_n: float


@dataclass(frozen=True)
class GuardedOutcome(JsonRecord):
    """The physical outcome of a guarded collision run (sim truth, evaluation only): contact
    onset [s]; before the probe, the body's peak force (K x) against the limit and the contact's
    on the pad [N]; the energy into the part before the arm turned compliant [J], how long that
    took [ms]; the probe's push that moved the arm, its largest, and the contact force on the pad
    from the probe's start on [N] (None without a probe); whether the tanks detected live,
    whether the robot's reflex tripped before the probe."""

    onset_s: float | None
    peak_force_n: float
    contact_force_n: float
    force_limit_n: float
    within_limit: bool
    energy_before_compliant_j: float | None
    time_to_compliance_ms: float | None
    force_to_move_n: float | None
    probe_max_n: float | None
    probe_contact_force_n: float | None
    tank_detected_live: bool
    fci_reflex: bool
    name: str


@dataclass(frozen=True)
class TankHalfWidth(JsonRecord):
    """[J] per joint, the narrowest and the widest the tanks' bounds are off E_TF over the
    plan."""

    min: tuple[float, ...]
    max: tuple[float, ...]


@dataclass(frozen=True)
class Comparison(JsonRecord):
    """A battery directory's comparison: its run counts, the scenarios refused, the tanks'
    bounds, the detector table by row name, each blind collision's row, each guarded outcome,
    and the runs that failed (not in the table)."""

    battery: str
    nominal_training: int
    nominal_judged: int
    collisions: int
    collisions_without_contact: int
    refused_scenarios: tuple[RefusedScenario, ...]
    tank_half_width_j: TankHalfWidth
    detectors: Mapping[str, DetectorSummary]
    collision_runs: tuple[CollisionRow, ...]
    guarded_outcomes: tuple[GuardedOutcome, ...]
    failed_runs: tuple[FailedRun, ...] = ()


@dataclass(frozen=True)
class BatteryReport(JsonRecord):
    """The comparison and the page of its figures: as JSON, the comparison's keys and "page"."""

    comparison: Comparison = field(metadata=INLINE)
    page: Path
