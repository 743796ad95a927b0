"""The fci backend end to end against franky-sim, an FCI peer on loopback, and its named errors."""

from __future__ import annotations

import select
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import zenoh

from tankguard.protocol.codec import decode
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import RobotMode, RobotState
from tankguard.recording import read_messages
from tankguard.services import launcher
from tankguard.services.fci_wire.addresses import free_robot_address
from tankguard.services.lease_client import RobotLease
from tankguard.services.queries import read_answer
from tests.support.stack import client, receive, run_stack, service, stop, tankguard_command

_START_S = 30.0
STATE_TOPIC = "tankguard/panda/state"
LOOP_STATE = "tankguard/panda/@loop/state"  # what the controller hears, every tick
COMMAND_TOPIC = "tankguard/panda/command"
TICKS = 2000


@pytest.fixture(scope="module")
def franky_sim() -> Iterator[str]:
    """franky-sim's MuJoCo robot and hand on a free loopback address; killed at the end."""
    address = free_robot_address()
    command = [sys.executable, "-m", "franky_sim.run_server", "-s", "mujoco", "--hostname", address]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
    assert process.stdout is not None
    try:
        deadline = time.monotonic() + _START_S
        while time.monotonic() < deadline and process.poll() is None:
            ready, _, _ = select.select([process.stdout], [], [], 0.5)
            if ready and "Connect to the server" in process.stdout.readline():
                break
        else:
            raise AssertionError(f"franky-sim did not start on {address} in {_START_S:.0f} s")
        yield address
    finally:
        stop(process, signal.SIGINT)


@pytest.mark.slow
def test_the_bridge_runs_the_hold_on_the_robots_clock(
    franky_sim: str, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    # franky-sim is no real-time robot and this VM no real-time kernel: ignore it, and give
    # the commands the longest deadline the bridge allows.
    settings = tmp_path / "fci.toml"
    settings.write_text('[robot_server.fci]\nrealtime = "ignore"\ncommand_deadline_us = 900\n')
    config = launcher.StackConfig(
        robot="fci", robot_ip=franky_sim, ticks=TICKS, config_file=settings
    )
    recording, stats = run_stack(tmp_path, config)
    assert stats["ticks"] == TICKS
    assert 0 <= stats["late_commands"] < TICKS  # counted; some commands were on time
    err = capfd.readouterr().err
    assert f"{TICKS} ticks, {stats['late_commands']} late commands" in err

    states = [decode(m.payload, RobotState) for m in read_messages(recording, [STATE_TOPIC])]
    commands = sum(1 for _ in read_messages(recording, [COMMAND_TOPIC]))
    assert len(states) >= TICKS
    assert [s.seq for s in states] == list(range(len(states)))
    # The robot's own clock: each state a robot tick later; a generous floor for a busy VM.
    robot_ms = (states[-1].time - states[0].time) / 1e6
    assert len(states) >= 0.25 * robot_ms
    # A late controller answers the newest state and skips the backlog, so on a loaded VM it
    # answers only a share of the states; what must hold is that commands flowed all along.
    assert commands >= 100
    moving = [s for s in states if s.mode is RobotMode.MOVE]
    assert len(moving) >= 20, "torque control never started"
    if len(moving) < TICKS // 2:
        # The robot writes the last torque while commands are late, but, as FCI does, never
        # for more than 20 in a row: then the bridge ends the motion and the robot holds.
        assert "20 commands lost in a row: ending the motion" in err
    drift = np.abs(np.array([s.q for s in states]) - moving[0].q).max()
    assert drift < 0.01  # [rad]: the commands reached the robot, and it holds


def test_no_robot_at_the_address_is_named_at_once() -> None:
    address = free_robot_address()
    # At once: no retries and no connection timeout to sit out, which would outlast this bound.
    result = subprocess.run(
        tankguard_command("robot-server", "--robot", "fci", "--robot-ip", address),
        capture_output=True,
        text=True,
        timeout=30,
        check=False,
    )
    assert result.returncode == 1
    assert result.stderr.startswith("tankguard robot-server: FciError: cannot connect to FCI at")
    assert address in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (("--robot", "fci"), "needs the robot's address: --robot-ip ADDRESS"),
        # Lock-step only with an emulated robot (realtime = "ignore"): a real one keeps time.
        (("--robot", "fci", "--robot-ip", "x", "--mode", "lockstep"), "for an emulated robot"),
    ],
)
def test_a_wrong_fci_setting_is_named(args: tuple[str, ...], expected: str) -> None:
    result = subprocess.run(
        tankguard_command("robot-server", *args),
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 1
    assert expected in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.slow
def test_the_hand_acts_while_the_robots_states_keep_coming(
    franky_sim: str, tmp_path: Path, endpoint: str
) -> None:
    settings = tmp_path / "fci.toml"
    settings.write_text('[robot_server.fci]\nrealtime = "ignore"\n')
    args = ("--robot", "fci", "--robot-ip", franky_sim, "--config", str(settings))
    with (
        service("robot-server", *args, "--listen", endpoint, "--await", ""),
        client(endpoint) as session,
        RobotLease(session, RobotKeys("panda"), "test") as lease,
    ):
        states = session.declare_subscriber(LOOP_STATE, zenoh.handlers.FifoChannel(1 << 16))
        before = _newest(states, receive(states, RobotState))
        replies = list(lease.get("tankguard/panda/gripper/srv/homing", b"", _START_S))
        after = _newest(states, before)
    assert [read_answer(r).success for r in replies] == [True]
    # In-process, pylibfranka's blocking homing would stall the loop for its whole length: no
    # state while the hand moves, then the next one a homing later on the robot's clock. Here
    # the states kept coming all along: one at least every 4 robot ticks (a busy VM's floor).
    robot_ms = (after.time - before.time) / 1e6
    assert robot_ms > 0
    assert after.seq - before.seq >= 0.25 * robot_ms


def _newest(
    states: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]], newest: RobotState
) -> RobotState:
    """The newest state waiting on states (newest if none waits), the others consumed."""
    while (sample := states.handler.try_recv()) is not None:
        newest = decode(sample.payload.to_bytes(), RobotState)
    return newest


@pytest.mark.slow
def test_the_bridge_says_so_when_no_command_comes_in_time(
    franky_sim: str, tmp_path: Path, endpoint: str
) -> None:
    """No controller: the robot's states keep coming, torque control never starts, and after
    5 s of robot time the robot-server says why, once, instead of waiting in silence."""
    settings = tmp_path / "fci.toml"
    settings.write_text('[robot_server.fci]\nrealtime = "ignore"\n')
    command = tankguard_command(
        "robot-server",
        "--robot",
        "fci",
        "--robot-ip",
        franky_sim,
        "--config",
        str(settings),
        "--listen",
        endpoint,
        "--await",
        "",
    )
    process = subprocess.Popen(command, stderr=subprocess.PIPE, text=True)
    assert process.stderr is not None
    seen = ""
    try:
        deadline = time.monotonic() + 120
        while "no command has answered" not in seen and time.monotonic() < deadline:
            ready, _, _ = select.select([process.stderr], [], [], 1.0)
            if ready:
                seen += process.stderr.readline()
    finally:
        stop(process, timeout=20)
    assert "no command has answered a state within 300 us in 5 s" in seen
    assert "command_deadline_us" in seen
    assert "Traceback" not in seen
