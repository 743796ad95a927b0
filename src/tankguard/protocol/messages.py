"""Typed mirrors of the tankguard_msgs .msg definitions.

The codec registers these classes with the rosbags typestore, so CDR decodes straight into them
and encodes from them; a test keeps their fields in the order and types of the .msg files.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from enum import IntEnum
from typing import ClassVar, Final

import numpy as np
import numpy.typing as npt

from tankguard.protocol.robot import GRIPPER_DEFAULT_EPSILON, NUM_JOINTS, Vector

__all__ = [
    "ERROR_NAMES",
    "Bundle",
    "CollisionBehavior",
    "CommandError",
    "Errors",
    "GripperGrasp",
    "GripperMove",
    "GripperState",
    "LeaseReply",
    "LeaseRequest",
    "RobotMode",
    "RobotState",
    "SafetyEvent",
    "SafetyEventKind",
    "ServiceReply",
    "SimGroundTruth",
    "SimHumanTruth",
    "SimWorldTruth",
    "TankState",
    "TorqueCommand",
]


class RobotMode(IntEnum):
    """libfranka's franka::RobotMode, with franka_msgs' numbering."""

    OTHER = 0
    IDLE = 1
    MOVE = 2
    GUIDING = 3
    REFLEX = 4
    USER_STOPPED = 5
    AUTOMATIC_ERROR_RECOVERY = 6


def _zeros(n: int) -> Vector:
    return np.zeros(n, dtype=np.float64)


def _identity() -> Vector:
    return np.eye(4, dtype=np.float64).reshape(16, order="F")


@dataclass(slots=True)
class Errors:
    """The 41 flags of franka::Errors; all False is a robot without errors."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/Errors"

    joint_position_limits_violation: bool = False
    cartesian_position_limits_violation: bool = False
    self_collision_avoidance_violation: bool = False
    joint_velocity_violation: bool = False
    cartesian_velocity_violation: bool = False
    force_control_safety_violation: bool = False
    joint_reflex: bool = False
    cartesian_reflex: bool = False
    max_goal_pose_deviation_violation: bool = False
    max_path_pose_deviation_violation: bool = False
    cartesian_velocity_profile_safety_violation: bool = False
    joint_position_motion_generator_start_pose_invalid: bool = False
    joint_motion_generator_position_limits_violation: bool = False
    joint_motion_generator_velocity_limits_violation: bool = False
    joint_motion_generator_velocity_discontinuity: bool = False
    joint_motion_generator_acceleration_discontinuity: bool = False
    cartesian_position_motion_generator_start_pose_invalid: bool = False
    cartesian_motion_generator_elbow_limit_violation: bool = False
    cartesian_motion_generator_velocity_limits_violation: bool = False
    cartesian_motion_generator_velocity_discontinuity: bool = False
    cartesian_motion_generator_acceleration_discontinuity: bool = False
    cartesian_motion_generator_elbow_sign_inconsistent: bool = False
    cartesian_motion_generator_start_elbow_invalid: bool = False
    cartesian_motion_generator_joint_position_limits_violation: bool = False
    cartesian_motion_generator_joint_velocity_limits_violation: bool = False
    cartesian_motion_generator_joint_velocity_discontinuity: bool = False
    cartesian_motion_generator_joint_acceleration_discontinuity: bool = False
    cartesian_position_motion_generator_invalid_frame: bool = False
    force_controller_desired_force_tolerance_violation: bool = False
    controller_torque_discontinuity: bool = False
    start_elbow_sign_inconsistent: bool = False
    communication_constraints_violation: bool = False
    power_limit_violation: bool = False
    joint_p2p_insufficient_torque_for_planning: bool = False
    tau_j_range_violation: bool = False
    instability_detected: bool = False
    joint_move_in_wrong_direction: bool = False
    cartesian_spline_motion_generator_violation: bool = False
    joint_via_motion_generator_planning_joint_limit_violation: bool = False
    base_acceleration_initialization_timeout: bool = False
    base_acceleration_invalid_reading: bool = False

    def any(self) -> bool:
        """True if any flag is set."""
        return any(dataclasses.astuple(self))

    def active(self) -> tuple[str, ...]:
        """The names of the flags that are set."""
        return tuple(name for name in ERROR_NAMES if getattr(self, name))


ERROR_NAMES: Final = tuple(f.name for f in dataclasses.fields(Errors))


@dataclass(slots=True)
class RobotState:
    """One tick of the robot; see RobotState.msg for units and meanings."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/RobotState"

    seq: int = 0
    time: int = 0
    o_t_ee: Vector = field(default_factory=_identity)
    o_t_ee_d: Vector = field(default_factory=_identity)
    f_t_ee: Vector = field(default_factory=_identity)
    ee_t_k: Vector = field(default_factory=_identity)
    m_ee: float = 0.0
    m_load: float = 0.0
    m_total: float = 0.0
    q: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    q_d: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    dq: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    dq_d: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    ddq_d: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    theta: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    dtheta: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    tau_j: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    tau_j_d: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    dtau_j: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    tau_ext_hat_filtered: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    o_f_ext_hat_k: Vector = field(default_factory=lambda: _zeros(6))
    k_f_ext_hat_k: Vector = field(default_factory=lambda: _zeros(6))
    joint_contact: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    joint_collision: Vector = field(default_factory=lambda: _zeros(NUM_JOINTS))
    cartesian_contact: Vector = field(default_factory=lambda: _zeros(6))
    cartesian_collision: Vector = field(default_factory=lambda: _zeros(6))
    current_errors: Errors = field(default_factory=Errors)
    last_motion_errors: Errors = field(default_factory=Errors)
    control_command_success_rate: float = 0.0
    robot_mode: int = RobotMode.IDLE

    @property
    def mode(self) -> RobotMode:
        """robot_mode as the enum."""
        return RobotMode(self.robot_mode)

    def t_world_ee(self) -> Vector:
        """o_t_ee as a 4x4 matrix (it travels column-major)."""
        return self.o_t_ee.reshape(4, 4, order="F")


@dataclass(slots=True)
class TorqueCommand:
    """A torque command answering the RobotState with sequence number seq."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/TorqueCommand"

    seq: int
    tau_d: Vector


@dataclass(slots=True)
class CollisionBehavior:
    """set_collision_behavior's four threshold arrays [N m] and [N, N m]."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/CollisionBehavior"

    lower_torque_thresholds: Vector
    upper_torque_thresholds: Vector
    lower_force_thresholds: Vector
    upper_force_thresholds: Vector


@dataclass(slots=True)
class ServiceReply:
    """The answer of a robot-server query."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/ServiceReply"

    success: bool
    error: str = ""


@dataclass(slots=True)
class LeaseRequest:
    """A claim of the robot: the holder's name, the last chunk of its lease liveliness token."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/LeaseRequest"

    holder: str


@dataclass(slots=True)
class LeaseReply:
    """The answer to a claim: the lease (hex) to attach to every command and query."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/LeaseReply"

    success: bool
    error: str = ""
    lease: str = ""


@dataclass(slots=True)
class SimGroundTruth:
    """The simulator's contact truth for one tick (evaluation only)."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/SimGroundTruth"

    seq: int
    time: int
    tau_ext: Vector
    f_ext_tcp: Vector
    n_contacts: int


@dataclass(slots=True)
class SimHumanTruth:
    """The simulator's truth about a human body part for one tick (evaluation only)."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/SimHumanTruth"

    seq: int
    time: int
    present: bool
    position: Vector
    radius: float
    in_contact: bool
    onset_time: int
    contact_force: Vector
    compression: float
    energy_transferred: float


@dataclass(slots=True)
class CommandError:
    """The robot refused a command: the robot has stopped safely; error names the reason."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/CommandError"

    seq: int
    time: int
    error: str
    detail: str


@dataclass(slots=True)
class GripperState:
    """The hand's state, as franka::GripperState."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/GripperState"

    time: int
    width: float
    max_width: float
    is_grasped: bool


@dataclass(slots=True)
class GripperMove:
    """A move request: width [m] at speed [m/s]."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/GripperMove"

    width: float
    speed: float


@dataclass(slots=True)
class GripperGrasp:
    """A grasp request, as franka::Gripper::grasp; see GripperGrasp.msg."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/GripperGrasp"

    width: float
    speed: float
    force: float
    epsilon_inner: float = GRIPPER_DEFAULT_EPSILON
    epsilon_outer: float = GRIPPER_DEFAULT_EPSILON


@dataclass(slots=True)
class SimWorldTruth:
    """The simulator's truth about the task's world for one tick (evaluation only)."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/SimWorldTruth"

    seq: int
    time: int
    spring_compression: float
    peg_position: Vector
    peg_quat_wxyz: Vector
    peg_in_tcp: Vector


@dataclass(slots=True)
class TankState:
    """The safety layer's energy tanks for one tick; see TankState.msg (mode: its MODE_*)."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/TankState"

    seq: int
    time: int
    task_time: int
    mode: int
    coupled: bool
    energy: Vector
    lower: Vector
    upper: Vector
    injected_power: Vector
    drawn_power: Vector
    kinetic_energy: float


class SafetyEventKind(IntEnum):
    """SafetyEvent.msg's KIND_* constants."""

    STARTED = 0
    COLLISION_DETECTED = 1
    DRAIN_STARTED = 2
    COMPLIANT = 3


@dataclass(slots=True)
class SafetyEvent:
    """A transition of the safety layer; see SafetyEvent.msg (joints: a bool array)."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/SafetyEvent"

    seq: int
    time: int
    task_time: int
    kind: int
    mode: int
    joints: npt.NDArray[np.bool_]
    energy: Vector
    kinetic_energy: float
    plan_hash: str
    task_hash: str


@dataclass(slots=True)
class Bundle:
    """Messages of one key sent together; see Bundle.msg and protocol.bundles."""

    __msgtype__: ClassVar[str] = "tankguard_msgs/msg/Bundle"

    type_name: str
    log_times: npt.NDArray[np.int64]
    sizes: npt.NDArray[np.uint32]
    payloads: npt.NDArray[np.uint8]
