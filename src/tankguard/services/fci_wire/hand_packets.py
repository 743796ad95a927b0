"""The Franka Hand's messages on the wire, as libfranka 0.21's franka::Gripper speaks them.

TCP port 1338 of the robot's address: a 10-byte header (a u16 command, a u32 id, a u32 size
with the header), then the packed little-endian payload; a response repeats the command and its
id, then a u16 status. UDP: the hand's state (23 bytes) to the port the client named. Each
action's response comes when the action ends.
"""

from __future__ import annotations

import struct
from enum import IntEnum
from typing import Final

__all__ = [
    "GRASP_DOUBLES",
    "HAND_HEADER",
    "HAND_PORT",
    "HAND_STATE",
    "HAND_VERSION",
    "MOVE_DOUBLES",
    "HandCommand",
    "HandStatus",
    "hand_response",
]

HAND_PORT: Final = 1338  # research_interface::gripper::kCommandPort
HAND_VERSION: Final = 3  # research_interface::gripper::kVersion of libfranka 0.21
HAND_HEADER: Final = struct.Struct("<HII")  # command, command_id, size (header included)
MOVE_DOUBLES: Final = 2  # a Move's payload: width, speed
GRASP_DOUBLES: Final = 5  # a Grasp's: width, epsilon inner, outer, speed, force
HAND_STATE: Final = struct.Struct("<Idd?H")  # message id, width, max width, grasped, temp.


class HandCommand(IntEnum):
    """research_interface::gripper::Command."""

    CONNECT = 0
    HOMING = 1
    GRASP = 2
    MOVE = 3
    STOP = 4


class HandStatus(IntEnum):
    """The status of an action's response; libfranka returns True on SUCCESS, False on
    UNSUCCESSFUL, and raises its CommandException on FAIL and ABORTED."""

    SUCCESS = 0
    FAIL = 1
    UNSUCCESSFUL = 2
    ABORTED = 3


def hand_response(
    command: HandCommand, command_id: int, status: int, payload: bytes = b""
) -> bytes:
    """A response to (command, command_id): its u16 status, then payload."""
    body = struct.pack("<H", status) + payload
    return HAND_HEADER.pack(command, command_id, HAND_HEADER.size + len(body)) + body
