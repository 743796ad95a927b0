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

import zenoh

from tankguard.backends.sim import SimBackend
from tankguard.protocol.errors import ConfigError
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.messages import RobotState
from tankguard.protocol.robot import CONTROL_PERIOD_NS
from tankguard.protocol.transport import Role, TransportConfig, open_session
from tankguard.protocol.validation import choice, number, reraised, string
from tankguard.services.errors import ServiceConfigError
from tankguard.services.fci_wire.arm import ArmService
from tankguard.services.fci_wire.connection import (
    SERVICE,
    PortProtocol,
    handshake,
    notice,
    receive_message,
)
from tankguard.services.fci_wire.hand import HandSession
from tankguard.services.fci_wire.hand_packets import (
    HAND_HEADER,
    HAND_PORT,
    HAND_VERSION,
    HandCommand,
    hand_response,
)
from tankguard.services.fci_wire.model_urdf import hand_end_effector
from tankguard.services.fci_wire.packets import (
    HEADER,
    LIBRARY_VERSION,
    ROBOT_PORT,
    Command,
    Modes,
    RobotCommand,
    StatePacker,
    WireError,
    response,
    robot_command,
)
from tankguard.services.run_record import RunRecord, SimTruthPublisher, truth_of
from tankguard.services.timing import TimingMode, fine_timer_slack, sleep_until, unstalled
from tankguard.sim_robot.config import SimConfig

__all__ = ["FciWireConfig", "FciWireServer", "main"]

_VERSION: Final = struct.pack("<H", LIBRARY_VERSION)  # the robot's, in its Connect reply
_HAND_VERSION: Final = struct.pack("<H", HAND_VERSION)
_PROTOCOLS: Final = {
    ROBOT_PORT: PortProtocol(
        HEADER,
        Command,
        LIBRARY_VERSION,
        lambda command_id, status: response(Command.CONNECT, command_id, status, _VERSION),
    ),
    HAND_PORT: PortProtocol(
        HAND_HEADER,
        HandCommand,
        HAND_VERSION,
        lambda command_id, status: hand_response(
            HandCommand.CONNECT, command_id, status, _HAND_VERSION
        ),
    ),
}
_CLIENT_TIMEOUT_S: Final = 1.0  # a Connect, and a message begun, must come within this
_MAX_DATAGRAM: Final = 2048
_LOCKSTEP_PATIENCE_NS: Final = 200_000_000  # lock-step's wait for a command after an answered one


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


def _ended(what: str, reason: BaseException) -> None:
    notice(f"{what} ended: {type(reason).__name__}: {reason}")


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
        self._robot = ArmService(self._backend)
        self._packer = StatePacker(hand_end_effector())
        self._malformed = 0  # UDP commands that were not RobotCommands
        self._arm: _ArmClient | None = None
        self._hand: HandSession | None = None
        self._pending: list[_Pending] = []
        self._listeners: dict[socket.socket, int] = {}
        self._record: RunRecord | None = None  # the whole record (listen)
        self._truth: SimTruthPublisher | None = None  # the sim's truth (connect, or the record's)
        self._session: zenoh.Session | None = None
        self._token: zenoh.LivelinessToken | None = None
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
        # Alive as every service is, for `tankguard up` to wait on.
        self._token = session.liveliness().declare_token(keys.alive(SERVICE))
        if whole_record:
            self._record = RunRecord(session, keys, truth=True)
            self._truth = self._record.truth
        else:
            self._truth = SimTruthPublisher(session, keys)
        self._session = session

    def _run(self) -> None:
        """The robot's ticks; the clients' messages answered between them."""
        command: RobotCommand | None = None
        answered = True
        next_ns = time.perf_counter_ns()
        while self._running():
            state, modes, applied = self._robot.tick(command)
            self._send(state, modes)
            if self._arm is not None:  # the record is of the ticks a client sees
                if self._record is not None:
                    self._record.states.put(state)
                    if applied is not None:
                        self._record.commands.put(applied)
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
        arm, replies = self._arm, self._robot.replies_due()
        if arm is not None:
            try:
                arm.udp.sendto(self._packer.pack(state, modes), arm.target)
                for reply in replies:
                    arm.conn.sendall(reply)
            except OSError as exc:
                self._drop_arm(exc)
        if self._hand is not None:
            try:
                self._hand.on_tick(state.seq, state.time)
            except OSError as exc:
                self._drop_hand(exc)

    def _lockstep_motion(self) -> bool:
        return self._config.mode is TimingMode.LOCKSTEP and self._robot.running()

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
                if (answer := self._robot.answer(header, payload)) is not None:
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
            _ended("the client's connection", TimeoutError(f"no Connect in {_CLIENT_TIMEOUT_S} s"))
            pending.conn.close()

    def _connect(self, pending: _Pending) -> None:
        """The client's Connect: a compatible one makes it the port's client."""
        conn = pending.conn
        try:
            peer = conn.getpeername()[0]
            udp_port = handshake(conn, _PROTOCOLS[pending.port])
        except (WireError, OSError) as exc:
            _ended("the client's connection", exc)
            conn.close()
            return
        if udp_port is None:
            conn.close()
            return
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        udp.bind((self._config.address, 0))
        udp.setblocking(False)
        if pending.port == ROBOT_PORT:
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
            _ended("the client's connection", reason)
        if arm.slips:
            notice(f"{arm.slips} ticks slipped by the robot's own stalls (not lost packets)")
        self._robot.client_gone()
        arm.conn.close()
        arm.udp.close()
        self._flush_record()  # the record of a client's session is whole when it leaves

    def _flush_record(self) -> None:
        if self._record is not None:
            self._record.flush()
        elif self._truth is not None:
            self._truth.flush()

    def _drop_hand(self, reason: Exception | None) -> None:
        hand = self._hand
        if hand is None:
            return
        self._hand = None
        if reason is not None:
            _ended("the hand client's connection", reason)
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
