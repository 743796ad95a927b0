"""The emulated Franka robot: a MuJoCo Panda behind FCI torque-control semantics (no zenoh).

``SimRobot(SimConfig())`` is the robot; ``step(TorqueCommand | None)`` is one 1 kHz tick.
"""

from tankguard.sim_robot.collision import CollisionDetector, CollisionThresholds
from tankguard.sim_robot.config import (
    DEFAULT_PROFILE,
    IDEAL_PROFILE,
    MISMATCH_PROFILES,
    MismatchProfile,
    SimConfig,
)
from tankguard.sim_robot.errors import (
    CollisionBehaviorError,
    CommandRefusedError,
    CommandSizeError,
    FingerWidthError,
    NonFiniteCommandError,
    SimConfigError,
    SimRobotError,
    StaleCommandError,
    UnknownBodyError,
)
from tankguard.sim_robot.friction import GazFriction
from tankguard.sim_robot.ground_truth import ContactTruth
from tankguard.sim_robot.model import (
    PandaModel,
    Table,
    build_panda,
    command_finger_width,
    finger_width,
    panda_spec,
)
from tankguard.sim_robot.observer import MomentumObserver
from tankguard.sim_robot.robot import SimRobot, StepResult
from tankguard.sim_robot.robot_model import RobotModel
from tankguard.sim_robot.torque_processing import TorqueProcessor

__all__ = [
    "DEFAULT_PROFILE",
    "IDEAL_PROFILE",
    "MISMATCH_PROFILES",
    "CollisionBehaviorError",
    "CollisionDetector",
    "CollisionThresholds",
    "CommandRefusedError",
    "CommandSizeError",
    "ContactTruth",
    "FingerWidthError",
    "GazFriction",
    "MismatchProfile",
    "MomentumObserver",
    "NonFiniteCommandError",
    "PandaModel",
    "RobotModel",
    "SimConfig",
    "SimConfigError",
    "SimRobot",
    "SimRobotError",
    "StaleCommandError",
    "StepResult",
    "Table",
    "TorqueProcessor",
    "UnknownBodyError",
    "build_panda",
    "command_finger_width",
    "finger_width",
    "panda_spec",
]
