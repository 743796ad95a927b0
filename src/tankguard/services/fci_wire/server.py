"""`tankguard fci-server`: the emulated robot and its hand on libfranka's own wire, for
unmodified clients.

The robot keeps its clock from the start, clients or none. One client at a time connects to TCP
ADDRESS:1337 (libfranka's port, fixed), as to a robot, and one to the hand's ADDRESS:1338
(hand.py). After a Connect of research-interface version 10, the robot streams its state over
UDP to the port the client named, a state a tick, and answers the client's commands between
ticks. A client of another version is refused as the robot refuses it: libfranka raises its own
"Incompatible library version" error. A malformed or unknown message ends that client's
connection, named on stderr; the robot holds still and serves the next client.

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
import signal
import socket
import struct
import threading
import time
from dataclasses import dataclass, field
from typing import Final

import numpy as np
import zenoh

from tankguard.backends.sim import SimBackend
from tankguard.protocol.errors import ConfigError
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.messages import CollisionBehavior, RobotMode, RobotState, TorqueCommand
from tankguard.protocol.robot import CONTROL_PERIOD_NS, Vector
from tankguard.protocol.transport import Role, TransportConfig, open_session
from tankguard.protocol.validation import choice, number, reraised, string
from tankguard.services.bundled_publisher import RECORD_BUNDLE_TICKS, BundledPublisher
from tankguard.services.errors import ServiceConfigError, ServiceError
from tankguard.services.fci_wire.connection import handshake, notice, receive_message
from tankguard.services.fci_wire.hand import HandSession
from tankguard.services.fci_wire.hand_packets import (
    HAND_HEADER,
    HAND_PORT,
    HAND_VERSION,
    HandCommand,
    hand_response,
)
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
from tankguard.services.sim_truth_publisher import SimTruthPublisher, truth_of
from tankguard.services.timing import TimingMode, fine_timer_slack, sleep_until, unstalled
from tankguard.sim_robot.config import SimConfig

__all__ = ["FciWireConfig", "FciWireServer", "main"]

_VERSION: Final = struct.pack("<H", LIBRARY_VERSION)  # the robot's, in its Connect reply
_HAND_VERSION: Final = struct.pack("<H", HAND_VERSION)
_CLIENT_TIMEOUT_S: Final = 1.0  # a Connect, and a message begun, must come within this
_SUCCESS: Final = 0
_NOT_POSSIBLE: Final = 1  # kCommandNotPossibleRejected of the plain and setter commands
_INVALID_ARGUMENT: Final = 2  # a setter's kInvalidArgumentRejected
_MOVE_NOT_POSSIBLE: Final = 5  # Move's kCommandNotPossibleRejected
_MOVE_STARTED: Final = 1  # Move's kMotionStarted: its first reply
_MOVE_PREEMPTED: Final = 2
_MOVE_REFLEX_ABORTED: Final = 8
_MODES_DELAY_TICKS: Final = 2
_MAX_DATAGRAM: Final = 2048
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
    connect: zenoh endpoints of a stack (its hub) to publish the sim's truth on, under
    tankguard/<robot_name>/sim/, when a robot-server bridges this robot (--robot fci);
    listen: be the hub on these endpoints instead, and publish the whole record for a
    recorder: the states sent, the commands applied and the sim's truth (a libfranka program
    as the robot's only client); neither: nothing published. sim: the emulated robot."""

    address: str = "127.0.0.1"
    seconds: float | None = None
    mode: TimingMode = TimingMode.REALTIME
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    robot_name: str = DEFAULT_ROBOT_NAME
    sim: SimConfig = field(default_factory=SimConfig)

    def __post_init__(self) -> None:
        with reraised(ServiceConfigError.from_validation):
            string("fci_server.address", self.address)
            object.__setattr__(self, "mode", choice("fci_server.mode", self.mode, TimingMode))
            for name in ("connect", "listen"):
                object.__setattr__(self, name, tuple(getattr(self, name)))
                for i, endpoint in enumerate(getattr(self, name)):
                    string(f"fci_server.{name}[{i}]", endpoint)
            string("fci_server.robot_name", self.robot_name)
            if self.seconds is not None:
                number("fci_server.seconds", self.seconds, minimum=0.0, strict_minimum=True)
        if self.connect and self.listen:
            raise ServiceConfigError(
                "fci_server: connect (join a stack that bridges this robot) or listen (be the "
                "hub of a recorder), not both"
            )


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


@dataclass
class _ArmClient:
    """The robot's client: its TCP connection, the UDP port it named, the robot's own slips
    since it came."""

    conn: socket.socket
    udp: socket.socket
    target: tuple[str, int]
    slips: int = 0


@dataclass
class _Pending:
    """A connection accepted on port, its Connect not read yet (due by deadline_ns)."""

    conn: socket.socket
    port: int
    deadline_ns: int


class FciWireServer:
    """The robot (a SimBackend) and its hand behind FCI's TCP ports and UDP streams."""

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
        self._arm: _ArmClient | None = None
        self._hand: HandSession | None = None
        self._pending: list[_Pending] = []
        self._listeners: dict[socket.socket, int] = {}
        self._truth: SimTruthPublisher | None = None  # the sim's truth (connect or listen)
        self._loop_record: tuple[BundledPublisher, BundledPublisher] | None = None  # listen
        self._session: zenoh.Session | None = None
        self._deadline = None if config.seconds is None else time.monotonic() + config.seconds

    def _running(self) -> bool:
        return self._deadline is None or time.monotonic() < self._deadline

    def serve(self) -> None:
        """Tick and serve clients until the deadline."""
        fine_timer_slack()
        address = self._config.address
        with (
            socket.create_server((address, ROBOT_PORT)) as arm_listener,
            socket.create_server((address, HAND_PORT)) as hand_listener,
        ):
            self._listeners = {arm_listener: ROBOT_PORT, hand_listener: HAND_PORT}
            if self._config.connect:
                threading.Thread(target=self._join_stack, name="join-stack", daemon=True).start()
            if self._config.listen:
                hub = TransportConfig(role=Role.HUB, listen=self._config.listen)
                self._publish_to(open_session(hub), whole_record=True)
            notice(f"the robot is at {address}:{ROBOT_PORT}, its hand at {address}:{HAND_PORT}")
            try:
                self._run()
            finally:
                self._drop_arm(None)
                self._drop_hand(None)
                for pending in self._pending:
                    pending.conn.close()
                self._flush_record()
                if self._session is not None:
                    self._session.close()

    def _join_stack(self) -> None:
        """Open the session to the stack's hub, trying until it answers: the hub may start
        after this robot (the robot-server of `tankguard up --robot fci` reaches its robot
        first). The sim's truth flows from then on."""
        transport = TransportConfig(role=Role.CLIENT, connect=self._config.connect)
        told = False
        while self._running():
            try:
                session = open_session(transport)  # waits for the hub, 10 s a try
            except ConfigError as exc:
                if not told:
                    notice(f"waiting for the stack's hub: {exc}")
                told = True
                continue
            self._publish_to(session, whole_record=False)
            notice(f"the sim's truth goes to {', '.join(self._config.connect)}")
            return

    def _publish_to(self, session: zenoh.Session, *, whole_record: bool) -> None:
        """From now on the sim's truth, and with whole_record the states sent and the commands
        applied, go to session: ten ticks a Bundle each, each flushing on a tick of its own."""
        keys = RobotKeys(self._config.robot_name)
        phases = iter(range(0, RECORD_BUNDLE_TICKS, 2))
        if whole_record:
            self._loop_record = (
                BundledPublisher(
                    session, keys.state, RobotState, RECORD_BUNDLE_TICKS, next(phases)
                ),
                BundledPublisher(
                    session, keys.command, TorqueCommand, RECORD_BUNDLE_TICKS, next(phases)
                ),
            )
        self._truth = SimTruthPublisher(session, keys, phases)
        self._session = session

    def _run(self) -> None:
        """The robot's ticks; the clients' messages answered between them."""
        command: RobotCommand | None = None
        answered = True
        next_ns = time.perf_counter_ns()
        while self._running():
            state, modes = self._tick(command)
            self._send(state, modes)
            if self._arm is not None:  # the record is of the ticks a client sees
                if self._loop_record is not None:
                    self._loop_record[0].put(state)
                if self._truth is not None:
                    self._truth.put(truth_of(self._backend))
            if self._lockstep_motion():
                patience = _LOCKSTEP_PATIENCE_NS if answered else CONTROL_PERIOD_NS
                command = self._serve_until(time.perf_counter_ns() + patience, awaiting=True)
                answered = command is not None
                next_ns = time.perf_counter_ns()
                continue
            scheduled_ns = next_ns + CONTROL_PERIOD_NS
            next_ns = unstalled(scheduled_ns, CONTROL_PERIOD_NS)
            if self._arm is not None and next_ns != scheduled_ns:
                self._arm.slips += 1
            self._serve_until(next_ns, awaiting=False)
            sleep_until(next_ns)
            command = self._newest_command()

    def _send(self, state: RobotState, modes: Modes) -> None:
        """The tick's state to the robot's client, then the replies whose effect it shows (a
        client that reads a state after one sees it); the hand's part of the tick."""
        arm = self._arm
        if arm is not None:
            try:
                arm.udp.sendto(self._packer.pack(state, modes), arm.target)
                for reply in self._after_state:
                    arm.conn.sendall(reply)
            except OSError as exc:
                self._drop_arm(exc)
        self._after_state.clear()
        if self._hand is not None:
            try:
                self._hand.on_tick(state.seq, state.time)
            except OSError as exc:
                self._drop_hand(exc)

    def _lockstep_motion(self) -> bool:
        return (
            self._config.mode is TimingMode.LOCKSTEP
            and self._motion is not None
            and self._motion.running
        )

    def _serve_until(self, deadline_ns: int, *, awaiting: bool) -> RobotCommand | None:
        """Answer the clients until deadline_ns. Awaiting (lock-step), return as soon as the
        command answering the state last sent comes, or the motion ends."""
        self._expire_pending()
        while (wait := deadline_ns - time.perf_counter_ns()) > 0:
            readable, _, _ = select.select(self._watched(awaiting), [], [], wait / 1e9)
            if not readable:
                break
            for sock in readable:
                command = self._on_readable(sock)
                if command is not None:
                    return command
            if awaiting and not self._lockstep_motion():
                break
        return None

    def _watched(self, awaiting: bool) -> list[socket.socket]:
        sockets = [pending.conn for pending in self._pending]
        taken = {pending.port for pending in self._pending}
        taken |= {ROBOT_PORT} if self._arm is not None else set()
        taken |= {HAND_PORT} if self._hand is not None else set()
        sockets += [listener for listener, port in self._listeners.items() if port not in taken]
        if self._arm is not None:
            sockets.append(self._arm.conn)
            if awaiting:
                sockets.append(self._arm.udp)
        if self._hand is not None:
            sockets.append(self._hand.conn)
        return sockets

    def _on_readable(self, sock: socket.socket) -> RobotCommand | None:
        """Serve one readable socket; the awaited command if it was the one that came."""
        arm, hand = self._arm, self._hand
        if sock in self._listeners:
            conn, _ = sock.accept()
            conn.settimeout(_CLIENT_TIMEOUT_S)
            deadline_ns = time.perf_counter_ns() + int(_CLIENT_TIMEOUT_S * 1e9)
            self._pending.append(_Pending(conn, self._listeners[sock], deadline_ns))
        elif pending := next((p for p in self._pending if p.conn is sock), None):
            self._pending.remove(pending)
            self._connect(pending)
        elif arm is not None and sock is arm.conn:
            try:
                header, payload = receive_message(arm.conn, HEADER, Command)
                if (answer := self._answer(header, payload)) is not None:
                    arm.conn.sendall(answer)
            except (WireError, OSError) as exc:
                self._drop_arm(exc)
        elif arm is not None and sock is arm.udp:
            return self._newest_command()
        elif hand is not None and sock is hand.conn:
            try:
                hand.answer(*receive_message(hand.conn, HAND_HEADER, HandCommand))
            except (WireError, OSError) as exc:
                self._drop_hand(exc)
        return None

    def _expire_pending(self) -> None:
        """A connection that sent no Connect in time is hung up on, as the robot does."""
        now_ns = time.perf_counter_ns()
        for pending in [p for p in self._pending if p.deadline_ns < now_ns]:
            self._pending.remove(pending)
            notice(
                f"the client's connection ended: TimeoutError: no Connect in {_CLIENT_TIMEOUT_S} s"
            )
            pending.conn.close()

    def _connect(self, pending: _Pending) -> None:
        """The client's Connect: a compatible one makes it the port's client."""
        conn = pending.conn
        robot = pending.port == ROBOT_PORT
        try:
            peer = conn.getpeername()[0]
            if robot:
                udp_port = handshake(
                    conn,
                    HEADER,
                    Command,
                    LIBRARY_VERSION,
                    lambda id_, status: response(Command.CONNECT, id_, status, _VERSION),
                )
            else:
                udp_port = handshake(
                    conn,
                    HAND_HEADER,
                    HandCommand,
                    HAND_VERSION,
                    lambda id_, status: hand_response(
                        HandCommand.CONNECT, id_, status, _HAND_VERSION
                    ),
                )
        except (WireError, OSError) as exc:
            notice(f"the client's connection ended: {type(exc).__name__}: {exc}")
            conn.close()
            return
        if udp_port is None:
            conn.close()
            return
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        udp.bind((self._config.address, 0))
        udp.setblocking(False)
        if robot:
            self._arm = _ArmClient(conn, udp, (peer, udp_port))
        else:
            self._hand = HandSession(self._backend.hand, conn, udp, (peer, udp_port))

    def _drop_arm(self, reason: Exception | None) -> None:
        """The robot's client is gone (reason: why, None at the server's end). In a motion,
        the motion is lost, as on FCI."""
        arm = self._arm
        if arm is None:
            return
        self._arm = None
        if reason is not None:
            notice(f"the client's connection ended: {type(reason).__name__}: {reason}")
        if arm.slips:
            notice(f"{arm.slips} ticks slipped by the robot's own stalls (not lost packets)")
        if self._motion is not None:
            self._backend.end_motion(lost=True)
            self._motion = None
        self._after_state.clear()
        arm.conn.close()
        arm.udp.close()
        self._flush_record()  # the record of a client's session is whole when it leaves

    def _flush_record(self) -> None:
        for publisher in (*(self._loop_record or ()), self._truth):
            if publisher is not None:
                publisher.flush()

    def _drop_hand(self, reason: Exception | None) -> None:
        hand = self._hand
        if hand is None:
            return
        self._hand = None
        if reason is not None:
            notice(f"the hand's client left: {type(reason).__name__}: {reason}")
        hand.close()

    def _newest_command(self) -> RobotCommand | None:
        """The newest UDP command answering the state last sent, if one came; the others are
        late (a lost packet for the robot) or malformed (counted, told once)."""
        if self._arm is None:
            return None
        udp = self._arm.udp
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
                    notice(f"ignored a command: {exc} (each such is a lost packet)")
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
            notice(f"refused a command: {refusal.error}: {refusal.detail}")
        elif torque is not None and self._loop_record is not None:
            self._loop_record[1].put(torque)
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
            notice(f"a Move refused: {why}")
            return response(Command.MOVE, command_id, _MOVE_NOT_POSSIBLE)
        if self._backend.state.mode is RobotMode.REFLEX:
            notice("a Move refused: the robot is in a reflex (automatic_error_recovery first)")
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

    def _answer(self, header: Header[Command], payload: bytes) -> bytes | None:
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
                notice(f"automatic error recovery refused: {exc}")
                return response(command, command_id, _NOT_POSSIBLE)
            self._backend.end_motion(lost=False)  # recovered to idle: no motion runs
            self._after_state.append(response(command, command_id, _SUCCESS))
            return None
        if command in _REPORTED_SETTERS:
            values = _doubles(payload, _REPORTED_SETTERS[command], command.name)
            if not np.isfinite(values).all():
                return response(command, command_id, _INVALID_ARGUMENT)
            notice(f"{command.name} accepted (reported, not emulated): {values.tolist()}")
            return response(command, command_id, _SUCCESS)
        if command is Command.MOVE:
            return self._start_motion(command_id, payload)
        if command is Command.STOP_MOVE:
            self._stop_motion(command_id)
            return None
        if command is Command.CONNECT:
            raise WireError("a second Connect on one connection")
        notice(f"{command.name} is not served; answered 'command not possible'")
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
            notice(f"SetCollisionBehavior refused: {exc}")
            return _INVALID_ARGUMENT
        if not (
            np.array_equal(lower_acc, lower_torque)
            and np.array_equal(upper_acc, upper_torque)
            and np.array_equal(lower_force_acc, lower_force)
            and np.array_equal(upper_force_acc, upper_force)
        ):
            notice("SetCollisionBehavior: the acceleration phase's thresholds are not emulated")
        return _SUCCESS


def main(config: FciWireConfig) -> int:
    """Serve until the deadline, SIGINT or SIGTERM; the exit code."""
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # a stop as Ctrl-C: clean
    try:
        FciWireServer(config).serve()
    except KeyboardInterrupt:
        return 0
    except OSError as exc:
        notice(f"cannot serve at {config.address} (ports {ROBOT_PORT}, {HAND_PORT}): {exc}")
        return 1
    return 0
