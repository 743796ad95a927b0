"""Did a recorded peg-in-hole run do its task? Figures from the sim's truth and the robot's flags.

Whether franka_ros's default thresholds would have called the planned contact a collision is
judged offline from the same estimates (a run sets its own thresholds for the robot).

Completion: the peg is held at the end, the spring is compressed 10 +/- 1 mm, and the robot
never went into a reflex. Slip is the drift of the peg in the TCP frame from shortly after the
grasp closed to the end. The built-in detector's flags are reported as the robot raised them.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from typing import Any, Final

import numpy as np

from tankguard.protocol.codec import decode, typename_of
from tankguard.protocol.messages import GripperState, RobotMode, RobotState, SimWorldTruth
from tankguard.protocol.robot import DEFAULT_UPPER_FORCE_THRESHOLDS, DEFAULT_UPPER_TORQUE_THRESHOLDS
from tankguard.recording import read_messages

__all__ = ["COMPRESSION_TARGET_MM", "COMPRESSION_TOLERANCE_MM", "TaskReport", "task_report"]

COMPRESSION_TARGET_MM: Final = 10.0
COMPRESSION_TOLERANCE_MM: Final = 1.0
_GRASP_SETTLE_NS: Final = 200_000_000  # the fingers' force builds up after the grasp reports
_FINAL_WINDOW_NS: Final = 100_000_000

_STATE = typename_of(RobotState)
_WORLD = typename_of(SimWorldTruth)
_GRIPPER = typename_of(GripperState)


@dataclass(frozen=True)
class TaskReport:
    """What `tankguard run --json` prints; lengths [mm], times [s]."""

    task_completed: bool
    spring_compression_mm: float
    peg_slip_mm: float
    peg_grasped_at_end: bool
    duration_s: float
    reflex: bool
    builtin_joint_contact_ticks: int
    builtin_cartesian_contact_ticks: int
    builtin_collision: bool
    builtin_errors: list[str]
    max_abs_tau_ext_nm: list[float]
    max_abs_f_ext: list[float]
    franka_ros_defaults_would_collide: bool

    def as_dict(self) -> dict[str, Any]:
        """A plain dict for JSON."""
        return asdict(self)


def task_report(path: str | os.PathLike[str]) -> TaskReport:
    """Read a recording of a peg-in-hole run and judge it."""
    first_time: int | None = None
    last_time = 0
    reflex = False
    joint_contact = cartesian_contact = 0
    collision = False
    errors: set[str] = set()
    tau_ext_max = np.zeros(7)
    f_ext_max = np.zeros(6)
    compressions: list[tuple[int, float]] = []
    peg_in_tcp: list[tuple[int, np.ndarray]] = []
    grasped_since: int | None = None
    grasped_at_end = False
    for message in read_messages(path):
        if message.typename == _STATE:
            state = decode(message.payload, RobotState)
            first_time = state.time if first_time is None else first_time
            last_time = state.time
            reflex |= state.robot_mode == RobotMode.REFLEX
            joint_contact += bool(state.joint_contact.any())
            cartesian_contact += bool(state.cartesian_contact.any())
            collision |= bool(state.joint_collision.any() or state.cartesian_collision.any())
            errors.update(state.current_errors.active())
            np.maximum(tau_ext_max, np.abs(state.tau_ext_hat_filtered), out=tau_ext_max)
            np.maximum(f_ext_max, np.abs(state.o_f_ext_hat_k), out=f_ext_max)
        elif message.typename == _WORLD:
            truth = decode(message.payload, SimWorldTruth)
            compressions.append((truth.time, truth.spring_compression))
            peg_in_tcp.append((truth.time, np.array(truth.peg_in_tcp)))
        elif message.typename == _GRIPPER:
            gripper = decode(message.payload, GripperState)
            if gripper.is_grasped and grasped_since is None:
                grasped_since = gripper.time
            elif not gripper.is_grasped:
                grasped_since = None
            grasped_at_end = gripper.is_grasped
    end = last_time
    final = [c for t, c in compressions if t >= end - _FINAL_WINDOW_NS]
    compression_mm = float(np.mean(final)) * 1e3 if final else 0.0
    slip_mm = 0.0
    if grasped_since is not None:
        held = [p for t, p in peg_in_tcp if t >= grasped_since + _GRASP_SETTLE_NS]
        if held:
            slip_mm = float(max(np.linalg.norm(p - held[0]) for p in held)) * 1e3
    completed = (
        grasped_at_end
        and not reflex
        and abs(compression_mm - COMPRESSION_TARGET_MM) <= COMPRESSION_TOLERANCE_MM
    )
    return TaskReport(
        task_completed=completed,
        spring_compression_mm=round(compression_mm, 3),
        peg_slip_mm=round(slip_mm, 3),
        peg_grasped_at_end=grasped_at_end,
        duration_s=(end - (first_time or 0)) / 1e9,
        reflex=reflex,
        builtin_joint_contact_ticks=joint_contact,
        builtin_cartesian_contact_ticks=cartesian_contact,
        builtin_collision=collision,
        builtin_errors=sorted(errors),
        max_abs_tau_ext_nm=[round(float(x), 3) for x in tau_ext_max],
        max_abs_f_ext=[round(float(x), 3) for x in f_ext_max],
        # The same estimate against franka_ros's thresholds: would they have stopped the run?
        franka_ros_defaults_would_collide=bool(
            (tau_ext_max > DEFAULT_UPPER_TORQUE_THRESHOLDS).any()
            or (f_ext_max > DEFAULT_UPPER_FORCE_THRESHOLDS).any()
        ),
    )
