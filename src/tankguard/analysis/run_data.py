"""A recorded run as arrays, read once: what every offline figure of a run is computed from.

The robot's states (RobotState records: fields as in RobotState.msg, nested Errors flags by
dotted path, e.g. ``current_errors.joint_reflex``), the commands, the tanks and safety events of
a guarded or monitor-only run, the sim's world and human truth and the hand's state, each in
log-time order. A run without RobotStates has nothing to analyse: MissingDataError names what
the file holds instead.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from tankguard.protocol.codec import decode, typename_of
from tankguard.protocol.messages import (
    GripperState,
    RobotMode,
    RobotState,
    SafetyEvent,
    SimHumanTruth,
    SimWorldTruth,
    TankState,
    TorqueCommand,
)
from tankguard.recording import MissingDataError
from tankguard.recording.columns import read_tables

__all__ = ["Records", "RunData", "read_run", "row_at"]

Records = npt.NDArray[np.void]
# One field of Records (times, seqs) or a run's times [s].
Column = npt.NDArray[np.float64] | npt.NDArray[np.int64] | npt.NDArray[np.uint64]
Rows = npt.NDArray[np.intp]


def row_at(column: Column, values: Column | float) -> Rows:
    """For each value, the first row of the sorted column at or after it, the last row for a
    value past the end: how a run's streams (states, tanks, truth, the hand) are aligned."""
    rows: Rows = np.clip(np.searchsorted(column, values), 0, len(column) - 1)
    return rows


_TYPES = (
    RobotState,
    TorqueCommand,
    TankState,
    SafetyEvent,
    SimWorldTruth,
    SimHumanTruth,
    GripperState,
)


@dataclass(frozen=True, eq=False)
class RunData:
    """One run's messages by type; records of a type the run lacks are empty.

    tanks are in tick (seq) order, events in the order they happened.
    """

    path: Path
    states: Records
    commands: Records
    tanks: Records
    events: list[SafetyEvent]
    world: Records
    human: Records
    gripper: Records

    @property
    def has_guard(self) -> bool:
        """Did a guarded or monitor-only law run (its TankStates were recorded)?"""
        return len(self.tanks) > 0

    def task_time_s(self) -> npt.NDArray[np.float64]:
        """Each state's task time [s]: from the first state of the motion (the first in MOVE;
        the first state if none), as the controller starts its law's clock (a state from
        before the motion has a negative time)."""
        times = self.states["time"].astype(np.int64)
        moving = np.flatnonzero(self.states["robot_mode"] == RobotMode.MOVE)
        start = times[moving[0]] if len(moving) else times[0]
        elapsed: npt.NDArray[np.float64] = (times - start) * 1e-9
        return elapsed


def read_run(path: str | os.PathLike[str]) -> RunData:
    """Read the run at path once (see recording.columns); MissingDataError without states."""
    recording = read_tables(path, _TYPES)
    tables = recording.tables
    if not len(tables[RobotState]):
        raise MissingDataError(
            f"no {typename_of(RobotState)} in {path}: it holds {recording.holds() or 'no messages'}"
        )

    def records(cls: type) -> Records:
        table = tables[cls].records
        assert table is not None  # these types have fixed layouts
        return table

    tanks = records(TankState)
    events = [decode(payload, SafetyEvent) for payload in tables[SafetyEvent].payloads]
    states = records(RobotState)
    # The world's truth of the run's own ticks: a sim may tell of ticks before the run's first
    # state or after its last (fci-server --connect publishes while its client is still there).
    world = records(SimWorldTruth)
    world_time = world["time"]
    world = world[(world_time >= states["time"].min()) & (world_time <= states["time"].max())]
    return RunData(
        path=Path(path),
        states=states,
        commands=records(TorqueCommand),
        tanks=tanks[np.argsort(tanks["seq"], kind="stable")],
        events=sorted(events, key=lambda event: event.seq),
        world=world,
        human=records(SimHumanTruth),
        gripper=records(GripperState),
    )
