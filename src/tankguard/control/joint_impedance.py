"""Joint-space impedance: the task-free term of eq. (26) and the hold-the-start-pose law."""

from __future__ import annotations

from typing import Final

import numpy as np

from tankguard.control.errors import ControlError
from tankguard.protocol.messages import RobotState
from tankguard.protocol.robot import NUM_JOINTS, Vector

__all__ = [
    "HOLD_DAMPING",
    "HOLD_STIFFNESS",
    "HoldPose",
    "joint_impedance",
]


# franka_ros's joint_impedance_example_controller gains: stiff enough to hold a pose within a
# millimetre against a payload error, and what a franka_ros user expects of "hold".
HOLD_STIFFNESS: Final = np.array([600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0])  # [N m/rad]
HOLD_DAMPING: Final = np.array([50.0, 50.0, 50.0, 20.0, 20.0, 20.0, 10.0])  # [N m s/rad]


def joint_impedance(
    q_ref: Vector, dq_ref: Vector, q: Vector, dq: Vector, stiffness: Vector, damping: Vector
) -> Vector:
    """tau = K (q_ref - q) + B (dq_ref - dq) [N m], eq. (26) with diagonal K and B."""
    return stiffness * (q_ref - q) + damping * (dq_ref - dq)


class HoldPose:
    """Holds the joint positions of the first state it sees."""

    def __init__(self, stiffness: Vector = HOLD_STIFFNESS, damping: Vector = HOLD_DAMPING) -> None:
        for name, gains in (("stiffness", stiffness), ("damping", damping)):
            if gains.shape != (NUM_JOINTS,) or not np.all(np.isfinite(gains)) or np.any(gains < 0):
                raise ControlError(f"{name} must be {NUM_JOINTS} finite values >= 0, got {gains}")
        self._stiffness = np.array(stiffness, dtype=np.float64)
        self._damping = np.array(damping, dtype=np.float64)
        self._q_hold: Vector | None = None
        self._zero = np.zeros(NUM_JOINTS)

    @property
    def q_hold(self) -> Vector | None:
        """The pose being held [rad], once the first state has arrived."""
        return self._q_hold

    def tick(self, state: RobotState) -> Vector:
        """The impedance torque towards the held pose."""
        if self._q_hold is None:
            self._q_hold = np.array(state.q, dtype=np.float64)
        return joint_impedance(
            self._q_hold, self._zero, state.q, state.dq, self._stiffness, self._damping
        )
