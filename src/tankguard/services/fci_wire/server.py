"""`tankguard fci-server`: the emulated robot on libfranka's own wire, for unmodified clients.

One client at a time connects to TCP ADDRESS:1337 (the port is libfranka's, fixed), as to a
robot. After a Connect of research-interface version 10, the robot streams its state over UDP
at 1 kHz of wall clock to the port the client named, and answers the client's commands between
ticks. A client of another version is refused as the robot refuses it: libfranka raises its own
"Incompatible library version" error. A malformed or unknown message ends that client's
connection, named on stderr; the robot holds still and waits for the next client.

Served: Connect, GetRobotModel (the sim's own URDF, model_urdf), SetCollisionBehavior (the sim's
thresholds), AutomaticErrorRecovery, the setters of impedance, frames and load (accepted and
reported), and torque control: a Move of the external controller runs the robot on the client's
UDP commands, each answering the state it names; a missing one is a lost packet, and twenty in a
row end the motion in communication_constraints_violation, as any reflex of the robot ends it
(kReflexAborted). The motion ends with the client's finished flag, StopMove, or the client's
going away (lost, as on FCI). Motion generators (position, velocity) are refused.

Two clocks (mode): realtime, the robot's own 1 kHz; lockstep, where in a motion the robot waits
for the command of each state and steps as soon as it comes, so a client runs as fast as it can
and a busy host loses none of its commands. The wait is bounded: 200 ms after an answered tick,
one period after a lost one, so a client that stops sending still meets the twenty-lost rule
(in about 220 ms). Outside a motion both modes tick at 1 kHz. In real time, a tick the host made
the robot itself late for moves the robot's clock (a slip, counted and told at the client's
end) rather than charge the client lost packets: a real robot does not stall.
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
from tankguard.protocol.messages import CollisionBehavior, RobotMode, RobotState, TorqueCommand
from tankguard.protocol.robot import CONTROL_PERIOD_NS, Vector
from tankguard.protocol.validation import choice, number, reraised, string
from tankguard.services.errors import ServiceConfigError, ServiceError
from tankguard.services.fci_wire.model_urdf import arm_urdf, hand_end_effector
from tankguard.services.fci_wire.packets import (
    HEADER,
    LIBRARY_VERSION,
    MOVE_REQUEST,
    ROBOT_PORT,
    TORQUE_MOVE,
    Command,
    Header,
    Modes,
    RobotCommand,
    StatePacker,
    WireError,
    response,
    robot_command,
)
from tankguard.services.timing import TimingMode, fine_timer_slack, sleep_until, unstalled
from tankguard.sim_robot.config import SimConfig

__all__ = ["FciWireConfig", "FciWireServer", "main"]

SERVICE = "fci-server"
_CONNECT: Final = struct.Struct("<HH")  # version, the client's UDP port
_VERSION: Final = struct.pack("<H", LIBRARY_VERSION)  # the robot's, in its Connect reply
_CLIENT_TIMEOUT_S: Final = 1.0  # a message begun must end within this, as libfranka's own
_SUCCESS: Final = 0
_INCOMPATIBLE_VERSION: Final = 1
_NOT_POSSIBLE: Final = 1  # kCommandNotPossibleRejected of the plain and setter commands
_INVALID_ARGUMENT: Final = 2  # a setter's kInvalidArgumentRejected
_MOVE_NOT_POSSIBLE: Final = 5  # Move's kCommandNotPossibleRejected
_MOVE_STARTED: Final = 1  # Move's kMotionStarted: its first reply
_MOVE_PREEMPTED: Final = 2
_MOVE_REFLEX_ABORTED: Final = 8
_MODES_DELAY_TICKS: Final = 2
_MAX_DATAGRAM: Final = 2048
_ACCEPT_POLL_S: Final = 0.2  # how often a server without a client looks at its deadline
_LOCKSTEP_PATIENCE_NS: Final = 200_000_000  # lock-step's wait for a command after an answered one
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
    this long (None: until a signal); mode: the robot's clock in a motion (the module's doc);
    sim: the emulated robot."""

    address: str = "127.0.0.1"
    seconds: float | None = None
    mode: TimingMode = TimingMode.REALTIME
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        with reraised(ServiceConfigError.from_validation):
            string("fci_server.address", self.address)
            object.__setattr__(self, "mode", choice("fci_server.mode", self.mode, TimingMode))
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


@dataclass
class _Motion:
    """A Move under way: its id (for its final reply), the first tick whose state shows it,
    and whether the robot's motion runs."""

    command_id: int
    shown_from: int
    running: bool = False


class FciWireServer:
    """The robot (a SimBackend) behind FCI's TCP service port and UDP state stream."""

    def __init__(self, config: FciWireConfig) -> None:
        self._config = config
        self._backend = SimBackend(config.sim)
        # No motion until a client starts one: the robot idles, holding its pose.
        self._backend.end_motion(lost=False)
        self._urdf = arm_urdf().encode()
        self._packer = StatePacker(hand_end_effector())
        self._motion: _Motion | None = None
        self._malformed = 0  # UDP commands that were not RobotCommands
        self._after_state: list[bytes] = []  # replies to send after the next state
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
                    conn.settimeout(_CLIENT_TIMEOUT_S)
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
                response(Command.CONNECT, header.command_id, _INCOMPATIBLE_VERSION, _VERSION)
            )
            _notice(f"refused a client of version {version}: this robot speaks {LIBRARY_VERSION}")
            return None
        conn.sendall(response(Command.CONNECT, header.command_id, _SUCCESS, _VERSION))
        return int(udp_port)

    def _stream(self, conn: socket.socket, udp: socket.socket, target: tuple[str, int]) -> None:
        """A state each tick; the client's commands answered between ticks."""
        udp.setblocking(False)
        self._motion = None
        self._after_state.clear()
        slips = 0
        answered = True
        command: RobotCommand | None = None
        next_ns = time.perf_counter_ns()
        try:
            while self._running():
                state, modes = self._tick(command)
                udp.sendto(self._packer.pack(state, modes), target)
                # The replies whose effect this state shows: a client that reads a state after
                # one sees it.
                for reply in self._after_state:
                    conn.sendall(reply)
                self._after_state.clear()
                if self._lockstep_motion():
                    patience = _LOCKSTEP_PATIENCE_NS if answered else CONTROL_PERIOD_NS
                    command = self._serve_until(conn, udp, time.perf_counter_ns() + patience)
                    answered = command is not None
                    next_ns = time.perf_counter_ns()
                    continue
                scheduled_ns = next_ns + CONTROL_PERIOD_NS
                next_ns = unstalled(scheduled_ns, CONTROL_PERIOD_NS)
                slips += next_ns != scheduled_ns
                self._serve_until(conn, None, next_ns)
                sleep_until(next_ns)
                command = self._newest_command(udp)
        finally:
            if self._motion is not None:  # the client went away in a motion: as on FCI
                self._backend.end_motion(lost=True)
                self._motion = None
            if slips:
                _notice(f"{slips} ticks slipped by the robot's own stalls (not lost packets)")

    def _lockstep_motion(self) -> bool:
        return (
            self._config.mode is TimingMode.LOCKSTEP
            and self._motion is not None
            and self._motion.running
        )

    def _serve_until(
        self, conn: socket.socket, udp: socket.socket | None, deadline_ns: int
    ) -> RobotCommand | None:
        """Answer the client's TCP messages until deadline_ns. With udp (lock-step), return as
        soon as the command answering the state last sent comes, or the motion ends."""
        sockets = [conn] if udp is None else [conn, udp]
        while (wait := deadline_ns - time.perf_counter_ns()) > 0:
            readable, _, _ = select.select(sockets, [], [], wait / 1e9)
            if not readable:
                break
            if conn in readable:
                header, payload = _receive(conn)
                if (answer := self._answer(header, payload)) is not None:
                    conn.sendall(answer)
                if udp is not None and not self._lockstep_motion():
                    break
            if udp in readable and (command := self._newest_command(udp)) is not None:
                return command
        return None

    def _newest_command(self, udp: socket.socket) -> RobotCommand | None:
        """The newest UDP command answering the state last sent, if one came; the others are
        late (a lost packet for the robot) or malformed (counted, told once)."""
        newest = None
        answering = self._backend.state.seq
        while True:
            try:
                datagram = udp.recv(_MAX_DATAGRAM)
            except BlockingIOError:
                return newest
            try:
                command = robot_command(datagram)
            except WireError as exc:
                self._malformed += 1
                if self._malformed == 1:
                    _notice(f"ignored a command: {exc} (each such is a lost packet)")
                continue
            if command.message_id == answering:
                newest = command

    def _tick(self, command: RobotCommand | None) -> tuple[RobotState, Modes]:
        """One step of the robot; in a motion, with the client's command (None: lost)."""
        motion = self._motion
        if motion is None:
            state, _ = self._backend.step(None)
            return state, Modes.IDLE
        if not motion.running:
            if self._backend.state.seq < motion.shown_from:
                state, _ = self._backend.step(None)
                return state, Modes.IDLE
            self._backend.begin_motion()
            motion.running = True
            command = None  # it answered a state of no motion
        torque = (
            None
            if command is None
            else TorqueCommand(seq=command.message_id, tau_d=np.array(command.tau_j_d))
        )
        state, refusal = self._backend.step(torque)
        if refusal is not None:
            _notice(f"refused a command: {refusal.error}: {refusal.detail}")
        if command is not None and command.finished:
            self._backend.end_motion(lost=False)
            self._end_motion(_SUCCESS)
            return self._backend.state, Modes.IDLE
        if state.mode is not RobotMode.MOVE:
            self._end_motion(_MOVE_REFLEX_ABORTED)
            return state, Modes.IDLE
        return state, Modes.TORQUE

    def _end_motion(self, status: int) -> None:
        """The Move's final reply (its status), after the first state that shows no motion."""
        motion = self._motion
        if motion is not None:
            self._after_state.append(response(Command.MOVE, motion.command_id, status))
            self._motion = None

    def _start_motion(self, command_id: int, payload: bytes) -> bytes:
        """A torque motion, if one can start: its first reply (motion started)."""
        if len(payload) < MOVE_REQUEST.size:
            raise WireError(f"a Move of {len(payload)} bytes")
        kind = MOVE_REQUEST.unpack_from(payload)
        if self._motion is not None or kind != TORQUE_MOVE:
            why = "a motion runs" if self._motion is not None else "only torque control is served"
            _notice(f"a Move refused: {why}")
            return response(Command.MOVE, command_id, _MOVE_NOT_POSSIBLE)
        if self._backend.state.mode is RobotMode.REFLEX:
            _notice("a Move refused: the robot is in a reflex (automatic_error_recovery first)")
            return response(Command.MOVE, command_id, _MOVE_NOT_POSSIBLE)
        # The state shows the motion two ticks after this reply: the client must read the
        # reply first, or it takes it for the Move's final one.
        self._motion = _Motion(command_id, self._backend.state.seq + _MODES_DELAY_TICKS)
        return response(Command.MOVE, command_id, _MOVE_STARTED)

    def _stop_motion(self, command_id: int) -> None:
        """StopMove: a running motion ends in a safe stop, its Move preempted."""
        if self._motion is not None:
            self._backend.end_motion(lost=False)
            self._end_motion(_MOVE_PREEMPTED)
        self._after_state.append(response(Command.STOP_MOVE, command_id, _SUCCESS))

    def _answer(self, header: Header, payload: bytes) -> bytes | None:
        """The reply to send now; None when it goes after the next state (it changes it)."""
        command, command_id = header.command, header.command_id
        if command is Command.GET_ROBOT_MODEL:
            return response(command, command_id, _SUCCESS, self._urdf)
        if command is Command.SET_COLLISION_BEHAVIOR:
            return response(command, command_id, self._set_collision_behavior(payload))
        if command is Command.AUTOMATIC_ERROR_RECOVERY:
            if self._motion is not None:
                return response(command, command_id, _NOT_POSSIBLE)
            try:
                self._backend.automatic_error_recovery()
            except ServiceError as exc:
                _notice(f"automatic error recovery refused: {exc}")
                return response(command, command_id, _NOT_POSSIBLE)
            self._backend.end_motion(lost=False)  # recovered to idle: no motion runs
            self._after_state.append(response(command, command_id, _SUCCESS))
            return None
        if command in _REPORTED_SETTERS:
            values = _doubles(payload, _REPORTED_SETTERS[command], command.name)
            if not np.isfinite(values).all():
                return response(command, command_id, _INVALID_ARGUMENT)
            _notice(f"{command.name} accepted (reported, not emulated): {values.tolist()}")
            return response(command, command_id, _SUCCESS)
        if command is Command.MOVE:
            return self._start_motion(command_id, payload)
        if command is Command.STOP_MOVE:
            self._stop_motion(command_id)
            return None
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
