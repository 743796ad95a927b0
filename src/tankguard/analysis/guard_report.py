"""What the safety layer did in a recorded run: its tanks, margins and transitions.

Read from the run's TankState (every tick) and SafetyEvent (every transition) messages. A
margin is how far a tank stayed inside its bounds: min over the run of energy - lower and of
upper - energy, per joint [J]; negative where a tank left them. Times are task times [s].
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from tankguard.control.reaction import GuardMode
from tankguard.protocol.codec import decode, typename_of
from tankguard.protocol.messages import SafetyEvent, SafetyEventKind, TankState
from tankguard.protocol.robot import NUM_JOINTS, Vector
from tankguard.recording import read_messages

__all__ = ["GuardReport", "GuardTrace", "guard_report", "read_guard_trace"]

_TANKS = typename_of(TankState)
_EVENTS = typename_of(SafetyEvent)


@dataclass(frozen=True, eq=False)
class GuardTrace:
    """A run's tanks tick by tick (task time [ns], energies, bounds, drawn power) and events."""

    task_time_ns: npt.NDArray[np.int64]
    energy: Vector
    lower: Vector
    upper: Vector
    drawn_power: Vector
    kinetic_energy: Vector
    mode: Vector
    events: list[SafetyEvent] = field(default_factory=list)


def read_guard_trace(path: str | os.PathLike[str]) -> GuardTrace:
    """The TankState and SafetyEvent messages of a recording (empty arrays if it has none)."""
    rows: list[TankState] = []
    events: list[SafetyEvent] = []
    for message in read_messages(path):
        if message.typename == _TANKS:
            rows.append(decode(message.payload, TankState))
        elif message.typename == _EVENTS:
            events.append(decode(message.payload, SafetyEvent))
    rows.sort(key=lambda row: row.seq)

    def stack(name: str) -> Vector:
        if not rows:
            return np.zeros((0, NUM_JOINTS))
        return np.array([getattr(row, name) for row in rows], dtype=np.float64)

    return GuardTrace(
        task_time_ns=np.array([row.task_time for row in rows], dtype=np.int64),
        energy=stack("energy"),
        lower=stack("lower"),
        upper=stack("upper"),
        drawn_power=stack("drawn_power"),
        kinetic_energy=np.array([row.kinetic_energy for row in rows]),
        mode=np.array([row.mode for row in rows], dtype=np.int64),
        events=sorted(events, key=lambda event: event.seq),
    )


@dataclass(frozen=True)
class GuardReport:
    """What `tankguard run --controller guarded --json` adds to the task's figures.

    interventions: drains started; detections: collisions detected (in monitor-only mode too);
    first_detection_s, detected_joints: the first detection's task time and joints (1-based);
    compliant_s: when the arm turned compliant; min_margin_lower_j, min_margin_upper_j: the
    tanks' smallest distance to each bound per joint [J], over the ticks the tanks were coupled
    (None without bounds: a monitor-only run without a budget).
    """

    guard_mode: str
    interventions: int
    detections: int
    first_detection_s: float | None
    detected_joints: list[int]
    compliant_s: float | None
    min_margin_lower_j: list[float | None]
    min_margin_upper_j: list[float | None]
    final_energy_j: list[float]

    def as_dict(self) -> dict[str, Any]:
        """A plain dict for JSON."""
        return asdict(self)


def _rounded(values: Vector) -> list[float | None]:
    return [round(float(x), 4) if np.isfinite(x) else None for x in values]


def _first(events: list[SafetyEvent], kind: SafetyEventKind) -> SafetyEvent | None:
    return next((event for event in events if event.kind == kind), None)


def guard_report(path: str | os.PathLike[str]) -> GuardReport:
    """Read a guarded (or monitor-only) run's recording and sum up its safety layer."""
    trace = read_guard_trace(path)
    started = _first(trace.events, SafetyEventKind.STARTED)
    detected = _first(trace.events, SafetyEventKind.COLLISION_DETECTED)
    compliant = _first(trace.events, SafetyEventKind.COMPLIANT)
    coupled = np.isin(trace.mode, [GuardMode.MONITORING, GuardMode.COUPLED])
    if coupled.any():
        lower = np.min(trace.energy[coupled] - trace.lower[coupled], axis=0)
        upper = np.min(trace.upper[coupled] - trace.energy[coupled], axis=0)
    else:
        lower = upper = np.full(NUM_JOINTS, np.nan)
    return GuardReport(
        guard_mode=GuardMode(started.mode).name.lower() if started is not None else "none",
        interventions=sum(e.kind == SafetyEventKind.DRAIN_STARTED for e in trace.events),
        detections=sum(e.kind == SafetyEventKind.COLLISION_DETECTED for e in trace.events),
        first_detection_s=None if detected is None else detected.task_time * 1e-9,
        detected_joints=[]
        if detected is None
        else [int(j) + 1 for j in np.flatnonzero(detected.joints)],
        compliant_s=None if compliant is None else compliant.task_time * 1e-9,
        min_margin_lower_j=_rounded(lower),
        min_margin_upper_j=_rounded(upper),
        final_energy_j=[round(float(x), 4) for x in trace.energy[-1]] if len(trace.energy) else [],
    )
