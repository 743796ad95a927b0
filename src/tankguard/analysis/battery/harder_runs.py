"""The guarded runs that pressed the body harder than their blind run, and when (`tankguard
misses`).

The reaction should never make a collision worse, so each such run is a defect to explain. The
guarded run is the blind run until the tanks detect, so the peak's moment says what did it:

- "before detection": the two runs are one to here; a difference is the solver's, not the
  reaction's (it cannot act before it knows);
- "draining": the drain's damper (tau = -B_drain dq) held the arm against a part pushing it,
  pressing harder than the blind arm's soft impedance;
- "compliant, same contact": the compliant arm was pressed, never let go of, to the peak;
- "compliant, new contact": the contact broke for over NEW_CONTACT_GAP_NS, and the arm met the
  part again: a free part that keeps its speed, an arm drifting on its gravity compensation.

A run counts as harder when its peak exceeds the blind run's by more than HARDER_BY_N and
HARDER_BY_FRACTION of it: below that, the same impact to within the solver's repeatability.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

from tankguard.analysis.battery.comparison import BatteryRuns, probe_start_ns
from tankguard.analysis.battery.detector_study import RunSignals
from tankguard.analysis.battery.index import BodyPart
from tankguard.analysis.battery.probe import ProbeRamp
from tankguard.protocol.json_record import JsonRecord

__all__ = [
    "HARDER_BY_FRACTION",
    "HARDER_BY_N",
    "NEW_CONTACT_GAP_NS",
    "HarderRun",
    "harder_run",
    "harder_runs",
]

HARDER_BY_N: Final = 1.0
HARDER_BY_FRACTION: Final = 0.05
NEW_CONTACT_GAP_NS: Final = 50_000_000


@dataclass(frozen=True)
class HarderRun(JsonRecord):
    """One guarded run that pressed harder than its blind run: the peaks (K x) [N], the moments
    after the onset [ms] (None: never), and when the peak came (module doc)."""

    name: str
    region: str
    phase: str | None
    constrained: bool
    blind_force_n: float
    guarded_force_n: float
    peak_ms: float
    detected_ms: float | None
    compliant_ms: float | None
    when: str


def _ms_after(onset_ns: int, at_ns: int) -> float:
    return round((at_ns - onset_ns) * 1e-6, 1)


def harder_run(
    blind: RunSignals, guarded: RunSignals, part: BodyPart, probe: ProbeRamp | None
) -> HarderRun | None:
    """The guarded run's row if it pressed harder than its blind run (before its probe), else
    None."""
    onset = guarded.onset_ns
    if onset is None:
        return None
    before = blind.body.peaks(part.stiffness).body_force_n
    probe_at = probe_start_ns(guarded, probe)
    peak = guarded.body.peaks(part.stiffness, end_ns=probe_at)
    margin = max(HARDER_BY_N, HARDER_BY_FRACTION * before)
    if peak.body_force_n <= before + margin or peak.body_force_ns is None:
        return None
    at, detected, compliant = peak.body_force_ns, guarded.detected_ns, guarded.compliant_ns
    if detected is None or at < detected:
        when = "before detection"
    elif compliant is None or at < compliant:
        when = "draining"
    elif guarded.body.untouched_ns(onset, at) > NEW_CONTACT_GAP_NS:
        when = "compliant, new contact"
    else:
        when = "compliant, same contact"
    return HarderRun(
        name=part.name,
        region=part.region,
        phase=part.phase,
        constrained=part.constrained,
        blind_force_n=before,
        guarded_force_n=peak.body_force_n,
        peak_ms=_ms_after(onset, at),
        detected_ms=None if detected is None else _ms_after(onset, detected),
        compliant_ms=None if compliant is None else _ms_after(onset, compliant),
        when=when,
    )


def harder_runs(runs: BatteryRuns) -> tuple[HarderRun, ...]:
    """A battery's guarded runs that pressed harder than their blind runs, in battery order."""
    blind = {part.name: run for run, part in runs.blind}
    rows = (
        harder_run(blind[part.name], run, part, probe)
        for run, part, probe in runs.guarded
        if part.name in blind
    )
    return tuple(row for row in rows if row is not None)
