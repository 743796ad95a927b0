"""The peg-in-hole task end to end over the services: the baseline completes it."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import zenoh
from rosbags.highlevel import AnyReader

from tankguard.analysis.task_verdict import TaskVerdict
from tankguard.protocol.codec import decode, encode
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import (
    GripperGrasp,
    GripperMove,
    GripperState,
    RobotState,
    ServiceReply,
    TorqueCommand,
)
from tankguard.protocol.transport import encoding_for, free_loopback_endpoint
from tankguard.services.lease_client import RobotLease
from tankguard.workflows.task_run import TaskRunConfig, run_task
from tests.support.stack import WAIT_S, client, receive, service, tankguard_command

KEYS = RobotKeys("panda")


@pytest.fixture(scope="module")
def baseline_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[TaskVerdict, Path]:
    output = tmp_path_factory.mktemp("task") / "baseline.mcap"
    config = TaskRunConfig(output=output, endpoint=free_loopback_endpoint())
    return run_task(config), output


@pytest.mark.slow
def test_the_baseline_grasps_inserts_and_compresses_the_spring_ten_mm(
    baseline_run: tuple[TaskVerdict, Path],
) -> None:
    report, _ = baseline_run
    assert report.task_completed
    assert report.peg_grasped_at_end
    assert report.spring_compression_mm == pytest.approx(10.0, abs=1.0)
    assert report.peg_slip_mm < 1.0
    assert report.duration_s == pytest.approx(30.0, abs=0.01)
    # The planned push is a contact for the robot's own detector, not a collision: the task
    # raised the thresholds where it pushes (franka_ros's 20 N would have stopped it).
    assert not report.reflex
    assert not report.builtin_collision
    assert report.builtin_cartesian_contact_ticks > 0
    assert report.franka_ros_defaults_would_collide
    assert report.max_abs_f_ext[2] > 40.0  # the spring's 52.4 N, as the robot estimates it


@pytest.mark.slow
def test_the_recording_holds_the_grippers_messages(baseline_run: tuple[TaskVerdict, Path]) -> None:
    _, output = baseline_run
    with AnyReader([output]) as reader:
        connections = [c for c in reader.connections if c.topic == KEYS.gripper_state]
        assert connections, "no gripper state recorded"
        widths = [
            reader.deserialize(raw, c.msgtype).width
            for c, _, raw in reader.messages(connections=connections)
        ]
    assert len(widths) > 100
    assert max(widths) == pytest.approx(0.08, abs=1e-3)  # opened on the approach
    assert min(widths) == pytest.approx(0.02, abs=2e-3)  # closed on the 20 mm peg


def _ask(lease: RobotLease, key: str, payload: bytes = b"") -> zenoh.Handler[zenoh.Reply]:
    return lease.get(key, payload, WAIT_S)


def _answer(replies: zenoh.Handler[zenoh.Reply]) -> ServiceReply:
    for reply in replies:
        assert reply.ok is not None, reply.err
        return decode(reply.ok.payload.to_bytes(), ServiceReply)
    raise AssertionError("no answer")


@pytest.mark.parametrize(
    ("key", "request_", "expected"),
    [
        (KEYS.gripper_move, GripperMove(width=-0.01, speed=0.05), "width"),
        (KEYS.gripper_move, GripperMove(width=0.09, speed=0.05), "width"),
        (KEYS.gripper_move, GripperMove(width=0.04, speed=0.0), "speed"),
        (KEYS.gripper_grasp, GripperGrasp(width=0.02, speed=0.05, force=500.0), "force"),
        (KEYS.gripper_grasp, GripperGrasp(0.02, 0.05, 20.0, epsilon_inner=-1.0), "epsilon"),
    ],
)
def test_a_bad_gripper_request_is_refused_by_name(
    endpoint: str, key: str, request_: object, expected: str
) -> None:
    with (
        service("robot-server", "--listen", endpoint),
        client(endpoint) as session,
        RobotLease(session, KEYS, "test") as lease,
    ):
        session.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(16))
        answer = _answer(_ask(lease, key, encode(request_)))
    assert not answer.success
    assert answer.error.startswith("GripperCommandError")
    assert expected in answer.error


def test_a_grasp_of_air_fails_while_the_robot_ticks(endpoint: str) -> None:
    with service("robot-server", "--listen", endpoint), client(endpoint) as session:
        states = session.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(1 << 14))
        hand = session.declare_subscriber(KEYS.gripper_state, zenoh.handlers.FifoChannel(1 << 12))
        commands = session.declare_publisher(
            KEYS.loop_command, encoding=encoding_for(TorqueCommand)
        )
        with RobotLease(session, KEYS, "test") as lease:
            token = session.liveliness().declare_token(KEYS.alive("controller"))
            replies = _ask(lease, KEYS.gripper_grasp, encode(GripperGrasp(0.02, 0.1, 20.0)))
            answer = None
            for _ in range(5000):  # the hand only moves as the robot ticks (lock-step)
                state = receive(states, RobotState)
                command = TorqueCommand(seq=state.seq, tau_d=np.zeros(7))
                commands.put(encode(command), attachment=lease.attachment)
                reply = replies.try_recv()
                if reply is not None:
                    assert reply.ok is not None
                    answer = decode(reply.ok.payload.to_bytes(), ServiceReply)
                    break
            token.undeclare()
        last = receive(hand, GripperState)
    assert answer is not None, "the grasp never ended"
    assert not answer.success
    assert not last.is_grasped


def test_a_bad_task_file_is_named_on_the_command_line(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        'name = "x"\n[poses.a]\nposition = [0.4, 0.0, 0.4]\nrpy = [3.14, 0, 0]\n'
        '[[phases]]\nname = "p"\npose = "b"\nduration = 1.0\n'
    )
    result = subprocess.run(
        tankguard_command("run", "--task", str(bad)), capture_output=True, text=True, check=False
    )
    assert result.returncode == 1
    assert "phases[0].pose" in result.stderr
    assert "Traceback" not in result.stderr
