"""Why the tanks miss a collision or see it late, read from its blind run (`tankguard misses`);
the same for another of the comparison's detectors (`--detector`), the tanks' reading beside.

For every collision run with contact, over the detection window after the onset (the window a
detection counts in, detector_table.DETECTION_WINDOW_NS, to the run's end at most):

- energy_mj: the energy transferred to the body part (the work on its spring and damper);
- tcp_speed_mm_s: the TCP's measured speed over the still_arm.STILL_WINDOW_NS before the onset;
- tank_excess_mj: how far the nearest tank came past its bounds (negative: how far inside it
  stayed), the tanks' own reading of the collision;
- contact_ms: how long the pad was touched; peak_force_n: the body's peak force (K x).

A miss or a late detection (latency over LATE_MS) gets its causes: "still arm" (the TCP slower
than STILL_MM_S: the contact does almost no work on the arm, tau dq ~ 0) and "below the floor"
(under TANK_FLOOR_J reached the body: less than the tanks' bounds are ever narrowed to). Both
together make it invisible to any energy detector; one alone, or none (the bound was wide where
the energy passed), is a miss an energy detector could see with narrower bounds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.analysis.battery.comparison import BatteryRuns
from tankguard.analysis.battery.detector_study import RunSignals
from tankguard.analysis.battery.detector_table import (
    DETECTION_WINDOW_NS,
    TANK_FLOOR_J,
    TANK_ROW,
    CollisionResult,
    collision_result,
    detector_rows,
    tune,
)
from tankguard.analysis.battery.index import BodyPart
from tankguard.analysis.battery.still_arm import STILL_MM_S, tcp_speeds_mm_s
from tankguard.analysis.errors import AnalysisError
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.robot import CONTROL_PERIOD_NS

__all__ = [
    "LATE_MS",
    "MissAnalysis",
    "MissCause",
    "UnknownDetectorError",
    "miss_analysis",
    "miss_cause",
]

LATE_MS: Final = 50.0
_INVISIBLE: Final = frozenset({"still arm", "below the floor"})


def _late_or_missed(latency_ms: float | None) -> bool:
    return latency_ms is None or latency_ms > LATE_MS


@dataclass(frozen=True)
class MissCause(JsonRecord):
    """One collision the tanks missed (latency None) or saw late, and what it was (module doc)."""

    name: str
    region: str
    phase: str | None
    constrained: bool
    latency_ms: float | None
    early_alarm: bool
    energy_mj: float
    tcp_speed_mm_s: float
    tank_excess_mj: float
    contact_ms: float
    peak_force_n: float
    causes: tuple[str, ...]

    @property
    def flagged(self) -> bool:
        """Missed (an early alarm included) or late."""
        return _late_or_missed(self.latency_ms)

    @property
    def invisible(self) -> bool:
        """Whether no energy detector could see it: a still arm and a transient touch."""
        return set(self.causes) >= _INVISIBLE


@dataclass(frozen=True)
class MissAnalysis(JsonRecord):
    """A battery's collisions with contact: a detector's (the tanks' by default) detections in
    time, late and missed, the flagged ones no energy detector can see, and every collision's
    row."""

    battery: str
    detector: str
    collisions: int
    in_time: int
    late: int
    missed: int
    invisible: int
    rows: tuple[MissCause, ...]

    @property
    def flagged(self) -> tuple[MissCause, ...]:
        """The rows missed or late."""
        return tuple(r for r in self.rows if r.flagged)


def _speed_mm_s(run: RunSignals, at_ns: int) -> float:
    """[mm/s] the TCP's mean speed over the STILL_WINDOW_NS before at_ns (its tick's)."""
    at = min(int(np.searchsorted(run.time_ns, at_ns)), run.time_ns.size - 1)
    return float(tcp_speeds_mm_s(run.time_ns, run.tcp_position)[at])


def miss_cause(run: RunSignals, part: BodyPart, result: CollisionResult) -> MissCause:
    """The collision's figures over its detection window and, if the tanks' result missed it
    or was late, its causes; run must have touched (onset_ns set)."""
    if run.onset_ns is None:
        raise ValueError(f"{run.path}: no contact, nothing to explain")
    onset, end = run.onset_ns, run.onset_ns + DETECTION_WINDOW_NS
    body = run.body
    window = (body.time_ns >= onset) & (body.time_ns < end)
    energy = body.energy_until(end) - body.energy_until(onset - 1)
    ticks = (run.time_ns >= onset) & (run.time_ns < end)
    excess = float(run.signals["tank"][ticks].max()) if ticks.any() else -np.inf
    speed = _speed_mm_s(run, onset)
    causes: list[str] = []
    if _late_or_missed(result.latency_ms):
        if speed < STILL_MM_S:
            causes.append("still arm")
        if energy < TANK_FLOOR_J:
            causes.append("below the floor")
    return MissCause(
        name=part.name,
        region=part.region,
        phase=part.phase,
        constrained=part.constrained,
        latency_ms=result.latency_ms,
        early_alarm=result.early,
        energy_mj=round(1e3 * energy, 3),
        tcp_speed_mm_s=round(speed, 1),
        tank_excess_mj=round(1e3 * excess, 3),
        contact_ms=round(
            float((body.contact_force[window] > 0.0).sum()) * CONTROL_PERIOD_NS * 1e-6, 1
        ),
        peak_force_n=body.peaks(part.stiffness, onset, end).body_force_n,
        causes=tuple(causes),
    )


class UnknownDetectorError(AnalysisError, ValueError):
    """A detector the comparison has no row of (it names the rows)."""


def miss_analysis(runs: BatteryRuns, detector: str = TANK_ROW.name) -> MissAnalysis:
    """The analysis of a battery's blind collision runs for one of the comparison's detector
    rows (default: the tanks at their calibrated bounds); UnknownDetectorError without it."""
    by_name = {row.name: row for row in detector_rows(tune(runs.training))}
    if detector not in by_name:
        raise UnknownDetectorError(
            f"no detector {detector!r}; the comparison's: {', '.join(by_name)}"
        )
    row = by_name[detector]
    rows = tuple(
        miss_cause(run, part, collision_result(run, row))
        for run, part in runs.blind
        if run.onset_ns is not None
    )
    flagged = [r for r in rows if r.flagged]
    missed = sum(r.latency_ms is None for r in flagged)
    return MissAnalysis(
        battery=runs.name,
        detector=detector,
        collisions=len(rows),
        in_time=len(rows) - len(flagged),
        late=len(flagged) - missed,
        missed=missed,
        invisible=sum(r.invisible for r in flagged),
        rows=rows,
    )
