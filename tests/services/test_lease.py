"""Only the lease holder commands the robot: real robot-server, real sessions on loopback."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh
from rosbags.highlevel import AnyReader

from tankguard.protocol.codec import decode, encode
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import (
    CommandError,
    RobotMode,
    RobotState,
    ServiceReply,
    TorqueCommand,
)
from tankguard.protocol.transport import encoding_for
from tankguard.services.errors import LeaseError
from tankguard.services.lease_client import RobotLease
from tests.support.stack import WAIT_S, client, receive, service, stop, tankguard_command

KEYS = RobotKeys("panda")
ZERO = np.zeros(7)
PUSH = np.array([0.0, 8.0, 0.0, 0.0, 0.0, 0.0, 0.0])


def _put(publisher: zenoh.Publisher, seq: int, tau: np.ndarray, lease: bytes | None) -> None:
    publisher.put(encode(TorqueCommand(seq=seq, tau_d=tau)), attachment=lease)


def _ask(session: zenoh.Session, key: str) -> ServiceReply:
    """A query without any lease, as an intruder sends it."""
    for reply in session.get(key, timeout=WAIT_S):
        assert reply.ok is not None, reply.err
        return decode(reply.ok.payload.to_bytes(), ServiceReply)
    raise AssertionError(f"no reply to {key}")


def _command_publisher(session: zenoh.Session) -> zenoh.Publisher:
    return session.declare_publisher(KEYS.loop_command, encoding=encoding_for(TorqueCommand))


def test_a_second_controller_is_refused_by_name_and_its_commands_recorded_never_applied(
    endpoint: str, tmp_path: Path
) -> None:
    output = tmp_path / "run.mcap"
    with (
        service("recorder", "--connect", endpoint, "--output", str(output)),
        service("robot-server", "--listen", endpoint, "--await", "controller,recorder"),
        client(endpoint) as owner_session,
        client(endpoint) as intruder,
    ):
        states = owner_session.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(4096))
        errors = intruder.declare_subscriber(KEYS.command_error, zenoh.handlers.FifoChannel(256))
        owner_commands = _command_publisher(owner_session)
        intruder_commands = _command_publisher(intruder)
        with RobotLease(owner_session, KEYS, "owner") as lease:
            with (
                pytest.raises(LeaseError, match=f"RobotClaimedError.*{lease.holder}"),
                RobotLease(intruder, KEYS, "intruder"),
            ):
                pass
            token = owner_session.liveliness().declare_token(KEYS.alive("controller"))
            state = receive(states, RobotState)
            for _ in range(50):
                # The intruder answers first, without a lease and with a forged one...
                _put(intruder_commands, state.seq, PUSH, None)
                _put(intruder_commands, state.seq, PUSH, bytes(16))
                assert receive(errors, CommandError).error == "NotOwnerError"
                assert receive(errors, CommandError).error == "NotOwnerError"
                assert states.handler.try_recv() is None, "a refused command made a tick"
                # ...the owner's command is the one applied.
                _put(owner_commands, state.seq, ZERO, lease.attachment)
                state = receive(states, RobotState)
                np.testing.assert_allclose(state.tau_j_d, ZERO, atol=1e-9)
            refused = _ask(intruder, KEYS.automatic_error_recovery)
            assert not refused.success
            assert refused.error.startswith("NotOwnerError")
            assert lease.holder in refused.error
            assert not _ask(intruder, KEYS.release).success, "only the holder may release"
            assert state.mode is RobotMode.MOVE
            token.undeclare()
    with AnyReader([output]) as reader:
        connections = [c for c in reader.connections if c.topic == KEYS.command_error]
        recorded = [
            reader.deserialize(raw, c.msgtype).error
            for c, _, raw in reader.messages(connections=connections)
        ]
    assert recorded.count("NotOwnerError") >= 102  # 100 commands, a query, a release


def test_a_released_robot_stops_safely_and_the_next_holder_gets_a_fresh_motion(
    endpoint: str,
) -> None:
    with (
        service("robot-server", "--listen", endpoint, "--await", "controller"),
        client(endpoint) as session,
    ):
        states = session.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(4096))
        commands = _command_publisher(session)
        token = session.liveliness().declare_token(KEYS.alive("controller"))
        with RobotLease(session, KEYS, "first") as lease:
            state = receive(states, RobotState)
            for _ in range(20):
                _put(commands, state.seq, ZERO, lease.attachment)
                state = receive(states, RobotState)
        # The release is a safe stop, shown on the robot's next tick; the clock then waits.
        stopped = receive(states, RobotState)
        assert (stopped.seq, stopped.mode) == (state.seq + 1, RobotMode.IDLE)
        assert not stopped.current_errors.any()
        with RobotLease(session, KEYS, "second") as lease:
            fresh = receive(states, RobotState)  # the current tick, again, for its new holder
            assert (fresh.seq, fresh.mode) == (stopped.seq, RobotMode.MOVE)
            _put(commands, fresh.seq, ZERO, lease.attachment)
            assert receive(states, RobotState).seq == fresh.seq + 1
        token.undeclare()


def _killed_controller_reflex(endpoint: str, mode: str, stats_file: Path) -> None:
    """A real controller holds the robot and is SIGKILLed: the robot stops in a reflex, the
    lease is free, and only the next holder can recover; the robot counts the reflex."""
    with (
        service(
            "robot-server",
            *("--listen", endpoint, "--mode", mode, "--await", "controller"),
            *("--stats", str(stats_file)),
        ) as server,
        client(endpoint) as session,
    ):
        states = session.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(1 << 15))
        controller = subprocess.Popen(tankguard_command("controller", "--connect", endpoint))
        # As `tankguard up` does: the loop's two ends share a CPU, away from this test's polling.
        loop_cpu = {min(os.sched_getaffinity(0))}
        for process in (server, controller):
            os.sched_setaffinity(process.pid, loop_cpu)
        try:
            running = receive(states, RobotState, where=lambda s: s.seq >= 200)
            # In real time a host that stalls may have lost 20 commands in a row already: the
            # same reflex; lock-step proves that the kill alone causes it.
            assert running.mode is RobotMode.MOVE or mode == "realtime"
            controller.send_signal(signal.SIGKILL)
            controller.wait(timeout=WAIT_S)
            reflex = receive(states, RobotState, where=lambda s: s.mode is RobotMode.REFLEX)
        finally:
            stop(controller)
        assert reflex.current_errors.communication_constraints_violation
        assert not _ask(session, KEYS.automatic_error_recovery).success
        commands = _command_publisher(session)
        with RobotLease(session, KEYS, "next") as lease:
            assert lease.query(KEYS.automatic_error_recovery).success
            state = _drive(states, commands, lease.attachment)
            assert state.mode is RobotMode.MOVE
            assert not state.current_errors.any()
    reflexes = json.loads(stats_file.read_text())["reflexes"]
    # Lock-step: the kill's reflex alone. In real time a stall of this host may have cost the
    # killed controller 20 commands in a row before: a reflex more.
    assert reflexes == 1 if mode == "lockstep" else reflexes in (1, 2)


def _drive(
    states: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]], commands: zenoh.Publisher, lease: bytes
) -> RobotState:
    """Answer the newest state whenever no newer one waits, until the robot has moved three
    ticks on from the newest state there was (in real time it waits for its new holder's
    first command on the state it published for it; every older state is stale by then)."""
    state = receive(states, RobotState)
    while (sample := states.handler.try_recv()) is not None:
        state = decode(sample.payload.to_bytes(), RobotState)
    start, answered = state.seq, -1
    deadline = time.monotonic() + WAIT_S
    while state.seq < start + 3:
        assert time.monotonic() < deadline, f"the robot never moved on from tick {state.seq}"
        sample = states.handler.try_recv()
        if sample is not None:
            state = decode(sample.payload.to_bytes(), RobotState)
        elif state.seq != answered:
            _put(commands, state.seq, ZERO, lease)
            answered = state.seq
        else:
            time.sleep(0.0005)
    return state


def test_a_killed_controller_ends_in_a_reflex_and_frees_the_robot_lockstep(
    endpoint: str, tmp_path: Path
) -> None:
    _killed_controller_reflex(endpoint, "lockstep", tmp_path / "stats.json")


def test_a_killed_controller_ends_in_a_reflex_and_frees_the_robot_realtime(
    endpoint: str, tmp_path: Path
) -> None:
    _killed_controller_reflex(endpoint, "realtime", tmp_path / "stats.json")


@pytest.mark.slow
def test_realtime_an_intruders_flood_is_never_applied(endpoint: str) -> None:
    with (
        service(
            "robot-server", "--listen", endpoint, "--mode", "realtime", "--await", "controller"
        ),
        client(endpoint) as session,
        client(endpoint) as intruder,
    ):
        states = session.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(1 << 14))
        seen = intruder.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(1 << 14))
        errors = session.declare_subscriber(KEYS.command_error, zenoh.handlers.FifoChannel(1 << 14))
        commands, forged = _command_publisher(session), _command_publisher(intruder)
        with RobotLease(session, KEYS, "owner") as lease:
            token = session.liveliness().declare_token(KEYS.alive("controller"))
            worst = 0.0
            for _ in range(500):
                state = receive(states, RobotState)
                while (other := seen.handler.try_recv()) is not None:
                    _put(forged, decode(other.payload.to_bytes(), RobotState).seq, PUSH, None)
                _put(commands, state.seq, ZERO, lease.attachment)
                worst = max(worst, float(np.abs(state.tau_j_d).max()))
            token.undeclare()
        refused = receive(errors, CommandError)
    assert refused.error == "NotOwnerError"
    assert worst < 1e-9, f"an intruder's torque reached the robot: {worst} N m"
