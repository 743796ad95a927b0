"""FCI's messages on the wire, as libfranka 0.21 speaks them (research-interface version 10).

TCP: a 12-byte header (command, command id, size with the header), then the command's packed
little-endian payload; a response repeats the command and its id, then a status byte. UDP: the
robot's state, 1377 bytes of float32 arrays after a u64 message id (its time in ms). Every size
here was checked against pylibfranka 0.21.3's own parser (tests/services/test_fci_wire.py).
"""

from __future__ import annotations

import struct
from enum import IntEnum
from typing import Final, Generic, NamedTuple, TypeVar

import numpy as np

from tankguard.protocol.errors import ProtocolError
from tankguard.protocol.messages import Errors, RobotState
from tankguard.protocol.robot import Vector
from tankguard.services.fci_wire.model_urdf import EndEffector

__all__ = [
    "HEADER",
    "LIBRARY_VERSION",
    "MOVE_REQUEST",
    "ROBOT_COMMAND",
    "ROBOT_PORT",
    "STATE_DTYPE",
    "TORQUE_MOVE",
    "WIRE_ERROR_ORDER",
    "Command",
    "Header",
    "Modes",
    "RobotCommand",
    "StatePacker",
    "WireError",
    "doubles",
    "response",
    "robot_command",
]

ROBOT_PORT: Final = 1337  # libfranka's kCommandPort: fixed, as on the robot
LIBRARY_VERSION: Final = 10  # the research interface that pylibfranka 0.21 speaks
HEADER: Final = struct.Struct("<III")  # command, command_id, size (header included)
MAX_MESSAGE_BYTES: Final = 4096  # the largest request (SetCollisionBehavior) is 428


class WireError(ProtocolError):
    """A message on FCI's wire that cannot be served: malformed, unknown or out of order."""


class Command(IntEnum):
    """research_interface::robot::Command."""

    CONNECT = 0
    MOVE = 1
    STOP_MOVE = 2
    SET_COLLISION_BEHAVIOR = 3
    SET_JOINT_IMPEDANCE = 4
    SET_CARTESIAN_IMPEDANCE = 5
    SET_GUIDING_MODE = 6
    SET_EE_TO_K = 7
    SET_NE_TO_EE = 8
    SET_LOAD = 9
    AUTOMATIC_ERROR_RECOVERY = 10
    GET_ROBOT_MODEL = 11


_E = TypeVar("_E", bound=IntEnum)


class Header(Generic[_E]):
    """A parsed TCP header (the robot's layout HEADER, or the hand's): the command, its id,
    the payload's size."""

    __slots__ = ("command", "command_id", "payload_size")

    def __init__(self, data: bytes, layout: struct.Struct, commands: type[_E]) -> None:
        raw_command, self.command_id, size = layout.unpack(data)
        if not layout.size <= size <= MAX_MESSAGE_BYTES:
            raise WireError(
                f"a message of {size} bytes (header included): at most {MAX_MESSAGE_BYTES}"
            )
        try:
            self.command: _E = commands(raw_command)
        except ValueError:
            raise WireError(f"unknown command {raw_command} (id {self.command_id})") from None
        self.payload_size = size - layout.size


def doubles(payload: bytes, count: int, what: str) -> Vector:
    """The first count little-endian doubles of a request's payload (WireError if shorter)."""
    if len(payload) < 8 * count:
        raise WireError(f"a {what} of {len(payload)} bytes, {8 * count} expected")
    return np.frombuffer(payload, dtype="<f8", count=count).astype(np.float64)


def response(command: Command, command_id: int, status: int, payload: bytes = b"") -> bytes:
    """A response to (command, command_id): its status byte, then payload."""
    body = struct.pack("<B", status) + payload
    return HEADER.pack(command, command_id, HEADER.size + len(body)) + body


# The order of the errors' bits on the wire (research_interface::robot::Error), by our names:
# it is not the order of the Errors message, so bits are mapped by name, never by index.
WIRE_ERROR_ORDER: Final = (
    "joint_position_limits_violation",
    "cartesian_position_limits_violation",
    "self_collision_avoidance_violation",
    "joint_velocity_violation",
    "cartesian_velocity_violation",
    "force_control_safety_violation",
    "joint_reflex",
    "cartesian_reflex",
    "max_goal_pose_deviation_violation",
    "max_path_pose_deviation_violation",
    "cartesian_velocity_profile_safety_violation",
    "joint_position_motion_generator_start_pose_invalid",
    "joint_motion_generator_position_limits_violation",
    "joint_motion_generator_velocity_limits_violation",
    "joint_motion_generator_velocity_discontinuity",
    "joint_motion_generator_acceleration_discontinuity",
    "cartesian_position_motion_generator_start_pose_invalid",
    "cartesian_motion_generator_elbow_limit_violation",
    "cartesian_motion_generator_velocity_limits_violation",
    "cartesian_motion_generator_velocity_discontinuity",
    "cartesian_motion_generator_acceleration_discontinuity",
    "cartesian_motion_generator_elbow_sign_inconsistent",
    "cartesian_motion_generator_start_elbow_invalid",
    "force_controller_desired_force_tolerance_violation",
    "start_elbow_sign_inconsistent",
    "communication_constraints_violation",
    "power_limit_violation",
    "cartesian_motion_generator_joint_position_limits_violation",
    "cartesian_motion_generator_joint_velocity_limits_violation",
    "cartesian_motion_generator_joint_velocity_discontinuity",
    "cartesian_motion_generator_joint_acceleration_discontinuity",
    "cartesian_position_motion_generator_invalid_frame",
    "controller_torque_discontinuity",
    "joint_p2p_insufficient_torque_for_planning",
    "tau_j_range_violation",
    "instability_detected",
    "joint_move_in_wrong_direction",
    "cartesian_spline_motion_generator_violation",
    "joint_via_motion_generator_planning_joint_limit_violation",
    "base_acceleration_initialization_timeout",
    "base_acceleration_invalid_reading",
)


def _f4(name: str, count: int) -> tuple[str, str, int]:
    return (name, "<f4", count)


# research_interface::robot::RobotState, packed: one numpy record of exactly its layout.
STATE_DTYPE: Final = np.dtype(
    [
        ("message_id", "<u8"),
        *(
            _f4(name, 16)
            for name in ("O_T_EE", "O_T_EE_d", "F_T_EE", "EE_T_K", "F_T_NE", "NE_T_EE")
        ),
        ("m_ee", "<f4"),
        _f4("I_ee", 9),
        _f4("F_x_Cee", 3),
        ("m_load", "<f4"),
        _f4("I_load", 9),
        _f4("F_x_Cload", 3),
        _f4("elbow", 2),
        _f4("elbow_d", 2),
        *(
            _f4(name, 7)
            for name in ("tau_J", "tau_J_d", "dtau_J", "q", "q_d", "dq", "dq_d", "ddq_d")
        ),
        _f4("joint_contact", 7),
        _f4("cartesian_contact", 6),
        _f4("joint_collision", 7),
        _f4("cartesian_collision", 6),
        _f4("tau_ext_hat_filtered", 7),
        _f4("O_F_ext_hat_K", 6),
        _f4("K_F_ext_hat_K", 6),
        _f4("O_dP_EE_d", 6),
        _f4("O_ddP_O", 3),
        _f4("elbow_c", 2),
        _f4("delbow_c", 2),
        _f4("ddelbow_c", 2),
        _f4("O_T_EE_c", 16),
        _f4("O_dP_EE_c", 6),
        _f4("O_ddP_EE_c", 6),
        _f4("theta", 7),
        _f4("dtheta", 7),
        _f4("accelerometer_top", 18),
        _f4("accelerometer_bottom", 18),
        ("motion_generator_mode", "u1"),
        ("controller_mode", "u1"),
        ("errors", "u1", len(WIRE_ERROR_ORDER)),
        ("reflex_reason", "u1", len(WIRE_ERROR_ORDER)),
        ("robot_mode", "u1"),
        ("control_command_success_rate", "<f4"),
    ]
)

_GRAVITY: Final = np.array([0.0, 0.0, -9.81])  # O_ddP_O: what libfranka's Model.gravity uses
_IDENTITY_16: Final = np.eye(4).reshape(16)


class Modes(IntEnum):
    """The state's (motion generator, controller) mode bytes, packed as one number: what a
    client reads to know whether its motion runs."""

    IDLE = 0x0003  # no motion generator (kIdle), no controller of the user's (kOther)
    TORQUE = 0x0502  # a torque motion: no generator (kNone), kExternalController


# A Move's request: the controller and the motion generator (Move's own numbering).
MOVE_REQUEST: Final = struct.Struct("<II")
TORQUE_MOVE: Final = (2, 4)  # kExternalController, kNone: start_torque_control()

# research_interface::robot::RobotCommand: message_id, the motion generator's command
# (q_c, dq_c, O_T_EE_c, O_dP_EE_c, elbow_c, valid_elbow, motion_generation_finished), the
# controller's (tau_J_d, torque_command_finished).
ROBOT_COMMAND: Final = struct.Struct("<Q7d7d16d6d2d??7d?")


class RobotCommand(NamedTuple):
    """What the robot uses of a client's UDP command in a torque motion."""

    message_id: int
    tau_j_d: tuple[float, ...]
    finished: bool


def robot_command(datagram: bytes) -> RobotCommand:
    """A client's UDP command (WireError if it is not 371 bytes)."""
    if len(datagram) != ROBOT_COMMAND.size:
        raise WireError(f"a command of {len(datagram)} bytes, not {ROBOT_COMMAND.size}")
    fields = ROBOT_COMMAND.unpack(datagram)
    # message_id, then 38 doubles of the generator's, its two flags, tau_J_d, its flag.
    motion_generation_finished, tau, torque_finished = fields[40], fields[41:48], fields[48]
    return RobotCommand(fields[0], tau, bool(torque_finished or motion_generation_finished))


def _error_bits(errors: Errors) -> list[bool]:
    return [getattr(errors, name) for name in WIRE_ERROR_ORDER]


# Our RobotState's fields each tick, by their names on the wire.
_PER_TICK: Final = (
    ("O_T_EE", "o_t_ee"),
    ("O_T_EE_d", "o_t_ee_d"),
    ("F_T_EE", "f_t_ee"),
    ("EE_T_K", "ee_t_k"),
    ("F_T_NE", "f_t_ee"),  # the nominal end effector is the end effector
    ("m_ee", "m_ee"),
    ("m_load", "m_load"),
    ("tau_J", "tau_j"),
    ("tau_J_d", "tau_j_d"),
    ("dtau_J", "dtau_j"),
    ("q", "q"),
    ("q_d", "q_d"),
    ("dq", "dq"),
    ("dq_d", "dq_d"),
    ("ddq_d", "ddq_d"),
    ("joint_contact", "joint_contact"),
    ("cartesian_contact", "cartesian_contact"),
    ("joint_collision", "joint_collision"),
    ("cartesian_collision", "cartesian_collision"),
    ("tau_ext_hat_filtered", "tau_ext_hat_filtered"),
    ("O_F_ext_hat_K", "o_f_ext_hat_k"),
    ("K_F_ext_hat_K", "k_f_ext_hat_k"),
    ("O_T_EE_c", "o_t_ee_d"),
    ("theta", "theta"),
    ("dtheta", "dtheta"),
    ("robot_mode", "robot_mode"),
    ("control_command_success_rate", "control_command_success_rate"),
)


class StatePacker:
    """The 1377-byte UDP state of each tick, in one record reused: what does not change (the
    hand, gravity, the frames) is written once, the tick's fields each tick."""

    __slots__ = ("_record",)

    def __init__(self, hand: EndEffector) -> None:
        record = np.zeros((), dtype=STATE_DTYPE)
        record["NE_T_EE"] = _IDENTITY_16
        record["I_ee"] = hand.inertia.reshape(9, order="F")
        record["F_x_Cee"] = hand.com
        record["O_ddP_O"] = _GRAVITY
        self._record = record

    def pack(self, state: RobotState, modes: Modes = Modes.IDLE) -> bytes:
        """The tick's packet; message_id = seq, so that libfranka's time (message_id ms) is the
        robot's."""
        record = self._record
        record["message_id"] = state.seq
        for wire, ours in _PER_TICK:
            record[wire] = getattr(state, ours)
        record["motion_generator_mode"] = modes >> 8
        record["controller_mode"] = modes & 0xFF
        record["errors"] = _error_bits(state.current_errors)
        record["reflex_reason"] = _error_bits(state.last_motion_errors)
        return record.tobytes()
