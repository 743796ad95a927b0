"""Did a recorded peg-in-hole run do its task? Figures from the sim's truth and the robot's flags.

Whether franka_ros's default thresholds would have called the planned contact a collision is
judged offline from the same estimates (a run sets its own thresholds for the robot).

Completion: the peg is held at the end, the spring is compressed 10 +/- 1 mm, and the robot
never went into a reflex. Slip is the drift of the peg in the TCP frame from shortly after the
grasp closed to the end. The built-in detector's flags are reported as the robot raised them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.analysis.run_data import Records, RunData, read_run
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.messages import ERROR_NAMES, RobotMode
from tankguard.protocol.robot import DEFAULT_UPPER_FORCE_THRESHOLDS, DEFAULT_UPPER_TORQUE_THRESHOLDS

__all__ = [
    "COMPRESSION_TARGET_MM",
    "COMPRESSION_TOLERANCE_MM",
    "TaskVerdict",
    "judge_task",
    "task_verdict",
]

COMPRESSION_TARGET_MM: Final = 10.0
COMPRESSION_TOLERANCE_MM: Final = 1.0
_GRASP_SETTLE_NS: Final = 200_000_000  # the fingers' force builds up after the grasp reports
_FINAL_WINDOW_NS: Final = 100_000_000


@dataclass(frozen=True)
class TaskVerdict(JsonRecord):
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
    builtin_errors: tuple[str, ...]
    max_abs_tau_ext_nm: tuple[float, ...]
    max_abs_f_ext: tuple[float, ...]
    franka_ros_defaults_would_collide: bool


def task_verdict(path: str | os.PathLike[str]) -> TaskVerdict:
    """Read a recording of a peg-in-hole run and judge it."""
    return judge_task(read_run(path))


def _grasped_since(gripper: Records) -> tuple[int | None, bool]:
    """When the hand last started holding (None if it does not hold at the end), and whether
    it holds at the end."""
    grasped = gripper["is_grasped"].astype(bool)
    if not len(grasped) or not grasped[-1]:
        return None, False
    released = np.flatnonzero(~grasped)
    first_held = released[-1] + 1 if len(released) else 0
    return int(gripper["time"][first_held]), True


def judge_task(run: RunData) -> TaskVerdict:
    """Judge a read run (see the module's docstring)."""
    states = run.states
    first_time, end = int(states["time"][0]), int(states["time"][-1])
    reflex = bool(np.any(states["robot_mode"] == RobotMode.REFLEX))
    collision = bool(
        np.any(states["joint_collision"] != 0) or np.any(states["cartesian_collision"] != 0)
    )
    errors = {name for name in ERROR_NAMES if np.any(states[f"current_errors.{name}"])}
    tau_ext_max = np.abs(states["tau_ext_hat_filtered"]).max(axis=0)
    f_ext_max = np.abs(states["o_f_ext_hat_k"]).max(axis=0)
    world_time = run.world["time"]
    final = run.world["spring_compression"][world_time >= end - _FINAL_WINDOW_NS]
    compression_mm = float(np.mean(final)) * 1e3 if len(final) else 0.0
    grasped_since, grasped_at_end = _grasped_since(run.gripper)
    slip_mm = 0.0
    if grasped_since is not None:
        held = run.world["peg_in_tcp"][world_time >= grasped_since + _GRASP_SETTLE_NS]
        if len(held):
            slip_mm = float(np.linalg.norm(held - held[0], axis=1).max()) * 1e3
    completed = (
        grasped_at_end
        and not reflex
        and abs(compression_mm - COMPRESSION_TARGET_MM) <= COMPRESSION_TOLERANCE_MM
    )
    return TaskVerdict(
        task_completed=completed,
        spring_compression_mm=round(compression_mm, 3),
        peg_slip_mm=round(slip_mm, 3),
        peg_grasped_at_end=grasped_at_end,
        duration_s=(end - first_time) / 1e9,
        reflex=reflex,
        builtin_joint_contact_ticks=int(np.count_nonzero(states["joint_contact"].any(axis=1))),
        builtin_cartesian_contact_ticks=int(
            np.count_nonzero(states["cartesian_contact"].any(axis=1))
        ),
        builtin_collision=collision,
        builtin_errors=tuple(sorted(errors)),
        max_abs_tau_ext_nm=tuple(round(float(x), 3) for x in tau_ext_max),
        max_abs_f_ext=tuple(round(float(x), 3) for x in f_ext_max),
        # The same estimate against franka_ros's thresholds: would they have stopped the run?
        franka_ros_defaults_would_collide=bool(
            (tau_ext_max > DEFAULT_UPPER_TORQUE_THRESHOLDS).any()
            or (f_ext_max > DEFAULT_UPPER_FORCE_THRESHOLDS).any()
        ),
    )
