"""The shipped baseline runs the peg-in-hole task through libfranka's own wire: `tankguard up
--robot fci` (pylibfranka in the robot-server, its hand in a worker) against `tankguard
fci-server` with the task's world, both in lock-step, recorded with the sim's truth."""

from __future__ import annotations

import dataclasses
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader

from tankguard.analysis.task_verdict import task_verdict
from tankguard.control.task_loader import default_task
from tankguard.protocol.messages import RobotMode
from tankguard.protocol.toml_config import dump_toml
from tankguard.protocol.transport import free_loopback_endpoint
from tankguard.services import launcher
from tankguard.services.fci_wire.addresses import free_robot_address
from tankguard.sim_robot.config import SimConfig
from tests.support.fci_server import FciServer, serving
from tests.support.stack import WAIT_S, stop, tankguard_command

pytest.importorskip("pylibfranka")  # the fci extra; `make` installs it


def _settings(directory: Path, address: str, law: str) -> Path:
    """One file for fci-server and the stack: the task's world, lock-step at both ends."""
    settings = directory / "wire.toml"
    world = SimConfig(world=default_task().environment)
    tables = {
        "fci_server": {"mode": "lockstep"},
        "fci_server.sim": dataclasses.replace(world, seed=0).to_mapping(),
        "robot_server": {"robot": "fci", "mode": "lockstep"},
        # "ignore": an emulated robot, on a kernel without real-time scheduling.
        "robot_server.fci": {"robot_ip": address, "realtime": "ignore"},
        "controller": {"law": law},
    }
    settings.write_text(dump_toml(tables), encoding="utf-8")
    return settings


@pytest.mark.slow
def test_the_baseline_does_the_peg_in_hole_task_through_libfrankas_wire(tmp_path: Path) -> None:
    address, endpoint = free_robot_address(), free_loopback_endpoint()
    settings = _settings(tmp_path, address, "baseline")
    output = tmp_path / "wire.mcap"
    ticks = round(default_task().duration * 1000)
    args = ("--config", str(settings), "--connect", endpoint, "--seconds", "600")
    with serving(*args, address=address) as server:
        stack = launcher.StackConfig(
            ticks=ticks, output=output, endpoint=endpoint, config_file=settings, overwrite=True
        )
        assert launcher.main(stack) == 0
        said = server.notices(until="connection ended")
    assert "the sim's truth goes to" in said
    verdict = task_verdict(output)  # the sim's truth, from fci-server, lined up in time
    assert verdict.task_completed, verdict
    assert not verdict.reflex
    assert verdict.peg_grasped_at_end
    _assert_the_law_starts_with_the_motion(output)


def _assert_the_law_starts_with_the_motion(output: Path) -> None:
    """The robot's clock runs on while torque control starts (seconds, here): a law timed
    from the state read before the motion would start far into its task, and pull."""
    modes: dict[int, int] = {}
    torques: dict[int, float] = {}
    with AnyReader([output]) as reader:
        wanted = [c for c in reader.connections if c.topic.endswith(("panda/state", "command"))]
        for connection, _, raw in reader.messages(connections=wanted):
            message = reader.deserialize(raw, connection.msgtype)
            if connection.topic.endswith("state"):
                modes[message.seq] = message.robot_mode
            else:
                torques[message.seq] = float(np.abs(message.tau_d).max())
    first_move = min(seq for seq, mode in modes.items() if mode == RobotMode.MOVE)
    assert first_move > 0  # the bridge shows a state from before the motion
    assert all(torques[seq] == 0.0 for seq in range(first_move))
    # At the start pose the task's first half second asks for well under 1 N m.
    assert max(torques[seq] for seq in range(first_move, first_move + 500)) < 1.0


def test_a_robot_that_goes_away_is_a_named_error_of_the_robot_server(tmp_path: Path) -> None:
    settings = tmp_path / "fci.toml"
    with serving("--seconds", "3") as server:
        settings.write_text(
            f'[robot_server.fci]\nrobot_ip = "{server.address}"\nrealtime = "ignore"\n',
            encoding="utf-8",
        )
        command = tankguard_command(
            "robot-server",
            "--robot",
            "fci",
            "--config",
            str(settings),
            "--listen",
            free_loopback_endpoint(),
            "--await",
            "",
        )
        result = subprocess.run(
            command, capture_output=True, text=True, timeout=WAIT_S, check=False
        )
    assert result.returncode == 1
    assert "FciError: the robot's connection was lost" in result.stderr
    assert "Traceback" not in result.stderr


def _never_answer(control: object, ticks: int) -> None:
    for _ in range(ticks):
        control.readOnce()  # type: ignore[attr-defined]


def test_a_robot_left_in_a_reflex_refuses_torque_control_and_the_stack_runs_on(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    import pylibfranka as pf  # noqa: PLC0415 - importorskip'd above

    address, endpoint = free_robot_address(), free_loopback_endpoint()
    settings = _settings(tmp_path, address, "hold")
    with serving("--config", str(settings), address=address) as server:
        robot = pf.Robot(address, pf.RealtimeConfig.kIgnore)
        control = robot.start_torque_control()
        with pytest.raises(pf.ControlException, match="communication_constraints_violation"):
            _never_answer(control, 1000)
        del control, robot  # the client leaves the robot in its reflex
        stack = launcher.StackConfig(
            ticks=200, output=tmp_path / "reflex.mcap", endpoint=endpoint, config_file=settings
        )
        assert launcher.main(stack) == 0
        assert "a Move refused: the robot is in a reflex" in server.notices(until="a Move")
    assert "the robot refused torque control" in capfd.readouterr().err


def test_up_serve_fci_records_a_libfranka_program_alone_on_the_robot(tmp_path: Path) -> None:
    import pylibfranka as pf  # noqa: PLC0415 - importorskip'd above

    address, output = free_robot_address(), tmp_path / "direct.mcap"
    command = tankguard_command(
        "up", "--serve-fci", "--mode", "lockstep", "--robot-ip", address, "-o", str(output),
        "--endpoint", free_loopback_endpoint(),
    )  # fmt: skip
    up = FciServer(subprocess.Popen(command, stderr=subprocess.PIPE), address)
    try:
        assert "up: fci-server, recorder alive" in up.notices(until="alive")
        robot = pf.Robot(address, pf.RealtimeConfig.kIgnore)
        control = robot.start_torque_control()
        sent = []
        for _ in range(300):
            state, _ = control.readOnce()
            sent.append(round(state.time.to_sec() * 1000))
            control.writeOnce(pf.Torques([0.0] * 7))
        del control, robot  # the client leaves: its session's record is flushed
        up.notices(until="connection ended")
    finally:
        stop(up.process, signal.SIGINT)  # Ctrl-C: fci-server, then the recorder, stop cleanly
    assert up.process.returncode == 0
    with AnyReader([output]) as reader:
        by_topic: dict[str, list[object]] = {}
        for connection, _, raw in reader.messages():
            message = reader.deserialize(raw, connection.msgtype)
            by_topic.setdefault(connection.topic, []).append(message)
    states = by_topic["tankguard/panda/state"]
    commands = by_topic["tankguard/panda/command"]
    truth = by_topic["tankguard/panda/sim/ground_truth"]
    # Every state the client read is in the record (in the robot's clock), and every command
    # the robot applied, each answering one of them.
    recorded_ms = {round(s.time / 1e6) for s in states}
    assert set(sent) <= recorded_ms
    assert len(commands) >= 299
    assert {c.seq for c in commands} <= {s.seq for s in states}
    assert len(truth) == len(states)
