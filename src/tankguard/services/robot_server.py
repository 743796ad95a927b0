"""The robot-server: the FCI of an emulated or a real Panda over zenoh.

Lock-step (the sim's default): state k is published, and the robot steps only once the command
answering k has arrived; deterministic and faster than real time. Real time: a 1 ms wall-clock
period; a command that has not arrived by the next tick is a lost packet, exactly as FCI treats
it. A real robot (a RobotClock backend) keeps the time itself: each command is awaited until
its deadline after the state, then the robot steps, holding the last torque if it was late.
Malformed, mistyped and stale commands are refused with a CommandError and never applied.

Only the controller that holds the robot's lease (services.ownership) may command it or call its
queries; anyone else's are refused with NotOwnerError, published as a CommandError. A new lease
starts a motion and, in lock-step, the current state is published again for its holder; a lease
that ends with its holder's token (a killed controller) is a communication_constraints_violation
at once, a released one a safe stop. While nobody holds the robot its ticks are not counted
against any controller: in lock-step it waits, in real time it keeps its clock and holds still.

The loop runs on the keys under ``@loop`` (protocol.keys), which only the controller hears. The
recorder has the loop from the server: the states it sent and the lease holder's commands it
received (stale ones too), bytes unchanged, ten ticks a Bundle on ``state`` and ``command``.
"""

from __future__ import annotations

import contextlib
import json
import secrets
import sys
import threading
import time
from array import array
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final, NamedTuple

import numpy as np
import zenoh

from tankguard.backends.errors import FciError
from tankguard.backends.fci.config import FciConfig, RealtimeConfig
from tankguard.backends.kind import BackendKind
from tankguard.backends.seam import GroundTruthSource, RobotBackend, RobotClock
from tankguard.backends.sim import SimBackend
from tankguard.protocol.codec import decode, encode, typename_of
from tankguard.protocol.errors import ConfigError, DecodeError
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, validate_robot_name
from tankguard.protocol.messages import (
    CollisionBehavior,
    CommandError,
    LeaseReply,
    LeaseRequest,
    RobotMode,
    RobotState,
    TorqueCommand,
)
from tankguard.protocol.robot import CONTROL_PERIOD_NS
from tankguard.protocol.transport import (
    Role,
    TransportConfig,
    TypedPublisher,
    typename_from_encoding,
)
from tankguard.protocol.validation import integer, path, reraised, string
from tankguard.services.errors import LeaseError, ServiceConfigError, ServiceError
from tankguard.services.gripper_server import GripperServer
from tankguard.services.ownership import Ownership
from tankguard.services.queries import (
    answer,
    attachment_bytes,
    reply,
    reply_error,
    request_bytes,
)
from tankguard.services.run_record import RunRecord, truth_of
from tankguard.services.runtime import ServiceRuntime, await_tokens
from tankguard.services.timing import TimingMode, fine_timer_slack, sleep_until, unstalled
from tankguard.sim_robot.config import SimConfig

__all__ = [
    "BACKENDS",
    "Backend",
    "RobotServer",
    "RobotServerConfig",
    "main",
]

SERVICE = "robot-server"
_TORQUE_COMMAND: Final = typename_of(TorqueCommand)
_IDLE_NOTICE_TICKS: Final = 5000  # robot ticks (5 s) without a command on time: say so
_GRIPPER_STATE_EVERY: Final = 10  # ticks: GripperState at 100 Hz
# How often a clocked loop looks for its command: a fraction of its deadline, and a sleep,
# not a spin, for the controller may share this CPU (see sleep_until).
_COMMAND_POLL_NS: Final = 20_000
# Lock-step with a robot's clock (an emulated one that waits): how long a command is awaited,
# under fci-server's own 200 ms wait.
_CLOCKED_LOCKSTEP_WAIT_NS: Final = 100_000_000
_LOOP_END_WAIT_S: Final = 2.0  # on a signal, for the loop to end its tick (a tick: <= 1 ms)


@dataclass(frozen=True)
class RobotServerConfig:
    """The robot-server's settings.

    robot: which robot, a name of BACKENDS: "sim" (the emulated one) or "fci" (a real one
        through pylibfranka, at fci.robot_ip).
    robot_name: the robot's name in the key space (tankguard/<robot_name>/...).
    mode: a TimingMode the robot allows; None: its first (the sim: lockstep, fci: realtime).
    ticks: commands to apply before the server ends the run (None: run until stopped).
    await_services: liveliness tokens to wait for before the first state is published, so
        that no subscriber misses tick 0.
    stats_file: where to write timing figures (JSON) at the end, if given.
    """

    robot: BackendKind = BackendKind.SIM
    robot_name: str = DEFAULT_ROBOT_NAME
    mode: TimingMode | None = None
    ticks: int | None = None
    await_services: tuple[str, ...] = ("controller",)
    stats_file: Path | None = None
    sim: SimConfig = field(default_factory=SimConfig)
    fci: FciConfig = field(default_factory=FciConfig)
    transport: TransportConfig = field(default_factory=lambda: TransportConfig(role=Role.HUB))

    def __post_init__(self) -> None:
        # TOML and flags give strings and lists; the fields hold enums, tuples and paths.
        try:
            object.__setattr__(self, "robot", BackendKind(self.robot))
        except ValueError:
            raise ServiceConfigError(
                f"robot_server.robot {self.robot!r} is not known: valid are "
                f"{[kind.value for kind in BackendKind]}"
                " (the robot's name in the key space is robot_name)"
            ) from None
        modes = BACKENDS[self.robot].modes
        try:
            mode = modes[0] if self.mode is None else TimingMode(self.mode)
        except ValueError:
            mode = None
        if mode not in modes:
            raise ServiceConfigError(
                f"robot_server.mode {self.mode!r} is not valid with robot {self.robot.value!r}: "
                f"use one of {[m.value for m in modes]}"
            )
        object.__setattr__(self, "mode", mode)
        if (
            self.robot is BackendKind.FCI
            and mode is TimingMode.LOCKSTEP
            and self.fci.realtime is not RealtimeConfig.IGNORE
        ):
            raise ServiceConfigError(
                "robot_server.mode 'lockstep' with robot 'fci' is for an emulated robot that "
                "waits for each command (tankguard fci-server --mode lockstep): a real one keeps "
                "its clock and counts the wait as lost packets. Set [robot_server.fci] realtime "
                "= 'ignore' to say the robot is emulated"
            )
        if self.ticks is not None:
            with reraised(ServiceConfigError.from_validation):
                integer("robot_server.ticks", self.ticks, minimum=1)
        services = self.await_services
        if isinstance(services, str) or not all(isinstance(s, str) for s in services):
            raise ServiceConfigError(
                f"robot_server.await_services must be a list of service names, got {services!r}"
            )
        object.__setattr__(self, "await_services", tuple(s for s in services if s))
        with reraised(ServiceConfigError.from_validation):
            string("robot_server.robot_name", self.robot_name)
            if self.stats_file is not None:
                object.__setattr__(self, "stats_file", path("robot_server.stats", self.stats_file))


class Backend(NamedTuple):
    """A plant the robot-server can drive: how to open it, and the timing modes it allows
    (the first is its default)."""

    open: Callable[[RobotServerConfig], RobotBackend]
    modes: tuple[TimingMode, ...]


def _open_fci(config: RobotServerConfig) -> RobotBackend:
    try:
        from tankguard.backends.fci import robot as fci_backend  # noqa: PLC0415 - pylibfranka is optional
    except ModuleNotFoundError as exc:
        if exc.name != "pylibfranka":
            raise
        raise FciError(
            "robot 'fci' needs pylibfranka, which is not installed: pip install 'tankguard[fci]'"
        ) from None
    return fci_backend.open_fci(config.fci)


# The plants a robot-server can drive, by name. A real robot keeps its own 1 kHz clock, so it
# cannot wait in lock-step; fci's lock-step is for an emulated robot that waits too
# (`tankguard fci-server --mode lockstep`), which RobotServerConfig checks as far as it can.
BACKENDS: dict[BackendKind, Backend] = {
    BackendKind.SIM: Backend(
        lambda config: SimBackend(config.sim), (TimingMode.LOCKSTEP, TimingMode.REALTIME)
    ),
    BackendKind.FCI: Backend(_open_fci, (TimingMode.REALTIME, TimingMode.LOCKSTEP)),
}


class _Stats:
    """Per-run timing: round trips (lock-step, and the on-time ones of a robot's clock),
    commands on time (real time), overruns."""

    def __init__(self) -> None:
        self.rtt_ns = array("q")
        self.ticks = 0
        self.unowned = 0  # ticks of a robot's clock while nobody held it: nobody's lost packets
        self.on_time = 0
        self.overruns = 0
        self.slips = 0  # ticks whose deadline the robot moved because its own tick ran late
        self.slip_ns = 0
        self.reflexes = 0  # motions ended by the robot's reflex (a collision, lost commands...)
        self._mode: int = RobotMode.IDLE
        self.started_ns = time.perf_counter_ns()

    def saw(self, state: RobotState) -> None:
        """Count a reflex when the robot enters it."""
        mode = state.robot_mode
        if mode != self._mode:
            self.reflexes += mode == RobotMode.REFLEX
            self._mode = mode

    @property
    def late(self) -> int:
        """Ticks whose command did not arrive in time (the last torque was held)."""
        return self.ticks - self.on_time

    def summary(self, mode: TimingMode | None) -> dict[str, object]:
        elapsed = max(time.perf_counter_ns() - self.started_ns, 1)
        rtt = np.frombuffer(self.rtt_ns, dtype=np.int64) / 1e3 if len(self.rtt_ns) else None
        return {
            "mode": str(mode),
            "ticks": self.ticks,
            "ticks_per_s": self.ticks / (elapsed / 1e9),
            "on_time_fraction": self.on_time / self.ticks if self.ticks else 0.0,
            "late_commands": self.late,
            "overruns": self.overruns,
            "slips": self.slips,
            "slip_ms": self.slip_ns / 1e6,
            "reflexes": self.reflexes,
            "unowned_ticks": self.unowned,
            "rtt_p50_us": float(np.percentile(rtt, 50)) if rtt is not None else None,
            "rtt_p99_us": float(np.percentile(rtt, 99)) if rtt is not None else None,
        }


class RobotServer:
    """Publishes states, applies commands, answers the FCI queries."""

    def __init__(
        self, runtime: ServiceRuntime, backend: RobotBackend, config: RobotServerConfig
    ) -> None:
        self._runtime = runtime
        self._backend = backend
        self._config = config
        self._lock = threading.Lock()  # queries act between ticks, never inside one
        self.stats = _Stats()
        self._refusals: dict[str, int] = {}
        self._state_sent_ns = time.perf_counter_ns()  # when the last state was put
        self._ownership = Ownership()
        self._loop_ended = threading.Event()  # run() has returned: the record is the main's
        # The loop's own wake-up (a lease began or ended while it waits for a command): a
        # session-local sample on the command key that carries this instead of a lease.
        self._wake = secrets.token_bytes(16)
        session, keys = runtime.session, runtime.keys
        self._commands = session.declare_subscriber(
            keys.loop_command, zenoh.handlers.FifoChannel(4096)
        )
        self._states = TypedPublisher(session, keys.loop_state, RobotState, realtime=True)
        self._errors = TypedPublisher(session, keys.command_error, CommandError, realtime=False)
        # The loop's record and the sim's truth, bundled for the recorder (run_record).
        self._truth_source = backend if isinstance(backend, GroundTruthSource) else None
        self._record = RunRecord(session, keys, truth=self._truth_source is not None)
        hand = backend.hand
        self._gripper = (
            GripperServer(
                session, keys, hand, self._lock, _GRIPPER_STATE_EVERY, self._refused_query
            )
            if hand is not None
            else None
        )
        self._lease_tokens = session.liveliness().declare_subscriber(
            f"{keys.lease_prefix}/*", self._on_lease_token, history=True
        )
        self._queryables = [
            session.declare_queryable(keys.claim, self._on_claim),
            session.declare_queryable(keys.release, self._on_release),
            session.declare_queryable(keys.set_collision_behavior, self._on_collision_behavior),
            session.declare_queryable(keys.automatic_error_recovery, self._on_error_recovery),
        ]

    # --- the lease (zenoh threads) -----------------------------------------------------------

    def _wake_loop(self) -> None:
        # When the session is closing there is no loop left to wake.
        with contextlib.suppress(zenoh.ZError, ServiceError):
            self._runtime.session.put(
                self._runtime.keys.loop_command,
                b"",
                attachment=self._wake,
                allowed_destination=zenoh.Locality.SESSION_LOCAL,
            )

    def _on_lease_token(self, sample: zenoh.Sample) -> None:
        holder = str(sample.key_expr).rsplit("/", 1)[-1]
        if sample.kind == zenoh.SampleKind.PUT:
            self._ownership.token_appeared(holder)
        elif self._ownership.token_vanished(holder):
            self._wake_loop()

    def _on_claim(self, query: zenoh.Query) -> None:
        try:
            holder = validate_robot_name(decode(request_bytes(query), LeaseRequest).holder)
            lease = self._ownership.claim(holder)
        except (DecodeError, ConfigError, LeaseError) as exc:
            reply(query, LeaseReply(success=False, error=reply_error(exc)))
            return
        self._wake_loop()
        reply(query, LeaseReply(success=True, lease=lease.secret.hex()))

    def _on_release(self, query: zenoh.Query) -> None:
        if self._refused_query(query):
            return
        try:
            self._ownership.release(attachment_bytes(query))
        except LeaseError as exc:  # the lease ended between the check and the release
            answer(query, False, reply_error(exc))
            return
        self._wake_loop()
        answer(query, True)

    def _refused_query(self, query: zenoh.Query) -> bool:
        """True, once answered and published, when a query does not carry the lease."""
        if self._ownership.owns(attachment_bytes(query)):
            return False
        key = str(query.key_expr).removeprefix(self._runtime.keys.all.removesuffix("**"))
        detail = f"{key} without the lease: {self._ownership.refusal()}"
        self._refuse(self._backend.state.seq, "NotOwnerError", detail)
        answer(query, False, f"NotOwnerError: {detail}")
        return True

    # --- queries (zenoh threads) -------------------------------------------------------------

    def _on_collision_behavior(self, query: zenoh.Query) -> None:
        if self._refused_query(query):
            return
        try:
            behavior = decode(request_bytes(query), CollisionBehavior)
            with self._lock:
                self._backend.set_collision_behavior(behavior)
        except (DecodeError, ValueError, ServiceError) as exc:
            answer(query, False, reply_error(exc))
            return
        answer(query, True)

    def _on_error_recovery(self, query: zenoh.Query) -> None:
        if self._refused_query(query):
            return
        try:
            with self._lock:
                self._backend.automatic_error_recovery()
        except ServiceError as exc:
            answer(query, False, reply_error(exc))
            return
        answer(query, True)

    # --- the loop ----------------------------------------------------------------------------

    def _refuse(self, seq: int, error: str, detail: str) -> None:
        message = CommandError(seq=seq, time=self._backend.state.time, error=error, detail=detail)
        self._errors.put(message)
        count = self._refusals[error] = self._refusals.get(error, 0) + 1
        if str(count).strip("0") == "1":  # the 1st, 10th, 100th...: every one is published
            print(
                f"{SERVICE}: refused command #{count} of this kind: {error}: {detail}",
                file=sys.stderr,
                flush=True,
            )

    def _accept(self, sample: zenoh.Sample, expected_seq: int) -> TorqueCommand | None:
        """The command if it is the lease holder's TorqueCommand for this tick; otherwise
        refuse it (the loop's own wake-up silently), None."""
        secret = attachment_bytes(sample)
        if not self._ownership.owns(secret):
            if secret != self._wake:
                self._refuse(
                    expected_seq,
                    "NotOwnerError",
                    f"a command without the lease: {self._ownership.refusal()}",
                )
            return None
        typename = typename_from_encoding(sample.encoding)
        if typename is not None and typename != _TORQUE_COMMAND:
            self._refuse(
                expected_seq,
                "WrongMessageTypeError",
                f"a {typename} on the command key; expected {_TORQUE_COMMAND}",
            )
            return None
        payload = sample.payload.to_bytes()
        try:
            command = decode(payload, TorqueCommand)
        except DecodeError as exc:
            self._refuse(expected_seq, "DecodeError", str(exc))
            return None
        self._record.commands.put_encoded(payload)
        if command.seq != expected_seq:
            self._refuse(
                command.seq,
                "StaleCommandError",
                f"command answers tick {command.seq}, the robot is at tick {expected_seq}",
            )
            return None
        return command

    def _step(self, command: TorqueCommand | None) -> RobotState:
        with self._lock:
            state, refusal = self._backend.step(command)
            if self._gripper is not None:
                self._gripper.on_tick(state.seq, state.time)
        if refusal is not None:
            self._refuse(state.seq - 1, refusal.error, refusal.detail)
        self.stats.saw(state)
        self._publish(state)
        return state

    def _put_state(self, state: RobotState) -> None:
        """Publish a state and note when (the lock-step round trip starts there), then keep it
        for the record."""
        payload = encode(state)
        self._states.put_raw(payload)
        self._state_sent_ns = time.perf_counter_ns()
        self._record.states.put_encoded(payload)

    def _publish(self, state: RobotState) -> None:
        """The state first (the controller waits for it), then the sim's truth of that tick."""
        self._put_state(state)
        source, publisher = self._truth_source, self._record.truth
        if source is None or publisher is None:
            return
        with self._lock:
            truth = truth_of(source)
        publisher.put(truth)

    def _await_services(self) -> None:
        runtime = self._runtime
        await_tokens(
            runtime.session,
            runtime.keys.alive_prefix,
            set(self._config.await_services),
            keep_waiting=lambda: not runtime.stop.is_set(),
        )

    def _done(self) -> bool:
        ticks = self._config.ticks
        return self._runtime.stop.is_set() or (ticks is not None and self.stats.ticks >= ticks)

    def _lease_changes(self, state: RobotState, *, step_on_end: bool) -> tuple[RobotState, bool]:
        """React to the leases begun or ended since the last look: the state after, and
        whether a new holder now waits for its first tick. step_on_end: the robot's clock is
        stopped (lock-step, or waiting for a first command), so one tick without a command
        shows the robot's reaction to a lost controller."""
        granted = False
        for event in self._ownership.take_events():
            holder = event.lease.holder
            with self._lock:
                if event.ended:
                    self._backend.end_motion(lost=event.lost)
                else:
                    self._backend.begin_motion()
            how = "vanished" if event.lost else "released the robot"
            print(
                f"{SERVICE}: {holder} {how if event.ended else 'holds the robot'}",
                file=sys.stderr,
                flush=True,
            )
            granted = not event.ended
            if event.ended and step_on_end:
                state = self._step(None)
        if granted:
            with self._lock:
                state = self._backend.state
        return state, granted

    def run(self) -> None:
        """Wait for the awaited services, then tick until done or stopped."""
        try:
            self._run()
        finally:
            self._loop_ended.set()

    def stop(self) -> None:
        """On a signal, while the session is still open: wake the loop, let it end its tick,
        then send the record still bundling (after the session closes it could not be)."""
        self._wake_loop()
        if self._loop_ended.wait(_LOOP_END_WAIT_S):
            self._flush_record()
        else:
            print(
                f"{SERVICE}: the loop did not end within {_LOOP_END_WAIT_S:.0f} s of the signal; "
                "the record of its last ticks is not sent",
                file=sys.stderr,
                flush=True,
            )

    def _flush_record(self) -> None:
        with contextlib.suppress(zenoh.ZError):  # a session closed under it
            self._record.flush()

    def _run(self) -> None:
        self._runtime.announce_alive()
        self._await_services()
        if self._runtime.stop.is_set():
            return
        with self._lock:
            first = self._backend.state
        self.stats = _Stats()
        if self._ownership.pending:  # a controller claimed the robot before tick 0
            first, _ = self._lease_changes(first, step_on_end=True)
        self._publish(first)
        if isinstance(self._backend, RobotClock):
            self._run_clocked(first, self._backend)
        elif self._config.mode is TimingMode.LOCKSTEP:
            self._run_lockstep(first)
        else:
            self._run_realtime(first)

    def _next_command(self, state: RobotState) -> tuple[TorqueCommand | None, RobotState]:
        """Block for the holder's command answering the state, reacting to lease changes
        meanwhile (a new holder gets the current state again); None when one was refused."""
        sample = self._commands.handler.recv()
        if self._ownership.pending:
            state, granted = self._lease_changes(state, step_on_end=True)
            if granted:
                self._put_state(state)
        return self._accept(sample, state.seq), state

    def _run_lockstep(self, state: RobotState) -> None:
        while not self._done():
            command, state = self._next_command(state)
            if command is None:
                continue
            # From the state's put: the truth published after it is part of the round trip.
            self.stats.rtt_ns.append(time.perf_counter_ns() - self._state_sent_ns)
            self.stats.ticks += 1
            self.stats.on_time += 1
            if self._done():
                return  # the last command is counted; nobody would see the state it makes
            state = self._step(command)

    def _first_command(self, state: RobotState) -> RobotState:
        """As on FCI, a motion starts with its controller's first command: its start-up
        (imports, first-call costs) is not a lost packet. The clock waits for it."""
        while not self._done():
            command, state = self._next_command(state)
            if command is not None:
                self.stats.ticks += 1
                self.stats.on_time += 1
                return self._step(command)
        return state

    def _run_realtime(self, state: RobotState) -> None:
        fine_timer_slack()
        state = self._first_command(state)
        poll = self._commands.handler.try_recv
        next_ns = time.perf_counter_ns() + CONTROL_PERIOD_NS
        while not self._done():
            sleep_until(next_ns)
            if time.perf_counter_ns() - next_ns > CONTROL_PERIOD_NS // 2:
                self.stats.overruns += 1
            command: TorqueCommand | None = None
            while (sample := poll()) is not None:
                command = self._accept(sample, state.seq) or command
            if self._ownership.pending:
                state, granted = self._lease_changes(state, step_on_end=False)
                if granted:
                    self._put_state(state)
                    state = self._first_command(state)
                    next_ns = time.perf_counter_ns() + CONTROL_PERIOD_NS
                    continue
            if self._ownership.holder is None:
                self.stats.unowned += 1
            else:
                self.stats.ticks += 1
                self.stats.on_time += command is not None
            state = self._step(command)
            next_ns = self._next_deadline(next_ns + CONTROL_PERIOD_NS)

    def _next_deadline(self, scheduled_ns: int) -> int:
        """When the next tick is due (timing.unstalled), the robot's slips counted."""
        due = unstalled(scheduled_ns, CONTROL_PERIOD_NS)
        if due != scheduled_ns:
            self.stats.slips += 1
            self.stats.slip_ns += due - scheduled_ns
        return due

    def _await_command(self, seq: int, deadline_ns: int) -> TorqueCommand | None:
        """The command answering tick seq if it arrives by deadline_ns, else None."""
        poll = self._commands.handler.try_recv
        while True:
            sample = poll()
            if sample is not None:
                command = self._accept(sample, seq)
                if command is not None:
                    return command
                continue
            remaining = deadline_ns - time.perf_counter_ns()
            if remaining <= 0:
                return None
            time.sleep(min(remaining, _COMMAND_POLL_NS) / 1e9)

    def _run_clocked(self, state: RobotState, clock: RobotClock) -> None:
        """The robot's clock paces the loop: its step blocks until the robot's next state.

        Until a lease holder's first command the robot idles and its states keep coming;
        from then on, a command not there by the deadline is late and the last torque held.
        In lock-step (an emulated robot that waits too) the deadline is 100 ms.
        """
        fine_timer_slack()
        started = False
        idle = 0
        lockstep = self._config.mode is TimingMode.LOCKSTEP
        wait_ns = _CLOCKED_LOCKSTEP_WAIT_NS if lockstep else clock.command_deadline_ns
        try:
            while not self._done():
                sent_ns = time.perf_counter_ns()
                command = self._await_command(state.seq, sent_ns + wait_ns)
                if command is not None:
                    self.stats.rtt_ns.append(time.perf_counter_ns() - sent_ns)
                if self._ownership.pending:
                    state, _ = self._lease_changes(state, step_on_end=False)
                    started = False  # a new holder starts with its first command
                if started or command is not None:
                    started = True
                    self.stats.ticks += 1
                    self.stats.on_time += command is not None
                else:
                    idle += 1
                    if idle == _IDLE_NOTICE_TICKS:
                        self._notice_idle(clock)
                state = self._step(command)
        finally:
            with self._lock:
                clock.finish()

    @staticmethod
    def _notice_idle(clock: RobotClock) -> None:
        """Once: torque control has not started, and why that may be."""
        print(
            f"{SERVICE}: no command has answered a state within "
            f"{clock.command_deadline_ns // 1000} us in {_IDLE_NOTICE_TICKS // 1000} s: torque "
            "control waits for the first one on time (is the controller running? on a slow "
            "machine raise [robot_server.fci] command_deadline_us, at most 900)",
            file=sys.stderr,
            flush=True,
        )

    def close(self) -> None:
        """Send the record still bundling (once the loop has ended: it owns it till then);
        report late commands of a real-time run; write the stats file, if asked for."""
        if self._loop_ended.is_set():
            self._flush_record()
        if self._config.mode is TimingMode.REALTIME:
            print(
                f"{SERVICE}: {self.stats.ticks} ticks, {self.stats.late} late commands "
                f"(the last torque held), {self.stats.slips} ticks slipped "
                f"({self.stats.slip_ns / 1e6:.1f} ms) by the robot's own stalls",
                file=sys.stderr,
                flush=True,
            )
        if self._config.stats_file is not None:
            self._config.stats_file.write_text(
                json.dumps(self.stats.summary(self._config.mode), indent=2) + "\n", encoding="utf-8"
            )


def main(config: RobotServerConfig) -> int:
    """Run the robot-server until its ticks are spent or SIGINT/SIGTERM; the exit code."""
    backend = BACKENDS[config.robot].open(config)
    with ServiceRuntime(SERVICE, config.robot_name, config.transport) as runtime:
        server = RobotServer(runtime, backend, config)
        try:
            return runtime.run(server.run, before_close=server.stop)
        finally:
            server.close()
