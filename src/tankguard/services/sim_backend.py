"""The emulated robot behind the robot-server's backend seam."""

from __future__ import annotations

from tankguard.protocol.messages import CollisionBehavior, RobotState, SimGroundTruth, TorqueCommand
from tankguard.services.backend import Refusal
from tankguard.sim_robot import SimConfig, SimRobot

__all__ = ["SimBackend"]


class SimBackend:
    """SimRobot as a RobotBackend and a GroundTruthSource."""

    def __init__(self, config: SimConfig) -> None:
        self.robot = SimRobot(config)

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

    def ground_truth(self) -> SimGroundTruth:
        """The true contact of the current tick."""
        return self.robot.ground_truth()
