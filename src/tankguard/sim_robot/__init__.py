"""The emulated Franka robot: a MuJoCo Panda behind FCI torque-control semantics (no zenoh).

``SimRobot(SimConfig())`` is the robot; ``step(TorqueCommand | None)`` is one 1 kHz tick.
``robot.gripper`` is its Franka Hand (SimGripper); ``SimConfig(world=PegInHole())`` adds the
peg-in-hole world, whose truth ``robot.world_truth()`` reads (evaluation only).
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
    GripperCommandError,
    NonFiniteCommandError,
    NoWorldError,
    SimConfigError,
    SimRobotError,
    StaleCommandError,
    UnknownBodyError,
)
from tankguard.sim_robot.friction import GazFriction
from tankguard.sim_robot.gripper import (
    GRIPPER_MAX_SPEED,
    GripperAction,
    GripperResult,
    SimGripper,
)
from tankguard.sim_robot.ground_truth import ContactTruth
from tankguard.sim_robot.human import HumanContact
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
from tankguard.sim_robot.world import WorldIds, add_peg_in_hole
from tankguard.sim_robot.world_truth import WorldProbe, WorldTruth

__all__ = [
    "DEFAULT_PROFILE",
    "GRIPPER_MAX_SPEED",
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
    "GripperAction",
    "GripperCommandError",
    "GripperResult",
    "HumanContact",
    "MismatchProfile",
    "MomentumObserver",
    "NoWorldError",
    "NonFiniteCommandError",
    "PandaModel",
    "RobotModel",
    "SimConfig",
    "SimConfigError",
    "SimGripper",
    "SimRobot",
    "SimRobotError",
    "StaleCommandError",
    "StepResult",
    "Table",
    "TorqueProcessor",
    "UnknownBodyError",
    "WorldIds",
    "WorldProbe",
    "WorldTruth",
    "add_peg_in_hole",
    "build_panda",
    "command_finger_width",
    "finger_width",
    "panda_spec",
]
