"""The controller's maths: control laws, robot model, tanks and detectors (no zenoh).

The public API, by concept (each its own module):

- robot_model: RobotModel (pinocchio, fingers fixed; FK, zero Jacobian, g, M, IK, payload).
- spatial_spring: SpatialSpring, the geometric spring of the thesis's eqs. (2)-(6).
- task: the task file (Task, Pose, Phase, GripperAction, ControllerParameters, ...), load_task,
  default_task.
- timeline: PhaseTimeline, which phase runs when and the gripper actions they end with.
- virtual_frame: the minimum-jerk virtual frame along the task's poses.
- cartesian_impedance: BaselineController, the fixed-stiffness Cartesian impedance baseline.
- joint_impedance: eq. (26) and the HoldPose law; law: the ControlLaw protocol.
"""

from tankguard.control.cartesian_impedance import (
    BaselineController,
    relative_pose,
    spring_joint_torque,
)
from tankguard.control.errors import ControlError, TaskFileError, UnreachablePoseError
from tankguard.control.joint_impedance import HoldPose, joint_impedance
from tankguard.control.law import ControlLaw
from tankguard.control.payload import peg_com_in_tcp
from tankguard.control.robot_model import (
    GRAVITY,
    IK_ORIENTATION_TOLERANCE,
    IK_POSITION_TOLERANCE,
    RobotModel,
)
from tankguard.control.spatial_spring import SpatialSpring, co_stiffness
from tankguard.control.task import (
    DEFAULT_TASK_FILE,
    BaselineParameters,
    ControllerParameters,
    GripperAction,
    GripperActionKind,
    Phase,
    Pose,
    Task,
    default_task,
    load_task,
    parse_task,
    phase_joint_positions,
    task_from_mapping,
)
from tankguard.control.timeline import PhaseTimeline
from tankguard.control.virtual_frame import (
    VirtualFrameSample,
    VirtualFrameTrajectory,
    minimum_jerk,
)

__all__ = [
    "DEFAULT_TASK_FILE",
    "GRAVITY",
    "IK_ORIENTATION_TOLERANCE",
    "IK_POSITION_TOLERANCE",
    "BaselineController",
    "BaselineParameters",
    "ControlError",
    "ControlLaw",
    "ControllerParameters",
    "GripperAction",
    "GripperActionKind",
    "HoldPose",
    "Phase",
    "PhaseTimeline",
    "Pose",
    "RobotModel",
    "SpatialSpring",
    "Task",
    "TaskFileError",
    "UnreachablePoseError",
    "VirtualFrameSample",
    "VirtualFrameTrajectory",
    "co_stiffness",
    "default_task",
    "joint_impedance",
    "load_task",
    "minimum_jerk",
    "parse_task",
    "peg_com_in_tcp",
    "phase_joint_positions",
    "relative_pose",
    "spring_joint_torque",
    "task_from_mapping",
]
