"""The robot-server over real zenoh, with this test as its controller: FCI's answers to faults."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pytest
import zenoh

from tankguard.protocol.bundles import unbundle
from tankguard.protocol.codec import decode, encode
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import (
    Bundle,
    CollisionBehavior,
    CommandError,
    RobotMode,
    RobotState,
    ServiceReply,
    TorqueCommand,
)
from tankguard.protocol.transport import encoding_for
from tankguard.services.lease_client import RobotLease
from tests.support.stack import WAIT_S, client, receive, service

KEYS = RobotKeys("panda")
ZERO = np.zeros(7)


@dataclass
class FakeController:
    """The test plays the controller: it sees states and errors and sends what it likes."""

    lease: RobotLease
    states: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]]
    errors: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]]
    commands: zenoh.Publisher

    def send(self, seq: int, tau: np.ndarray = ZERO) -> None:
        command = encode(TorqueCommand(seq=seq, tau_d=tau))
        self.commands.put(command, attachment=self.lease.attachment)

    def state(self) -> RobotState:
        return receive(self.states, RobotState)

    def error(self) -> CommandError:
        return receive(self.errors, CommandError)

    def query(self, key: str, payload: bytes = b"") -> ServiceReply:
        return self.lease.query(key, payload, WAIT_S)


@pytest.fixture
def lockstep(endpoint: str) -> Iterator[FakeController]:
    with (
        service("robot-server", "--listen", endpoint, "--await", "controller"),
        client(endpoint) as session,
    ):
        states = session.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(4096))
        errors = session.declare_subscriber(KEYS.command_error, zenoh.handlers.FifoChannel(64))
        commands = session.declare_publisher(
            KEYS.loop_command, encoding=encoding_for(TorqueCommand)
        )
        with RobotLease(session, KEYS, "test") as lease:
            token = session.liveliness().declare_token(KEYS.alive("controller"))
            yield FakeController(lease, states, errors, commands)
            token.undeclare()


def test_malformed_mistyped_and_stale_commands_are_refused_and_not_applied(
    lockstep: FakeController,
) -> None:
    first = lockstep.state()
    assert first.seq == 0
    assert first.mode is RobotMode.MOVE

    lease = lockstep.lease.attachment
    lockstep.commands.put(b"\x00\x01\x00\x00random bytes", attachment=lease)
    assert lockstep.error().error == "DecodeError"
    lockstep.commands.put(encode(first), encoding=encoding_for(RobotState), attachment=lease)
    assert lockstep.error().error == "WrongMessageTypeError"
    lockstep.send(seq=41)
    stale = lockstep.error()
    assert (stale.error, stale.seq) == ("StaleCommandError", 41)

    # None of them moved the robot a tick: the next state answers the next valid command.
    lockstep.send(seq=0)
    second = lockstep.state()
    assert second.seq == 1
    assert second.mode is RobotMode.MOVE
    assert lockstep.states.handler.try_recv() is None


def _holds_in_order(seqs: list[int], run: list[int]) -> bool:
    return any(seqs[i : i + len(run)] == run for i in range(len(seqs) - len(run) + 1))


def test_the_record_holds_the_commands_the_robot_received_stale_ones_too(
    lockstep: FakeController, endpoint: str
) -> None:
    with client(endpoint) as session:
        record = session.declare_subscriber(KEYS.command, zenoh.handlers.FifoChannel(256))
        state = lockstep.state()
        # Tick until a bundle arrives: from then on the record's subscription has reached the
        # robot-server.
        while record.handler.try_recv() is None:
            assert state.seq < 5000, "no record of the commands arrived"
            lockstep.send(state.seq)
            state = lockstep.state()
        malformed = b"\x00\x01\x00\x00random bytes"
        lockstep.commands.put(malformed, attachment=lockstep.lease.attachment)
        assert lockstep.error().error == "DecodeError"
        lockstep.send(seq=state.seq + 40)
        assert lockstep.error().error == "StaleCommandError"
        sent = [state.seq + 40]
        for _ in range(20):
            lockstep.send(state.seq)
            sent.append(state.seq)
            state = lockstep.state()
        # Ten a bundle: all but the last nine are sent by now, in the order they arrived. What
        # did not decode is a CommandError only (decoding it here would fail the test).
        seqs: list[int] = []
        while not _holds_in_order(seqs, sent[:-9]):
            bundle = receive(record, Bundle)
            assert bundle.type_name == "tankguard_msgs/msg/TorqueCommand"
            seqs += [decode(data, TorqueCommand).seq for _, data in unbundle(bundle)]


def test_a_nan_command_stops_the_robot_safely_until_recovery(lockstep: FakeController) -> None:
    state = lockstep.state()
    lockstep.send(state.seq, np.array([0.0, np.nan, 0, 0, 0, 0, 0]))
    assert lockstep.error().error == "NonFiniteCommandError"
    stopped = lockstep.state()
    assert stopped.mode is RobotMode.IDLE
    # Commands are not applied while stopped: a big torque leaves the robot where it is.
    push = np.array([0.0, 20.0, 0, 0, 0, 0, 0])
    for _ in range(200):
        lockstep.send(stopped.seq, push)
        stopped = lockstep.state()
    assert stopped.mode is RobotMode.IDLE
    np.testing.assert_allclose(stopped.q, state.q, atol=2e-3)

    assert lockstep.query(KEYS.automatic_error_recovery).success
    lockstep.send(stopped.seq)
    assert lockstep.state().mode is RobotMode.MOVE


def test_collision_behavior_is_validated_and_a_collision_latches(lockstep: FakeController) -> None:
    state = lockstep.state()
    bad = CollisionBehavior(
        lower_torque_thresholds=np.full(7, 30.0),
        upper_torque_thresholds=np.full(7, 20.0),
        lower_force_thresholds=np.full(6, 20.0),
        upper_force_thresholds=np.full(6, 20.0),
    )
    reply = lockstep.query(KEYS.set_collision_behavior, encode(bad))
    assert not reply.success
    assert "CollisionBehaviorError" in reply.error
    assert not lockstep.query(KEYS.set_collision_behavior, b"junk").success

    # Thresholds below the estimate's noise: the robot's own detector must fire and latch.
    hair = CollisionBehavior(
        lower_torque_thresholds=np.full(7, 1e-4),
        upper_torque_thresholds=np.full(7, 1e-4),
        lower_force_thresholds=np.full(6, 1e3),
        upper_force_thresholds=np.full(6, 1e3),
    )
    assert lockstep.query(KEYS.set_collision_behavior, encode(hair)).success
    for _ in range(500):
        lockstep.send(state.seq)
        state = lockstep.state()
        if state.mode is RobotMode.REFLEX:
            break
    assert state.mode is RobotMode.REFLEX
    assert state.current_errors.joint_reflex
    assert state.joint_collision.any()

    normal = CollisionBehavior(
        lower_torque_thresholds=np.full(7, 20.0),
        upper_torque_thresholds=np.full(7, 20.0),
        lower_force_thresholds=np.full(6, 20.0),
        upper_force_thresholds=np.full(6, 20.0),
    )
    assert lockstep.query(KEYS.set_collision_behavior, encode(normal)).success
    for _ in range(50):
        lockstep.send(state.seq)
        state = lockstep.state()
    assert state.mode is RobotMode.REFLEX, "a collision stays latched until recovery"
    assert lockstep.query(KEYS.automatic_error_recovery).success
    lockstep.send(state.seq)
    state = lockstep.state()
    assert state.mode is RobotMode.MOVE
    assert not state.current_errors.any()
    assert state.last_motion_errors.joint_reflex


@pytest.mark.slow
def test_realtime_twenty_lost_commands_raise_communication_constraints_violation(
    endpoint: str,
) -> None:
    with (
        service(
            "robot-server", "--listen", endpoint, "--mode", "realtime", "--await", "controller"
        ),
        client(endpoint) as session,
    ):
        states = session.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(1 << 14))
        commands = session.declare_publisher(
            KEYS.loop_command, encoding=encoding_for(TorqueCommand)
        )
        with RobotLease(session, KEYS, "test") as lease:
            token = session.liveliness().declare_token(KEYS.alive("controller"))
            answered = 0
            while answered < 300:  # a controller that keeps up for 300 ticks
                state = receive(states, RobotState)
                command = encode(TorqueCommand(seq=state.seq, tau_d=ZERO))
                commands.put(command, attachment=lease.attachment)
                answered += 1
            # ...then falls silent: FCI holds the last torque and, after 20 losses, stops it.
            state = receive(states, RobotState, where=lambda s: s.mode is RobotMode.REFLEX)
            assert state.current_errors.communication_constraints_violation
            assert state.control_command_success_rate < 0.9
            token.undeclare()
