"""The three services as processes over loopback zenoh, as `tankguard up` runs them."""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from tankguard.control.joint_impedance import HoldPose
from tankguard.protocol.bundles import bundle
from tankguard.protocol.codec import decode, encode, typename_of
from tankguard.protocol.messages import (
    Bundle,
    RobotMode,
    RobotState,
    SimGroundTruth,
    TorqueCommand,
)
from tankguard.protocol.robot import LOST_COMMANDS_LIMIT
from tankguard.protocol.transport import (
    Role,
    TransportConfig,
    encoding_for,
    free_loopback_endpoint,
    open_session,
)
from tankguard.recording import read_messages
from tankguard.services import launcher
from tankguard.services.bundled_publisher import RECORD_BUNDLE_TICKS
from tankguard.services.runtime import await_tokens
from tankguard.sim_robot.config import SimConfig
from tankguard.sim_robot.robot import SimRobot
from tests.support.stack import (
    WAIT_S,
    client,
    receive,
    run_stack,
    service,
    stop,
    tankguard_command,
)

# Every test runs the three services as processes for seconds of robot time.
pytestmark = pytest.mark.slow

TICKS = 2000
STATE_TOPIC = "tankguard/panda/state"
LOOP_STATE = "tankguard/panda/@loop/state"  # what the controller hears, every tick
COMMAND_TOPIC = "tankguard/panda/command"
TRUTH_TOPIC = "tankguard/panda/sim/ground_truth"


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """2 s of robot time in lock-step, recorded; made once for the tests below."""
    output = tmp_path_factory.mktemp("stack") / "run.mcap"
    config = launcher.StackConfig(ticks=TICKS, output=output, endpoint=free_loopback_endpoint())
    assert launcher.main(config) == 0
    return output


def test_rosbags_reads_every_state_and_command_without_a_gap(recording: Path) -> None:
    seqs: dict[str, list[int]] = {STATE_TOPIC: [], COMMAND_TOPIC: []}
    with AnyReader([recording]) as reader:
        connections = [c for c in reader.connections if c.topic in seqs]
        for connection, _, raw in reader.messages(connections=connections):
            seqs[connection.topic].append(reader.deserialize(raw, connection.msgtype).seq)
    for topic, values in seqs.items():
        assert values == list(range(TICKS)), topic


def test_mcap_ros2_decodes_every_state_and_command(recording: Path) -> None:
    counts = {STATE_TOPIC: 0, COMMAND_TOPIC: 0}
    with recording.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, decoded in reader.iter_decoded_messages(topics=list(counts)):
            assert decoded.seq == counts[channel.topic]
            counts[channel.topic] += 1
    assert counts == {STATE_TOPIC: TICKS, COMMAND_TOPIC: TICKS}


def test_the_sims_truth_sent_in_bundles_is_recorded_one_message_a_tick(recording: Path) -> None:
    truth = list(read_messages(recording, [TRUTH_TOPIC]))
    states = list(read_messages(recording, [STATE_TOPIC]))
    assert [decode(m.payload, SimGroundTruth).seq for m in truth] == [
        decode(m.payload, RobotState).seq for m in states
    ]
    # Each at the time the robot made it, not the time its bundle arrived.
    times = [m.log_time_ns for m in truth]
    assert times == sorted(times)
    assert len(set(times)) == len(times)


def test_unpinned_in_real_time_the_polling_controller_holds_the_robot(tmp_path: Path) -> None:
    config = launcher.StackConfig(mode="realtime", pin=False, ticks=TICKS)
    output, stats = run_stack(tmp_path, config)
    assert stats["ticks"] == TICKS
    # Lost packets are this VM's to cause; a held robot is the controller's to keep.
    answered = {
        decode(m.payload, TorqueCommand).seq for m in read_messages(output, [COMMAND_TOPIC])
    }
    assert len(answered) >= TICKS // 2
    states = [decode(m.payload, RobotState) for m in read_messages(output, [STATE_TOPIC])]
    first = next(i for i, s in enumerate(states) if s.mode is RobotMode.MOVE)
    moving = [s for s in states[first:] if s.mode is RobotMode.MOVE]
    drift = np.abs(np.array([s.q for s in moving]) - moving[0].q).max()
    if len(moving) == len(states) - first:
        assert drift < 0.01  # [rad]
    else:
        # This VM starved the controller (the robot's own stalls are slips, not lost packets):
        # twenty late commands in a row, or late torques held long enough for a limit, stopped
        # the robot. Then it stays stopped, and the lateness is on record.
        assert states[-1].mode is RobotMode.REFLEX
        assert any(dataclasses.astuple(states[-1].current_errors))  # named, latched
        assert stats["late_commands"] >= LOST_COMMANDS_LIMIT


def test_a_malformed_bundle_is_named_and_counted_and_the_recorder_goes_on(
    tmp_path: Path, endpoint: str
) -> None:
    output = tmp_path / "bundles.mcap"
    good = bundle(typename_of(SimGroundTruth), [5, 6], [encode(_truth(5)), encode(_truth(6))])
    bad = Bundle(good.type_name, good.log_times, good.sizes, good.payloads[:-3])
    hub = open_session(TransportConfig(role=Role.HUB, listen=(endpoint,)))
    recorder = subprocess.Popen(
        tankguard_command("recorder", "--connect", endpoint, "-o", str(output)),
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        with hub as session:
            deadline = time.monotonic() + WAIT_S
            alive = "tankguard/panda/alive"
            assert not await_tokens(
                session, alive, {"recorder"}, lambda: time.monotonic() < deadline
            )
            publisher = session.declare_publisher(TRUTH_TOPIC, encoding=encoding_for(Bundle))
            publisher.put(encode(bad))
            publisher.put(encode(good))
            time.sleep(0.5)  # delivered: the recorder has no acknowledgement to wait for
    finally:
        stop(recorder)
    err = recorder.stderr.read() if recorder.stderr is not None else ""
    assert f"not recording {TRUTH_TOPIC}: BundleError: the sizes add up to" in err
    assert f"1 message(s) on {TRUTH_TOPIC} not recorded" in err
    recorded = list(read_messages(output, [TRUTH_TOPIC]))
    assert [(m.log_time_ns, decode(m.payload, SimGroundTruth).seq) for m in recorded] == [
        (5, 5),
        (6, 6),
    ]


def _truth(seq: int) -> SimGroundTruth:
    return SimGroundTruth(seq, seq * 1_000_000, np.zeros(7), np.zeros(3), 0)


def test_the_hold_keeps_the_tcp_within_a_millimetre(recording: Path) -> None:
    positions = np.array(
        [
            decode(m.payload, RobotState).o_t_ee[12:15]
            for m in read_messages(recording, topics=[STATE_TOPIC])
        ]
    )
    drift = np.linalg.norm(positions - positions[0], axis=1)
    assert len(positions) == TICKS
    assert drift.max() < 1e-3


def test_over_zenoh_and_in_one_process_the_trajectory_is_the_same(recording: Path) -> None:
    recorded = [decode(m.payload, RobotState) for m in read_messages(recording, [STATE_TOPIC])]
    robot, law = SimRobot(SimConfig()), HoldPose()
    state = robot.state
    for wire in recorded:
        np.testing.assert_array_equal(state.q, wire.q)
        np.testing.assert_array_equal(state.tau_j, wire.tau_j)
        state = robot.step(TorqueCommand(seq=state.seq, tau_d=law.tick(state)))


def test_a_service_that_dies_stops_the_stack_and_is_named(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[controller]\nlaw = "no-such-law"\n')
    config = launcher.StackConfig(
        ticks=TICKS, output=tmp_path / "x.mcap", endpoint=free_loopback_endpoint(), config_file=bad
    )
    assert launcher.main(config) == 1
    err = capfd.readouterr().err
    assert "controller exited with code 1" in err
    assert "no-such-law" in err
    assert "Traceback" not in err


def test_sigterm_stops_up_cleanly_with_a_complete_recording(tmp_path: Path, endpoint: str) -> None:
    output = tmp_path / "run.mcap"
    up = subprocess.Popen(
        tankguard_command("up", "--endpoint", endpoint, "-o", str(output)),
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        with client(endpoint) as session:
            states = session.declare_subscriber(LOOP_STATE, zenoh.handlers.FifoChannel(1 << 16))
            receive(states, RobotState, where=lambda s: s.seq >= 500)
        up.send_signal(signal.SIGTERM)
        _, err = up.communicate(timeout=60)
    finally:
        if up.poll() is None:
            up.kill()
    assert up.returncode == 0, err
    assert "Traceback" not in err
    with AnyReader([output]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts[STATE_TOPIC] >= 500
    # Every state the robot sent and every command it received is there: each command answers
    # a recorded state, and only the last state can be unanswered. (The state a new lease
    # holder is sent again is recorded twice, as it was sent; its second answer is stale.)
    states_seqs = {decode(m.payload, RobotState).seq for m in read_messages(output, [STATE_TOPIC])}
    answered = {
        decode(m.payload, TorqueCommand).seq for m in read_messages(output, [COMMAND_TOPIC])
    }
    assert answered <= states_seqs
    assert states_seqs - answered <= {max(states_seqs)}


def test_a_sigkilled_recorder_is_recovered(tmp_path: Path, endpoint: str) -> None:
    output = tmp_path / "killed.mcap"
    with (
        service("robot-server", "--listen", endpoint, "--await", "controller,recorder"),
        service("recorder", "--connect", endpoint, "-o", str(output)) as recorder,
        service("controller", "--connect", endpoint),
        client(endpoint) as session,
    ):
        states = session.declare_subscriber(LOOP_STATE, zenoh.handlers.FifoChannel(1 << 16))
        receive(states, RobotState, where=lambda s: s.seq >= 1500)
        os.kill(recorder.pid, signal.SIGKILL)
        recorder.wait()
    fixed = tmp_path / "fixed.mcap"
    result = subprocess.run(
        tankguard_command("recover", str(output), "-o", str(fixed)),
        capture_output=True,
        text=True,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    # What the recorder had flushed is kept whole: the states from the first without a gap, and
    # the commands that answered them. (How little a kill loses, at most the last 100 ms, is the
    # writer's promise: tests/recording/test_sigkill.py holds it to the data's own log times.)
    seqs = [decode(m.payload, RobotState).seq for m in read_messages(fixed, [STATE_TOPIC])]
    assert seqs
    assert seqs == list(range(len(seqs)))
    answered = [decode(m.payload, TorqueCommand).seq for m in read_messages(fixed, [COMMAND_TOPIC])]
    # States and commands come in bundles of their own, flushed on ticks of their own: where
    # the kill cut the record, one stream may reach up to a bundle past the other.
    assert set(seqs[:-RECORD_BUNDLE_TICKS]) <= set(answered)
    assert max(answered) <= seqs[-1] + RECORD_BUNDLE_TICKS
