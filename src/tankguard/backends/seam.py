"""The robot-server's plant seam: the emulated robot, or a real robot through its bridge."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

from tankguard.protocol.messages import (
    CollisionBehavior,
    GripperGrasp,
    GripperMove,
    GripperState,
    RobotState,
    SimGroundTruth,
    SimHumanTruth,
    SimWorldTruth,
    TorqueCommand,
)

__all__ = ["GripperBackend", "GroundTruthSource", "Refusal", "RobotBackend", "RobotClock"]


@dataclass(frozen=True, slots=True)
class Refusal:
    """A command the robot refused; it has stopped safely. error: the error's class name."""

    error: str
    detail: str


class GripperBackend(Protocol):
    """A hand that runs one action at a time; start_* raise ValueError on a bad request."""

    def start_homing(self) -> None:
        """Open fully and find the maximum width."""
        ...

    def start_move(self, request: GripperMove) -> None:
        """Move to a width at a speed."""
        ...

    def start_grasp(self, request: GripperGrasp) -> None:
        """Close until an object is held with the request's force."""
        ...

    def stop(self) -> None:
        """Stop the running action."""
        ...

    def poll(self) -> tuple[bool, str] | None:
        """None while an action runs; then (success, why not) once, when it has ended."""
        ...

    def state(self, time_ns: int) -> GripperState:
        """The hand's state now."""
        ...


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

    @property
    def hand(self) -> GripperBackend | None:
        """The robot's hand, served by the gripper server; None for a robot without one."""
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

    def begin_motion(self) -> None:
        """A new lease holder: torque control starts afresh unless a reflex awaits recovery."""
        ...

    def end_motion(self, *, lost: bool) -> None:
        """The lease ended: stop the motion, with communication_constraints_violation if its
        holder vanished (lost), as a safe stop if it released the robot."""
        ...


@runtime_checkable
class GroundTruthSource(Protocol):
    """A backend that knows the truth about contact (a simulator; never a real robot)."""

    def ground_truth(self) -> SimGroundTruth:
        """The true contact of the current tick."""
        ...

    def world_truth(self) -> SimWorldTruth | None:
        """The true state of the task's world, None when the scene has none."""
        ...

    def human_truth(self) -> SimHumanTruth | None:
        """The truth about the human body part, None when the scene has none."""
        ...


@runtime_checkable
class RobotClock(Protocol):
    """A backend whose step blocks until the robot's next tick: the robot keeps the time.

    The robot-server then waits for each command only until command_deadline_ns after the
    state was published; a later one is lost (the robot holds the last torque).
    """

    @property
    def command_deadline_ns(self) -> int:
        """How long after a state its command may arrive [ns]."""
        ...

    def finish(self) -> None:
        """End the motion cleanly (the robot stops commanded torque control and holds)."""
        ...
