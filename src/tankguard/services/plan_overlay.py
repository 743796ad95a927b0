"""What the live view adds from the plan the controller plays: q*, the command split into its
parts, and the plan's frames in the 3D scene.

The guarded law commands tau_c = tau_TB(t) + tau_TF (control.task_based) while its tanks
monitor, and the reaction (control.reaction) once they drain or are compliant. No service
publishes the parts, and none needs to on the 1 kHz path: each is a function of the plan at
the task's time and of the robot's state. The task's time comes from the TankStates (task_time
against the robot's time: a constant offset while a run lasts), so the view may join a run
late. At each state it shows, the overlay gives:
- q*, dq* (the plan's) and the tracking error q* - q;
- tau_TB (the plan's torque, without gravity), tau_TF = K_TF (q* - q) + B_TF (dq* - dq) with
  the task's gains, both zero while the tanks react, and the reaction (the robot's tau_J_d
  then); their sum is the command the robot applied;
- the plan's TCP (forward kinematics at q*) and the virtual frame the plan's spring pulls
  towards (control.virtual_frame over the task's phases, from the plan's start pose).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final, NamedTuple, TypedDict

import numpy as np

from tankguard.control.joint_impedance import joint_impedance
from tankguard.control.plan import Plan
from tankguard.control.reaction import GuardMode
from tankguard.control.task_based import task_free_gains
from tankguard.control.task_schema import Task
from tankguard.control.timeline import PhaseTimeline
from tankguard.control.virtual_frame import VirtualFrameTrajectory
from tankguard.protocol.messages import RobotState, TankState
from tankguard.protocol.robot import NUM_JOINTS, Vector

__all__ = ["OVERLAY_SCHEMA", "OverlayFrames", "PlanOverlay", "PlanOverlaySample", "TcpPose"]

TcpPose = Callable[[Vector], Vector]  # the TCP's 4x4 pose at joint positions q [m]
_REACTING: Final = frozenset({GuardMode.DRAINING, GuardMode.COMPLIANT})
_ZERO: Final = np.zeros(NUM_JOINTS)
_JOINT_FIELDS: Final = (
    "q_star",
    "dq_star",
    "q_error",
    "tau_task_based",
    "tau_task_free",
    "tau_reaction",
)


def _joint_array(description: str) -> dict[str, object]:
    return {
        "type": "array",
        "items": {"type": "number"},
        "minItems": NUM_JOINTS,
        "maxItems": NUM_JOINTS,
        "description": description,
    }


# The JSON schema of the overlay's channel, as Foxglove's JSON channels take it.
OVERLAY_SCHEMA: Final[dict[str, object]] = {
    "type": "object",
    "properties": {
        "seq": {"type": "integer", "description": "the state's tick"},
        "task_time": {"type": "number", "description": "the task's time [s]"},
        "tanks_mode": {"type": "integer", "description": "TankState's MODE_*"},
        "q_star": _joint_array("the plan's q* [rad]"),
        "dq_star": _joint_array("the plan's dq* [rad/s]"),
        "q_error": _joint_array("q* - q [rad]"),
        "tau_task_based": _joint_array("tau_TB, the plan's torque without gravity [N m]"),
        "tau_task_free": _joint_array("tau_TF, the task-free joint impedance [N m]"),
        "tau_reaction": _joint_array("the tanks' reaction, while draining or compliant [N m]"),
    },
    "required": ["seq", "task_time", "tanks_mode", *_JOINT_FIELDS],
}


class PlanOverlaySample(TypedDict):
    """One shown state's overlay (the channel's JSON; OVERLAY_SCHEMA)."""

    seq: int
    task_time: float
    tanks_mode: int
    q_star: list[float]
    dq_star: list[float]
    q_error: list[float]
    tau_task_based: list[float]
    tau_task_free: list[float]
    tau_reaction: list[float]


class OverlayFrames(NamedTuple):
    """Where the plan has its TCP and its virtual frame, 4x4 in the base frame [m]."""

    tcp_plan: Vector
    virtual: Vector


class PlanOverlay:
    """The plan's side of the shown states (module docstring).

    tcp_pose: the TCP's 4x4 pose at joint positions q (the view's kinematics), for the plan's
    TCP and the virtual frame's start.
    """

    def __init__(self, plan: Plan, task: Task, tcp_pose: TcpPose) -> None:
        self._plan = plan
        self._stiffness, self._damping = task_free_gains(task.controller)
        self._tcp_pose = tcp_pose
        targets = [task.phase_pose(i).transform() for i in range(len(task.phases))]
        self._frame = VirtualFrameTrajectory(PhaseTimeline(task), targets, tcp_pose(plan.q[0]))
        self._offset_ns: int | None = None
        self._mode = GuardMode.MONITORING

    def tanks(self, tank: TankState) -> None:
        """Take the task's clock and the tanks' mode from a TankState."""
        self._offset_ns = tank.task_time - tank.time
        self._mode = GuardMode(tank.mode)

    def task_time_ns(self, state: RobotState) -> int | None:
        """The task's time at this state [ns], None before any TankState."""
        if self._offset_ns is None:
            return None
        return state.time + self._offset_ns

    def sample(self, state: RobotState) -> tuple[PlanOverlaySample, OverlayFrames] | None:
        """The overlay at this state, None before any TankState (no task clock yet)."""
        task_ns = self.task_time_ns(state)
        if task_ns is None:
            return None
        plan = self._plan.sample(task_ns * 1e-9)
        q, dq = np.asarray(state.q), np.asarray(state.dq)
        reacting = self._mode in _REACTING
        task_free = joint_impedance(plan.q, plan.dq, q, dq, self._stiffness, self._damping)
        if reacting:
            parts = (_ZERO, _ZERO, np.asarray(state.tau_j_d))
        else:
            parts = (plan.tau_command, task_free, _ZERO)
        sample = PlanOverlaySample(
            seq=state.seq,
            task_time=task_ns * 1e-9,
            tanks_mode=int(self._mode),
            q_star=plan.q.tolist(),
            dq_star=plan.dq.tolist(),
            q_error=(plan.q - q).tolist(),
            tau_task_based=parts[0].tolist(),
            tau_task_free=parts[1].tolist(),
            tau_reaction=parts[2].tolist(),
        )
        clipped = min(max(task_ns, 0), round(self._plan.duration_s * 1e9))
        frames = OverlayFrames(self._tcp_pose(plan.q), self._frame.at(clipped).T_world_v)
        return sample, frames
