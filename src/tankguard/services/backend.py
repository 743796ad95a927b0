"""The robot-server's plant seam: the emulated robot today, a real robot's bridge later."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from tankguard.protocol.messages import CollisionBehavior, RobotState, SimGroundTruth, TorqueCommand

__all__ = ["GroundTruthSource", "Refusal", "RobotBackend"]


@dataclass(frozen=True, slots=True)
class Refusal:
    """A command the robot refused; it has stopped safely. error: the error's class name."""

    error: str
    detail: str


class RobotBackend(Protocol):
    """What the robot-server drives, one tick at a time, with FCI's semantics.

    step applies the command answering the current state (None: none arrived in time, a lost
    packet) and advances one period, always. A command it refuses (non-finite, mis-sized) is
    returned as a Refusal beside the new state: the robot has stopped safely. Invalid
    collision thresholds raise ValueError naming what was valid.
    """

    @property
    def state(self) -> RobotState:
        """The current tick."""
        ...

    def step(self, command: TorqueCommand | None) -> tuple[RobotState, Refusal | None]:
        """Apply a command (or none) and advance one tick."""
        ...

    def set_collision_behavior(self, behavior: CollisionBehavior) -> None:
        """Set the contact and collision thresholds."""
        ...

    def automatic_error_recovery(self) -> None:
        """Clear a reflex and its errors; resume torque control."""
        ...


@runtime_checkable
class GroundTruthSource(Protocol):
    """A backend that knows the truth about contact (a simulator; never a real robot)."""

    def ground_truth(self) -> SimGroundTruth:
        """The true contact of the current tick."""
        ...
