"""The emulated robot behind the robot-server's backend seam, with its hand and its world."""

from __future__ import annotations

import numpy as np

from tankguard.backends.seam import Refusal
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
from tankguard.sim_robot.config import SimConfig
from tankguard.sim_robot.gripper import GripperResult, SimGripper
from tankguard.sim_robot.robot import SimRobot

__all__ = ["SimBackend", "SimHand"]


class SimHand:
    """SimGripper as the gripper server's GripperBackend: each result is reported once."""

    def __init__(self, gripper: SimGripper) -> None:
        self._gripper = gripper
        self._reported: GripperResult | None = None

    def start_homing(self) -> None:
        """Open fully, find the maximum width."""
        self._gripper.start_homing()

    def start_move(self, request: GripperMove) -> None:
        """Move to a width at a speed (GripperCommandError, a ValueError, on a bad one)."""
        self._gripper.start_move(request.width, request.speed)

    def start_grasp(self, request: GripperGrasp) -> None:
        """Close until an object is held with the request's force."""
        self._gripper.start_grasp(
            request.width,
            request.speed,
            request.force,
            request.epsilon_inner,
            request.epsilon_outer,
        )

    def stop(self) -> None:
        """Halt the fingers."""
        self._gripper.start_stop()

    def poll(self) -> tuple[bool, str] | None:
        """The last action's result, the first time it is seen."""
        result = self._gripper.poll()
        if result is None or result is self._reported:
            return None
        self._reported = result
        return result.success, result.error

    def state(self, time_ns: int) -> GripperState:
        """The hand's state now."""
        return self._gripper.state(time_ns)


class SimBackend:
    """SimRobot as a RobotBackend and a GroundTruthSource; its hand, world and human when it has
    them."""

    def __init__(self, config: SimConfig) -> None:
        self.robot = SimRobot(config)
        self._hand = SimHand(self.robot.gripper)
        self.has_world = config.world is not None

    @property
    def hand(self) -> SimHand:
        """The Franka Hand in the same physics."""
        return self._hand

    @property
    def state(self) -> RobotState:
        """The current tick."""
        return self.robot.state

    def step(self, command: TorqueCommand | None) -> tuple[RobotState, Refusal | None]:
        """One tick; a refused command comes back as a Refusal (the robot has stopped)."""
        result = self.robot.step_checked(command)
        if result.error is None:
            return result.state, None
        return result.state, Refusal(type(result.error).__name__, result.error.detail)

    def set_collision_behavior(self, behavior: CollisionBehavior) -> None:
        """Thresholds for contact and collision (ValueError on invalid ones)."""
        self.robot.set_collision_behavior(behavior)

    def automatic_error_recovery(self) -> None:
        """Clear a reflex or a safe stop; resume torque control."""
        self.robot.automatic_error_recovery()

    def begin_motion(self) -> None:
        """A new lease holder's motion (a reflex stays until recovery)."""
        self.robot.begin_motion()

    def end_motion(self, *, lost: bool) -> None:
        """The lease ended: a reflex if its holder vanished, else a safe stop."""
        self.robot.end_motion(lost=lost)

    def ground_truth(self) -> SimGroundTruth:
        """The true contact of the current tick."""
        return self.robot.ground_truth()

    def world_truth(self) -> SimWorldTruth | None:
        """The true state of the task's world, if the scene has one."""
        if not self.has_world:
            return None
        truth = self.robot.world_truth()
        return SimWorldTruth(
            seq=truth.seq,
            time=truth.time,
            spring_compression=truth.spring_compression,
            peg_position=np.asarray(truth.peg_position),
            peg_quat_wxyz=np.asarray(truth.peg_quaternion),
            peg_in_tcp=np.asarray(truth.peg_in_tcp),
        )

    def human_truth(self) -> SimHumanTruth | None:
        """The human body part's truth of the current tick, if the scene has one (None before
        the first tick too: it is measured by the step)."""
        return self.robot.human_truth()
