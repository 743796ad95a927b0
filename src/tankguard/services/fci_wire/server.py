"""`tankguard fci-server`: the emulated robot on libfranka's own wire, for unmodified clients.

One client at a time connects to TCP ADDRESS:1337 (the port is libfranka's, fixed), as to a
robot. After a Connect of research-interface version 10, the robot streams its state over UDP
at 1 kHz of wall clock to the port the client named, and answers the client's commands between
ticks. A client of another version is refused as the robot refuses it: libfranka raises its own
"Incompatible library version" error. A malformed or unknown message ends that client's
connection, named on stderr; the robot holds still and waits for the next client.

Served so far: Connect, GetRobotModel (the sim's own URDF, model_urdf), SetCollisionBehavior (the
sim's thresholds), AutomaticErrorRecovery, and the setters of impedance, frames and load
(accepted and reported). Motions are not served yet: a Move is answered "command not possible",
so a client reads the state, loads the model and configures the robot, but cannot run a control
loop (issue 16 builds that next).
"""

from __future__ import annotations

import select
import socket
import struct
import sys
import time
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from tankguard.backends.sim import SimBackend
from tankguard.protocol.messages import CollisionBehavior
from tankguard.protocol.robot import CONTROL_PERIOD_NS, Vector
from tankguard.protocol.validation import number, reraised, string
from tankguard.services.errors import ServiceConfigError, ServiceError
from tankguard.services.fci_wire.model_urdf import arm_urdf, hand_end_effector
from tankguard.services.fci_wire.packets import (
    HEADER,
    LIBRARY_VERSION,
    ROBOT_PORT,
    Command,
    Header,
    WireError,
    response,
    state_packet,
)
from tankguard.services.timing import fine_timer_slack, sleep_until
from tankguard.sim_robot.config import SimConfig

__all__ = ["FciWireConfig", "FciWireServer", "main"]

SERVICE = "fci-server"
_CONNECT: Final = struct.Struct("<HH")  # version, the client's UDP port
_SUCCESS: Final = 0
_INCOMPATIBLE_VERSION: Final = 1
_NOT_POSSIBLE: Final = 1  # kCommandNotPossibleRejected of the plain and setter commands
_INVALID_ARGUMENT: Final = 2  # a setter's kInvalidArgumentRejected
_MOVE_NOT_POSSIBLE: Final = 5  # Move's kCommandNotPossibleRejected
_ACCEPT_POLL_S: Final = 0.2  # how often a server without a client looks at its deadline
# Setters accepted and reported, not applied: payload doubles each.
_REPORTED_SETTERS: Final = {
    Command.SET_JOINT_IMPEDANCE: 7,
    Command.SET_CARTESIAN_IMPEDANCE: 6,
    Command.SET_EE_TO_K: 16,
    Command.SET_NE_TO_EE: 16,
    Command.SET_LOAD: 13,
}


@dataclass(frozen=True)
class FciWireConfig:
    """address: the robot's loopback address (the port is FCI's 1337); seconds: end after
    this long (None: until a signal); sim: the emulated robot."""

    address: str = "127.0.0.1"
    seconds: float | None = None
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        with reraised(ServiceConfigError.from_validation):
            string("fci_server.address", self.address)
            if self.seconds is not None:
                number("fci_server.seconds", self.seconds, minimum=0.0, strict_minimum=True)


def _notice(text: str) -> None:
    print(f"{SERVICE}: {text}", file=sys.stderr, flush=True)


def _receive_exactly(conn: socket.socket, size: int) -> bytes:
    data = b""
    while len(data) < size:
        chunk = conn.recv(size - len(data))
        if not chunk:
            raise ConnectionError("the client closed the connection")
        data += chunk
    return data


def _receive(conn: socket.socket) -> tuple[Header, bytes]:
    header = Header(_receive_exactly(conn, HEADER.size))
    return header, _receive_exactly(conn, header.payload_size)


def _doubles(payload: bytes, count: int, what: str) -> Vector:
    if len(payload) < 8 * count:
        raise WireError(f"{what}: {len(payload)} bytes, {8 * count} expected")
    return np.frombuffer(payload, dtype="<f8", count=count).astype(np.float64)


class FciWireServer:
    """The robot (a SimBackend) behind FCI's TCP service port and UDP state stream."""

    def __init__(self, config: FciWireConfig) -> None:
        self._config = config
        self._backend = SimBackend(config.sim)
        # No motion until a client starts one: the robot idles, holding its pose.
        self._backend.end_motion(lost=False)
        self._urdf = arm_urdf().encode()
        self._hand = hand_end_effector()
        self._deadline = None if config.seconds is None else time.monotonic() + config.seconds

    def _running(self) -> bool:
        return self._deadline is None or time.monotonic() < self._deadline

    def serve(self) -> None:
        """Serve clients one after another until the deadline."""
        fine_timer_slack()
        with socket.create_server((self._config.address, ROBOT_PORT)) as listener:
            listener.settimeout(_ACCEPT_POLL_S)
            _notice(f"the robot is at {self._config.address}:{ROBOT_PORT}")
            while self._running():
                try:
                    conn, peer = listener.accept()
                except TimeoutError:
                    continue
                with conn:
                    self._serve_client(conn, peer[0])

    def _serve_client(self, conn: socket.socket, peer: str) -> None:
        try:
            udp_port = self._connect(conn)
            if udp_port is None:
                return
            with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
                udp.bind((self._config.address, 0))
                self._stream(conn, udp, (peer, udp_port))
        except (WireError, ConnectionError, OSError) as exc:
            _notice(f"the client's connection ended: {type(exc).__name__}: {exc}")

    def _connect(self, conn: socket.socket) -> int | None:
        """The client's UDP port after a compatible Connect; None when refused."""
        header, payload = _receive(conn)
        if header.command is not Command.CONNECT or len(payload) < _CONNECT.size:
            raise WireError(f"the first message must be a Connect, not {header.command.name}")
        version, udp_port = _CONNECT.unpack_from(payload)
        if version != LIBRARY_VERSION:
            conn.sendall(
                response(
                    Command.CONNECT,
                    header.command_id,
                    _INCOMPATIBLE_VERSION,
                    struct.pack("<H", LIBRARY_VERSION),
                )
            )
            _notice(f"refused a client of version {version}: this robot speaks {LIBRARY_VERSION}")
            return None
        conn.sendall(
            response(
                Command.CONNECT, header.command_id, _SUCCESS, struct.pack("<H", LIBRARY_VERSION)
            )
        )
        return int(udp_port)

    def _stream(self, conn: socket.socket, udp: socket.socket, target: tuple[str, int]) -> None:
        """A state every 1 ms; the client's commands answered between ticks."""
        next_ns = time.perf_counter_ns()
        while self._running():
            state, _ = self._backend.step(None)
            udp.sendto(state_packet(state, self._hand), target)
            next_ns += CONTROL_PERIOD_NS
            while (wait := next_ns - time.perf_counter_ns()) > 0:
                readable, _, _ = select.select([conn], [], [], wait / 1e9)
                if not readable:
                    break
                header, payload = _receive(conn)
                conn.sendall(self._answer(header, payload))
            sleep_until(next_ns)

    def _answer(self, header: Header, payload: bytes) -> bytes:
        command, command_id = header.command, header.command_id
        if command is Command.GET_ROBOT_MODEL:
            return response(command, command_id, _SUCCESS, self._urdf)
        if command is Command.SET_COLLISION_BEHAVIOR:
            return response(command, command_id, self._set_collision_behavior(payload))
        if command is Command.AUTOMATIC_ERROR_RECOVERY:
            try:
                self._backend.automatic_error_recovery()
            except ServiceError as exc:
                _notice(f"automatic error recovery refused: {exc}")
                return response(command, command_id, _NOT_POSSIBLE)
            return response(command, command_id, _SUCCESS)
        if command in _REPORTED_SETTERS:
            values = _doubles(payload, _REPORTED_SETTERS[command], command.name)
            if not np.isfinite(values).all():
                return response(command, command_id, _INVALID_ARGUMENT)
            _notice(f"{command.name} accepted (reported, not emulated): {values.tolist()}")
            return response(command, command_id, _SUCCESS)
        if command is Command.MOVE:
            _notice("a Move: motions are not served yet; answered 'command not possible'")
            return response(command, command_id, _MOVE_NOT_POSSIBLE)
        if command is Command.CONNECT:
            raise WireError("a second Connect on one connection")
        _notice(f"{command.name} is not served; answered 'command not possible'")
        return response(command, command_id, _NOT_POSSIBLE)

    def _set_collision_behavior(self, payload: bytes) -> int:
        """The nominal thresholds (the sim has one set; the acceleration phase's are reported)."""
        arrays = _doubles(payload, 52, "SetCollisionBehavior")
        sizes = (7, 7, 7, 7, 6, 6, 6, 6)
        parts = np.split(arrays, np.cumsum(sizes)[:-1])
        lower_acc, upper_acc, lower_torque, upper_torque = parts[:4]
        lower_force_acc, upper_force_acc, lower_force, upper_force = parts[4:]
        behavior = CollisionBehavior(lower_torque, upper_torque, lower_force, upper_force)
        try:
            self._backend.set_collision_behavior(behavior)
        except ValueError as exc:
            _notice(f"SetCollisionBehavior refused: {exc}")
            return _INVALID_ARGUMENT
        if not (
            np.array_equal(lower_acc, lower_torque)
            and np.array_equal(upper_acc, upper_torque)
            and np.array_equal(lower_force_acc, lower_force)
            and np.array_equal(upper_force_acc, upper_force)
        ):
            _notice("SetCollisionBehavior: the acceleration phase's thresholds are not emulated")
        return _SUCCESS


def main(config: FciWireConfig) -> int:
    """Serve until the deadline or SIGINT; the exit code."""
    try:
        FciWireServer(config).serve()
    except KeyboardInterrupt:
        return 0
    except OSError as exc:
        _notice(f"cannot serve at {config.address}:{ROBOT_PORT}: {exc}")
        return 1
    return 0
