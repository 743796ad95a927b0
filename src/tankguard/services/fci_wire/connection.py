"""What the robot's and the hand's TCP ports share: whole messages, the Connect handshake and
the server's notices."""

from __future__ import annotations

import socket
import struct
import sys
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import Final, TypeVar

from tankguard.services.fci_wire.packets import Header, WireError

__all__ = ["CONNECT_REQUEST", "SERVICE", "PortProtocol", "handshake", "notice", "receive_message"]

SERVICE: Final = "fci-server"
CONNECT_REQUEST: Final = struct.Struct("<HH")  # the client's version, its UDP port
_SUCCESS: Final = 0
_INCOMPATIBLE_VERSION: Final = 1  # kIncompatibleLibraryVersion, on both ports

_E = TypeVar("_E", bound=IntEnum)


def notice(text: str) -> None:
    print(f"{SERVICE}: {text}", file=sys.stderr, flush=True)


def _receive_exactly(conn: socket.socket, size: int) -> bytes:
    data = b""
    while len(data) < size:
        chunk = conn.recv(size - len(data))
        if not chunk:
            raise ConnectionError("the client closed the connection")
        data += chunk
    return data


def receive_message(
    conn: socket.socket, layout: struct.Struct, commands: type[_E]
) -> tuple[Header[_E], bytes]:
    """One whole message: its header (in layout, of commands) and its payload."""
    header = Header(_receive_exactly(conn, layout.size), layout, commands)
    return header, _receive_exactly(conn, header.payload_size)


@dataclass(frozen=True)
class PortProtocol:
    """How a port's client speaks: its header layout and commands, the version the robot
    speaks, and its Connect reply (command id, status) -> bytes, which carries that version."""

    layout: struct.Struct
    commands: type[IntEnum]
    version: int
    connect_reply: Callable[[int, int], bytes]


def handshake(conn: socket.socket, protocol: PortProtocol) -> int | None:
    """The client's UDP port after a Connect of the protocol's version; None when it speaks
    another (then refused as the robot refuses it)."""
    header, payload = receive_message(conn, protocol.layout, protocol.commands)
    if header.command != 0 or len(payload) < CONNECT_REQUEST.size:  # Connect is 0 on both
        raise WireError(f"the first message must be a Connect, not {header.command.name}")
    client_version, udp_port = CONNECT_REQUEST.unpack_from(payload)
    if client_version != protocol.version:
        conn.sendall(protocol.connect_reply(header.command_id, _INCOMPATIBLE_VERSION))
        notice(
            f"refused a client of version {client_version}: this robot speaks {protocol.version}"
        )
        return None
    conn.sendall(protocol.connect_reply(header.command_id, _SUCCESS))
    return int(udp_port)
