"""libfranka's RobotState (as pylibfranka gives it) as ours: one pure function and its tables.

pylibfranka's RobotState cannot be built without a robot, so the function reads attributes by
the names in these tables from any object that has them; a test holds the tables to
pylibfranka's own attribute names, so a renamed field fails there and not on a robot.
"""

from __future__ import annotations

from typing import Final, Protocol

import numpy as np

from tankguard.protocol.messages import ERROR_NAMES, Errors, RobotState
from tankguard.protocol.validation import construct

__all__ = [
    "ERRORS_FIELDS",
    "FRANKA_ATTRIBUTES",
    "FRANKA_FIELDS",
    "SCALAR_FIELDS",
    "FrankaState",
    "robot_state_from_franka",
]

# Our vector fields and libfranka's names for them (ours are libfranka's, lower-cased).
FRANKA_FIELDS: Final = {
    "o_t_ee": "O_T_EE",
    "o_t_ee_d": "O_T_EE_d",
    "f_t_ee": "F_T_EE",
    "ee_t_k": "EE_T_K",
    "q": "q",
    "q_d": "q_d",
    "dq": "dq",
    "dq_d": "dq_d",
    "ddq_d": "ddq_d",
    "theta": "theta",
    "dtheta": "dtheta",
    "tau_j": "tau_J",
    "tau_j_d": "tau_J_d",
    "dtau_j": "dtau_J",
    "tau_ext_hat_filtered": "tau_ext_hat_filtered",
    "o_f_ext_hat_k": "O_F_ext_hat_K",
    "k_f_ext_hat_k": "K_F_ext_hat_K",
    "joint_contact": "joint_contact",
    "joint_collision": "joint_collision",
    "cartesian_contact": "cartesian_contact",
    "cartesian_collision": "cartesian_collision",
}
SCALAR_FIELDS: Final = ("m_ee", "m_load", "m_total", "control_command_success_rate")
ERRORS_FIELDS: Final = ("current_errors", "last_motion_errors")
# Every attribute of libfranka's RobotState that the mapping reads.
FRANKA_ATTRIBUTES: Final = (
    *FRANKA_FIELDS.values(),
    *SCALAR_FIELDS,
    *ERRORS_FIELDS,
    "time",
    "robot_mode",
)


class _Duration(Protocol):
    def to_sec(self) -> float: ...


class _Mode(Protocol):
    @property
    def value(self) -> int: ...


class FrankaState(Protocol):
    """What robot_state_from_franka reads of a libfranka RobotState besides the tables' fields
    (read by name)."""

    @property
    def time(self) -> _Duration: ...

    @property
    def robot_mode(self) -> _Mode: ...


def _errors(franka_errors: object) -> Errors:
    return Errors(*(bool(getattr(franka_errors, name)) for name in ERROR_NAMES))


def robot_state_from_franka(state: FrankaState, seq: int) -> RobotState:
    """Our RobotState of tick seq from a libfranka RobotState.

    time is the robot's own clock, as libfranka reports it, so that what an emulated robot
    publishes of its sim (tankguard fci-server --connect) lines up with it.
    robot_mode keeps its number: libfranka's RobotMode and ours count alike.
    """
    fields: dict[str, object] = {
        ours: np.array(getattr(state, theirs), dtype=np.float64)
        for ours, theirs in FRANKA_FIELDS.items()
    }
    fields.update({name: float(getattr(state, name)) for name in SCALAR_FIELDS})
    fields.update({name: _errors(getattr(state, name)) for name in ERRORS_FIELDS})
    fields["seq"] = seq
    fields["time"] = round(state.time.to_sec() * 1e9)
    fields["robot_mode"] = int(state.robot_mode.value)
    return construct(RobotState, fields)
