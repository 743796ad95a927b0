"""`tankguard profile`: what a mismatch profile makes of the robot's own estimate.

At rest: the arm held still by a joint PD in five poses, the estimate's wrench (O_F_ext_hat_K)
averaged over half a second, the figure reported for real arms (franka_ros issue 404: about
(1.4, -0.37, 1.72) N and 0.45 N m at rest, pose dependent). Along the task: the nominal task under
the offline-optimised controller, its estimate against the sim's contact truth
(analysis.estimate_error).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from tankguard.analysis.estimate_error import EstimateError, estimate_error
from tankguard.control.joint_impedance import HoldPose
from tankguard.control.plan import Plan
from tankguard.control.task_based import TaskBasedController
from tankguard.control.task_schema import Task
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.messages import TorqueCommand
from tankguard.protocol.robot import Q_START
from tankguard.sim_robot.config import MismatchProfile, SimConfig
from tankguard.sim_robot.robot import SimRobot
from tankguard.workflows.batch import run_in_process

__all__ = ["REST_POSES", "RestWrench", "rest_wrench", "task_estimate_error"]

REST_POSES: Final[dict[str, tuple[float, ...]]] = {
    "ready": tuple(float(q) for q in Q_START),
    "reach_left": (0.5, -0.3, 0.0, -2.0, 0.0, 1.8, 0.8),
    "low_right": (-0.5, 0.3, 0.3, -1.8, -0.3, 2.2, 0.5),
    "forward": (0.0, 0.5, 0.0, -1.5, 0.0, 2.0, 0.785),
    "folded_side": (1.0, -0.6, -0.5, -2.4, 0.5, 1.5, 0.0),
}
"""Five poses over the workspace, inside the joint ranges, away from singularities [rad]."""
_SETTLE_TICKS: Final = 1000
_AVERAGE_TICKS: Final = 500


@dataclass(frozen=True)
class RestWrench(JsonRecord):
    """The estimate at rest in one pose: force [N] and torque [N m] (O_F_ext_hat_K), joints'
    tau_ext_hat_filtered [N m]."""

    pose: str
    force: tuple[float, float, float]
    torque: tuple[float, float, float]
    force_norm: float
    torque_norm: float
    tau_ext: tuple[float, ...]


def rest_wrench(profile: MismatchProfile, pose: str, seed: int = 0) -> RestWrench:
    """The estimate's mean over half a second, the arm held in REST_POSES[pose] (no scene) by
    franka_ros's joint impedance (HoldPose)."""
    robot = SimRobot(SimConfig(seed=seed, mismatch=profile, q_init=REST_POSES[pose], table=None))
    hold_pose = HoldPose()
    state = robot.state
    wrench = np.zeros(6)
    tau = np.zeros(7)
    for tick in range(_SETTLE_TICKS + _AVERAGE_TICKS):
        state = robot.step(TorqueCommand(seq=state.seq, tau_d=hold_pose.tick(state)))
        if tick >= _SETTLE_TICKS:
            wrench += state.o_f_ext_hat_k
            tau += state.tau_ext_hat_filtered
    wrench /= _AVERAGE_TICKS
    tau /= _AVERAGE_TICKS
    force, torque = wrench[:3], wrench[3:]
    return RestWrench(
        pose=pose,
        force=(round(force[0], 3), round(force[1], 3), round(force[2], 3)),
        torque=(round(torque[0], 3), round(torque[1], 3), round(torque[2], 3)),
        force_norm=round(float(np.linalg.norm(force)), 3),
        torque_norm=round(float(np.linalg.norm(torque)), 3),
        tau_ext=tuple(round(float(t), 3) for t in tau),
    )


def task_estimate_error(
    profile: MismatchProfile, task: Task, plan: Plan, output: Path, seed: int = 0
) -> EstimateError:
    """The nominal task under the plan's controller, recorded with the contact truth to output;
    the estimate's error along it."""
    config = dataclasses.replace(SimConfig(world=task.environment), seed=seed, mismatch=profile)
    run_in_process(TaskBasedController(plan, task), config, output, truth=True)
    return estimate_error(output)
