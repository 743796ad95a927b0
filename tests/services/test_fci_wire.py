"""`tankguard fci-server` on loopback, against pylibfranka 0.21 itself: libfranka's own parser
of every message is the judge of the wire."""

from __future__ import annotations

import contextlib
import socket
import struct
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from tankguard.protocol.messages import ERROR_NAMES, RobotMode
from tankguard.services.fci_wire.hand_packets import (
    HAND_HEADER,
    HAND_PORT,
    HAND_VERSION,
    HandCommand,
)
from tankguard.services.fci_wire.packets import (
    HEADER,
    MOVE_REQUEST,
    ROBOT_COMMAND,
    STATE_DTYPE,
    TORQUE_MOVE,
    WIRE_ERROR_ORDER,
    Command,
)
from tankguard.sim_robot.config import SimConfig
from tankguard.sim_robot.robot import SimRobot
from tests.support.fci_server import FciServer, serving
from tests.support.stack import WAIT_S, tankguard_command

pf = pytest.importorskip("pylibfranka")  # the fci extra; `make` installs it

_ROBOT_PORT = 1337


def test_the_state_packet_has_libfrankas_layout() -> None:
    assert STATE_DTYPE.itemsize == 1377
    fields = STATE_DTYPE.fields
    assert fields is not None
    # Offsets of research_interface::robot::RobotState (packed).
    for name, offset in (("m_ee", 392), ("q", 596), ("O_ddP_O", 940), ("robot_mode", 1372)):
        assert fields[name][1] == offset, name


def test_the_wire_names_every_error_once() -> None:
    assert sorted(WIRE_ERROR_ORDER) == sorted(ERROR_NAMES)
    # Not our message's order: the bits are mapped by name.
    assert WIRE_ERROR_ORDER.index("communication_constraints_violation") == 25


@pytest.fixture
def server() -> Iterator[FciServer]:
    with serving() as running:
        yield running


def _robot(address: str) -> object:
    return pf.Robot(address, pf.RealtimeConfig.kIgnore)


def test_pylibfranka_reads_the_emulated_robot_and_its_model(server: FciServer) -> None:
    robot = _robot(server.address)
    first = robot.read_once()
    later = robot.read_once()
    expected = SimRobot(SimConfig()).state
    np.testing.assert_allclose(first.q, expected.q, atol=2e-3)  # float32 and sensor noise
    assert first.robot_mode == pf.RobotMode.Idle
    assert later.time.to_sec() > first.time.to_sec()
    assert str(first.current_errors) == "[]"
    # libfranka's own Model, built from the URDF the robot served and the hand it reports,
    # agrees with the robot's internal model on the gravity torque.
    model = robot.load_model()
    ours = SimRobot(SimConfig()).model.gravity_torque(np.asarray(first.q, dtype=np.float64))
    np.testing.assert_allclose(model.gravity(first), ours, atol=0.01)
    assert abs(first.m_total - expected.m_total) < 1e-5


def test_settings_are_answered_and_a_bad_one_is_refused(server: FciServer) -> None:
    robot = _robot(server.address)
    robot.set_collision_behavior([25.0] * 7, [35.0] * 7, [25.0] * 6, [35.0] * 6)
    robot.set_joint_impedance([3000.0] * 7)
    robot.set_cartesian_impedance([3000.0] * 3 + [300.0] * 3)
    identity = np.eye(4).reshape(16, order="F").tolist()
    robot.set_EE(identity)
    robot.set_K(identity)
    robot.set_load(0.1, [0.0, 0.0, 0.05], [1e-4, 0, 0, 0, 1e-4, 0, 0, 0, 1e-4])
    said = server.notices(until="SET_LOAD")
    for setter in ("SET_CARTESIAN_IMPEDANCE", "SET_NE_TO_EE", "SET_EE_TO_K", "SET_LOAD"):
        assert f"{setter} accepted (reported, not emulated)" in said
    with pytest.raises(pf.CommandException, match="Set Joint Impedance"):
        robot.set_joint_impedance([float("nan")] * 7)
    # Motion generators are not served: the Move is refused, as a robot refuses one.
    with pytest.raises(pf.CommandException, match="rejected"):
        robot.start_joint_position_control(pf.ControllerMode.JointImpedance)
    assert "only torque control is served" in server.notices(until="a Move refused")
    robot.automatic_error_recovery()
    assert robot.read_once().robot_mode == pf.RobotMode.Idle


def _connect(address: str, version: int) -> socket.socket:
    conn = socket.create_connection((address, _ROBOT_PORT), timeout=WAIT_S)
    conn.sendall(HEADER.pack(Command.CONNECT, 0, HEADER.size + 4) + struct.pack("<HH", version, 1))
    return conn


def test_a_client_of_another_version_is_refused_as_the_robot_refuses_it(server: FciServer) -> None:
    with _connect(server.address, 9) as conn:
        reply = conn.recv(64)
    command, command_id, size = HEADER.unpack_from(reply)
    status, version = struct.unpack_from("<BH", reply, HEADER.size)
    assert (command, command_id, size, len(reply)) == (Command.CONNECT, 0, 15, 15)
    assert (status, version) == (1, 10)  # kIncompatibleLibraryVersion, the robot's version
    assert "refused a client of version 9" in server.notices(until="refused")
    # The robot serves the next client.
    assert _robot(server.address).read_once().robot_mode == pf.RobotMode.Idle


def test_an_unknown_command_ends_the_connection_by_name_and_the_robot_serves_on(
    server: FciServer,
) -> None:
    with _connect(server.address, 10) as conn:
        assert len(conn.recv(15)) == 15
        conn.sendall(HEADER.pack(99, 1, HEADER.size))
        while conn.recv(4096):  # the server closes the connection
            pass
    said = server.notices(until="WireError")
    assert "WireError: unknown command 99 (id 1)" in said
    assert _robot(server.address).read_once().robot_mode == pf.RobotMode.Idle


def test_a_wrong_setting_or_a_taken_address_is_named_at_start(
    server: FciServer, tmp_path: Path
) -> None:
    misspelt = tmp_path / "misspelt.toml"
    misspelt.write_text("[fci_server.sim]\nsed = 1\n", encoding="utf-8")
    fast = tmp_path / "fast.toml"
    fast.write_text('[fci_server]\nmode = "fast"\n', encoding="utf-8")
    for args, named in (
        (("--seconds", "-1"), "fci_server.seconds"),
        (("--config", str(misspelt), "--seconds", "5"), "unknown SimConfig keys ['sed']"),
        (("--config", str(fast), "--seconds", "5"), "fci_server.mode"),
        (("--connect", "tcp/127.0.0.1:1", "--listen", "tcp/127.0.0.1:2"), "not both"),
        (("--address", server.address, "--seconds", "5"), "cannot serve at"),
    ):
        result = subprocess.run(
            tankguard_command("fci-server", *args),
            capture_output=True,
            text=True,
            timeout=WAIT_S,
            check=False,
        )
        assert result.returncode == 1, result.stderr
        assert named in result.stderr
        assert "Traceback" not in result.stderr


def _zero() -> object:
    return pf.Torques([0.0] * 7)


def _hold(
    control: object,
    target: np.ndarray,
    ticks: int,
    stiffness: float = 200.0,
    damping: float = 20.0,
) -> list[object]:
    """A joint PD towards target for ticks (the robot adds gravity); the states it read."""
    states = []
    for _ in range(ticks):
        state, _ = control.readOnce()  # type: ignore[attr-defined]
        states.append(state)
        tau = stiffness * (target - np.asarray(state.q)) - damping * np.asarray(state.dq)
        control.writeOnce(pf.Torques(tau.tolist()))  # type: ignore[attr-defined]
    return states


@pytest.fixture
def lockstep_server() -> Iterator[FciServer]:
    """In a motion the robot waits for each command: this host's stalls lose none of them."""
    with serving("--mode", "lockstep") as running:
        yield running


def test_a_torque_loop_runs_and_ends_with_its_finished_flag(lockstep_server: FciServer) -> None:
    robot = _robot(lockstep_server.address)
    start = np.asarray(robot.read_once().q)
    control = robot.start_torque_control()
    states = _hold(control, start, 500)
    state = states[-1]
    assert state.robot_mode == pf.RobotMode.Move
    # Lock-step: one robot millisecond per command, each awaited (a lost one only when this
    # host starved the client for 200 ms).
    np.testing.assert_allclose(np.diff([s.time.to_sec() for s in states]), 1e-3, atol=1e-6)
    assert state.control_command_success_rate > 0.9
    np.testing.assert_allclose(state.q, start, atol=0.02)
    last = _zero()
    last.motion_finished = True
    control.writeOnce(last)
    del control
    assert robot.read_once().robot_mode == pf.RobotMode.Idle


def test_a_stall_of_the_robots_own_slips_its_clock_and_is_told(server: FciServer) -> None:
    robot = _robot(server.address)
    start = np.asarray(robot.read_once().q)
    pid = server.process.pid
    # 0.3 s into the motion the host stops the robot 200 ms (SIGSTOP): after it the robot ticks
    # on from then, not 200 ticks back to back that no client could answer (which, before,
    # ended the motion in communication_constraints_violation).
    stall = subprocess.Popen(
        ["sh", "-c", f"sleep 0.3; kill -STOP {pid}; sleep 0.2; kill -CONT {pid}"]
    )
    control = robot.start_torque_control()
    with contextlib.suppress(pf.ControlException):  # a starved client may lose it anyway
        _hold(control, start, 1000)
    assert stall.wait(timeout=WAIT_S) == 0
    del control
    del robot  # the client's end: the robot tells its slips
    assert "ticks slipped by the robot's own stalls" in server.notices(until="slipped")


def _read_only(control: object, ticks: int) -> None:
    """A client that reads its states and never answers: each tick's command is lost."""
    for _ in range(ticks):
        control.readOnce()  # type: ignore[attr-defined]


@pytest.mark.parametrize("mode", ["realtime", "lockstep"])
def test_a_client_that_stops_sending_meets_the_robots_reflex_and_recovers(mode: str) -> None:
    with serving("--mode", mode) as server:
        _stop_sending_and_recover(server)


def _stop_sending_and_recover(server: FciServer) -> None:
    robot = _robot(server.address)
    control = robot.start_torque_control()

    with pytest.raises(
        pf.ControlException, match=r'reflex! \["communication_constraints_violation"\]'
    ):
        _read_only(control, 1000)
    del control
    state = robot.read_once()
    assert state.robot_mode == pf.RobotMode.Reflex
    assert str(state.last_motion_errors) == '["communication_constraints_violation"]'
    with pytest.raises(pf.CommandException, match=r'not possible in the current mode \("Reflex"\)'):
        robot.start_torque_control()
    robot.automatic_error_recovery()
    assert robot.read_once().robot_mode == pf.RobotMode.Idle
    control = robot.start_torque_control()
    for _ in range(50):
        state, _ = control.readOnce()
        control.writeOnce(_zero())
    assert state.robot_mode == pf.RobotMode.Move
    robot.stop()  # StopMove: a safe stop, the motion preempted
    del control
    assert robot.read_once().robot_mode == pf.RobotMode.Idle
    # (Told last: a client that reads nothing for a while finds its socket full of old states.)
    assert "the robot is in a reflex" in server.notices(until="a Move refused")


def test_a_malformed_command_datagram_is_a_lost_packet_named_once(server: FciServer) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
        udp.bind(("127.0.0.1", 0))
        udp.settimeout(WAIT_S)
        conn = socket.create_connection((server.address, _ROBOT_PORT), timeout=WAIT_S)
        with conn:
            port = udp.getsockname()[1]
            conn.sendall(
                HEADER.pack(Command.CONNECT, 0, HEADER.size + 4) + struct.pack("<HH", 10, port)
            )
            assert len(conn.recv(15)) == 15
            state, robot = udp.recvfrom(4096)
            assert len(state) == 1377
            for _ in range(3):
                udp.sendto(b"not a command", robot)
            assert len(udp.recv(4096)) == 1377  # the robot ticks on
            said = server.notices(until="ignored a command")
    assert said.count("ignored a command: a command of 13 bytes, not 371") == 1


def test_a_silent_client_times_out_and_the_robot_serves_the_next(server: FciServer) -> None:
    with socket.create_connection((server.address, _ROBOT_PORT), timeout=WAIT_S) as conn:
        assert conn.recv(64) == b""  # the robot hangs up on a client that says nothing
    assert "TimeoutError" in server.notices(until="connection ended")
    assert _robot(server.address).read_once().robot_mode == pf.RobotMode.Idle


_CHEST = """
[fci_server.sim]
seed = 0
[fci_server.sim.human]
region = "chest"
position = [0.387, 0.0, 0.487]  # 8 cm in front of the start pose's TCP
direction = [-1.0, 0.0, 0.0]
arrive_s = 0.0
appear_s = 0.0
constrained = true
"""


def _push(control: object, start: np.ndarray, ticks: int) -> None:
    """A soft joint PD that leans the arm forward (the shoulder 0.4 rad), into what is there."""
    target = start + np.array([0.0, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0])
    _hold(control, target, ticks, stiffness=30.0, damping=10.0)


def test_a_clamped_chest_in_the_path_trips_the_robots_reflex(tmp_path: Path) -> None:
    config = tmp_path / "chest.toml"
    config.write_text(_CHEST, encoding="utf-8")
    with serving("--config", str(config), "--mode", "lockstep") as server:
        robot = _robot(server.address)
        start = np.asarray(robot.read_once().q)
        control = robot.start_torque_control()
        with pytest.raises(pf.ControlException, match=r'reflex! \["(cartesian|joint)_reflex"'):
            _push(control, start, 4000)
        del control
        assert robot.read_once().robot_mode == pf.RobotMode.Reflex
    # Without the chest the same push runs its course (the reflex is the chest's).
    with serving("--mode", "lockstep") as server:
        robot = _robot(server.address)
        start = np.asarray(robot.read_once().q)
        control = robot.start_torque_control()
        _push(control, start, 1000)
        del control


def test_pylibfranka_s_gripper_homes_moves_and_grasps_with_no_robot_client(
    server: FciServer,
) -> None:
    # The robot keeps its clock without a robot client: the hand's actions run and end.
    gripper = pf.Gripper(server.address)
    assert gripper.server_version() == HAND_VERSION
    assert gripper.homing()
    assert gripper.read_once().max_width == pytest.approx(0.08, abs=2e-3)
    assert gripper.move(0.05, 0.1)
    state = gripper.read_once()
    assert state.width == pytest.approx(0.05, abs=2e-3)
    assert not state.is_grasped
    # Nothing between the fingers: the grasp ends, unsuccessful, and says why.
    assert not gripper.grasp(0.02, 0.1, 20.0)
    assert "nothing was grasped" in server.notices(until="unsuccessful")
    with pytest.raises(pf.CommandException, match="Command failed"):
        gripper.move(0.05, 10.0)  # faster than the hand goes
    assert "the hand refused a MOVE" in server.notices(until="refused")
    # The robot's client and the hand's at once.
    assert _robot(server.address).read_once().robot_mode == pf.RobotMode.Idle
    assert gripper.move(0.06, 0.1)


def _hand_request(
    conn: socket.socket, command: HandCommand, command_id: int, payload: bytes
) -> None:
    conn.sendall(HAND_HEADER.pack(command, command_id, HAND_HEADER.size + len(payload)) + payload)


def _hand_reply(conn: socket.socket) -> tuple[int, int, int]:
    """(command, command id, status) of the hand's next reply."""
    data = b""
    while len(data) < HAND_HEADER.size + 2:
        data += conn.recv(HAND_HEADER.size + 2 - len(data))
    command, command_id, size = HAND_HEADER.unpack_from(data)
    assert size == HAND_HEADER.size + 2
    return command, command_id, struct.unpack_from("<H", data, HAND_HEADER.size)[0]


def test_the_hands_wire_preempts_refuses_versions_and_ends_a_bad_message(server: FciServer) -> None:
    with socket.create_connection((server.address, HAND_PORT), timeout=WAIT_S) as conn:
        _hand_request(conn, HandCommand.CONNECT, 0, struct.pack("<HH", 2, 1))
        reply = conn.recv(64)
    assert struct.unpack_from("<HH", reply, HAND_HEADER.size) == (1, HAND_VERSION)
    assert "refused a client of version 2" in server.notices(until="refused")
    with socket.create_connection((server.address, HAND_PORT), timeout=WAIT_S) as conn:
        _hand_request(conn, HandCommand.CONNECT, 0, struct.pack("<HH", HAND_VERSION, 1))
        assert len(conn.recv(64)) == HAND_HEADER.size + 4
        # A slow move, then a Stop: the move is aborted, the stop succeeds.
        _hand_request(conn, HandCommand.MOVE, 1, struct.pack("<2d", 0.0, 0.001))
        _hand_request(conn, HandCommand.STOP, 2, b"")
        assert _hand_reply(conn) == (HandCommand.MOVE, 1, 3)  # kAborted
        assert _hand_reply(conn) == (HandCommand.STOP, 2, 0)  # kSuccess
        _hand_request(conn, HandCommand.GRASP, 3, b"\x00" * 8)  # 8 bytes of 40
        while conn.recv(4096):  # the hand hangs up
            pass
    assert "WireError: a Grasp of 8 bytes, 40 expected" in server.notices(until="WireError")
    assert pf.Gripper(server.address).homing()  # it serves the next client


def _zero_command(message_id: int) -> bytes:
    """A RobotCommand of zero torque answering message_id (the generator's part unused)."""
    return ROBOT_COMMAND.pack(message_id, *([0.0] * 38), False, False, *([0.0] * 7), False)


def test_out_of_order_commands_are_lost_packets_and_twenty_end_the_motion(
    lockstep_server: FciServer,
) -> None:
    with (
        socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp,
        socket.create_connection((lockstep_server.address, _ROBOT_PORT), timeout=WAIT_S) as conn,
    ):
        udp.bind(("127.0.0.1", 0))
        udp.settimeout(WAIT_S)
        port = udp.getsockname()[1]
        conn.sendall(
            HEADER.pack(Command.CONNECT, 0, HEADER.size + 4) + struct.pack("<HH", 10, port)
        )
        assert len(conn.recv(15)) == 15
        # libfranka's Move: the controller and generator modes, then two deviations (unused).
        move = MOVE_REQUEST.pack(*TORQUE_MOVE) + bytes(48)
        conn.sendall(HEADER.pack(Command.MOVE, 1, HEADER.size + len(move)) + move)
        assert conn.recv(13) == HEADER.pack(Command.MOVE, 1, 13) + b"\x01"  # kMotionStarted
        modes = []
        for tick in range(100):
            datagram, robot = udp.recvfrom(4096)
            state = np.frombuffer(datagram, STATE_DTYPE)[0]
            modes.append(int(state["robot_mode"]))
            # Fifty answered, then each answers the state before: late, so lost.
            answering = int(state["message_id"]) - (tick >= 50)
            udp.sendto(_zero_command(answering), robot)
            if modes[-1] == RobotMode.REFLEX:
                break
        assert RobotMode.MOVE in modes[:50]
        assert modes[-1] == RobotMode.REFLEX
        errors = dict(zip(WIRE_ERROR_ORDER, state["errors"], strict=True))
        assert errors["communication_constraints_violation"]
        assert 70 <= tick <= 75  # the twentieth lost one (the motion shows two ticks in)
        assert conn.recv(13) == HEADER.pack(Command.MOVE, 1, 13) + b"\x08"  # kReflexAborted
