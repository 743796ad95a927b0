"""The detectors over recorded runs: their signals, first alarms, tuning and threshold sweeps.

A run's signals are computed once from its MCAP by the very detectors that run live
(control.detection), fed the recorded RobotState and TankState of each tick in seq order; an
alarm at thresholds T is the first tick where any signal exceeds T, so tuning and sweeping need
no re-run. Sim truth (SimHumanTruth) is read only to judge: the contact onset, the force on the
body part, the energy transferred.

Detector names: "tank" (the controller's tanks against their bounds), "tank_deviation" (the
tanks' distance from the middle of their bounds in half-widths: bounds of other widths),
"builtin" (the FCI's estimate; franka_ros's thresholds or tuned ones), "observer" (the momentum
observer). Derived from those, not recorded: "still_observer", the observer's change since the
arm settled still (analysis.battery.still_arm), 0 while it moves.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Final

import numpy as np
import numpy.typing as npt

from tankguard.analysis.battery.body_trace import BodyTrace
from tankguard.analysis.battery.still_arm import settled_change
from tankguard.analysis.errors import AnalysisError
from tankguard.control.detection import (
    ExternalTorqueSignal,
    ObserverSignal,
    SignalSource,
    TankDeviation,
    TankSignal,
)
from tankguard.control.robot_model import RobotModel
from tankguard.protocol.codec import decode, typename_of
from tankguard.protocol.messages import (
    RobotState,
    SafetyEvent,
    SafetyEventKind,
    SimHumanTruth,
    TankState,
)
from tankguard.protocol.robot import Vector
from tankguard.recording import read_messages

__all__ = [
    "DERIVED_SOURCES",
    "DETECTOR_NAMES",
    "IncompleteRunError",
    "RunSignals",
    "alarm_episodes",
    "episodes",
    "first_alarm",
    "first_tick",
    "over_threshold",
    "read_signals",
    "signal_of",
    "signal_sources",
]

DETECTOR_NAMES: Final = ("tank", "tank_deviation", "builtin", "observer")

_STATE: Final = typename_of(RobotState)
_TANKS: Final = typename_of(TankState)
_HUMAN: Final = typename_of(SimHumanTruth)
_EVENTS: Final = typename_of(SafetyEvent)


class IncompleteRunError(AnalysisError, ValueError):
    """A recording lacks what the detector study needs (it names what is missing)."""


def signal_sources(model: RobotModel) -> dict[str, SignalSource]:
    """Fresh sources, one per detector (the observer keeps state: one set per run)."""
    return {
        "tank": TankSignal(),
        "tank_deviation": TankDeviation(),
        "builtin": ExternalTorqueSignal(),
        "observer": ObserverSignal(model),
    }


@dataclass(frozen=True, eq=False)
class RunSignals:
    """One run: its ticks' times [ns], each detector's signals (ticks x channels), the TCP's
    measured position (ticks x 3) [m], the body part's truth (empty without one), the robot's
    own collision flags and the safety layer's compliance time."""

    path: str
    time_ns: npt.NDArray[np.int64]
    signals: dict[str, Vector]
    tcp_position: Vector
    fci_collision: npt.NDArray[np.bool_]
    onset_ns: int | None
    body: BodyTrace
    compliant_ns: int | None
    detected_ns: int | None

    @property
    def duration_s(self) -> float:
        """[s] the recording's span, first tick to last: the operation its alarms fall in."""
        return float(self.time_ns[-1] - self.time_ns[0]) * 1e-9 if self.time_ns.size else 0.0


def read_signals(path: str | os.PathLike[str], model: RobotModel) -> RunSignals:
    """The signals of one recorded run; IncompleteRunError if it has no states or no tanks."""
    states: dict[int, RobotState] = {}
    tanks: dict[int, TankState] = {}
    humans: dict[int, SimHumanTruth] = {}
    compliant = detected = None
    for message in read_messages(path):
        if message.typename == _STATE:
            state = decode(message.payload, RobotState)
            states[state.seq] = state
        elif message.typename == _TANKS:
            tank = decode(message.payload, TankState)
            tanks[tank.seq] = tank
        elif message.typename == _HUMAN:
            human = decode(message.payload, SimHumanTruth)
            humans[human.seq] = human
        elif message.typename == _EVENTS:
            event = decode(message.payload, SafetyEvent)
            if event.kind == SafetyEventKind.COMPLIANT and compliant is None:
                compliant = event.time
            if event.kind == SafetyEventKind.COLLISION_DETECTED and detected is None:
                detected = event.time
    if not states:
        raise IncompleteRunError(f"{os.fspath(path)}: no {_STATE} messages: not a robot's run")
    if not tanks:
        raise IncompleteRunError(
            f"{os.fspath(path)}: no {_TANKS} messages: the tank detector needs a guarded run"
        )
    sources = signal_sources(model)
    seqs = sorted(states)
    rows: dict[str, list[Vector]] = {name: [] for name in sources}
    for seq in seqs:
        for name, source in sources.items():
            rows[name].append(np.array(source.signals(states[seq], tanks.get(seq)), copy=True))
    onsets = [h.onset_time for h in humans.values() if h.onset_time >= 0]
    human_seqs = sorted(humans)
    return RunSignals(
        path=os.fspath(path),
        time_ns=np.array([states[s].time for s in seqs], dtype=np.int64),
        signals={name: np.array(values) for name, values in rows.items()},
        # o_t_ee travels column-major: the translation is elements 12..14.
        tcp_position=np.array([states[s].o_t_ee[12:15] for s in seqs]),
        fci_collision=np.array(
            [
                bool(states[s].joint_collision.any() or states[s].cartesian_collision.any())
                for s in seqs
            ]
        ),
        onset_ns=min(onsets) if onsets else None,
        body=BodyTrace(
            time_ns=np.array([humans[s].time for s in human_seqs], dtype=np.int64),
            contact_force=np.array([np.linalg.norm(humans[s].contact_force) for s in human_seqs]),
            compression=np.array([humans[s].compression for s in human_seqs]),
            energy=np.array([humans[s].energy_transferred for s in human_seqs]),
        ),
        compliant_ns=compliant,
        detected_ns=detected,
    )


def _still_observer(run: RunSignals) -> Vector:
    return settled_change(run.time_ns, run.tcp_position, run.signals["observer"])


DERIVED_SOURCES: Final[Mapping[str, Callable[[RunSignals], Vector]]] = {
    "still_observer": _still_observer,
}
"""The sources computed from a run's recorded ones, by name."""


def signal_of(run: RunSignals, name: str) -> Vector:
    """The run's signals (ticks x channels) of a recorded or a derived source."""
    derived = DERIVED_SOURCES.get(name)
    return run.signals[name] if derived is None else derived(run)


def over_threshold(run: RunSignals, name: str, thresholds: Vector) -> npt.NDArray[np.bool_]:
    """Per tick, whether a signal of source name exceeds its threshold (thresholds: one per
    channel, or a scalar)."""
    return np.asarray((signal_of(run, name) > thresholds).any(axis=1), dtype=np.bool_)


def first_tick(run: RunSignals, over: npt.NDArray[np.bool_], after_ns: int = 0) -> int | None:
    """[ns] the first tick at or after after_ns where over (per tick) holds, None if none."""
    hits = np.flatnonzero(over & (run.time_ns >= after_ns))
    return int(run.time_ns[hits[0]]) if hits.size else None


def episodes(over: npt.NDArray[np.bool_]) -> int:
    """How many alarms a per-tick alarm raises: its episodes, each a stretch of ticks over a
    threshold (an operator would acknowledge each one), as the survey literature counts false
    alarms; a stretch that never falls back below is one alarm however long it lasts."""
    return int(over[:1].sum() + (over[1:] & ~over[:-1]).sum())


def first_alarm(run: RunSignals, name: str, thresholds: Vector, after_ns: int = 0) -> int | None:
    """[ns] the first tick at or after after_ns where a signal of source name exceeds its
    threshold, None if none."""
    return first_tick(run, over_threshold(run, name, thresholds), after_ns)


def alarm_episodes(run: RunSignals, name: str, thresholds: Vector) -> int:
    """How many alarms source name at thresholds raises in the run (episodes)."""
    return episodes(over_threshold(run, name, thresholds))
