"""`tankguard bench fci-wire`: one unmodified pylibfranka client against franky-sim and against
`tankguard fci-server`, side by side, each on a loopback address of its own.

The client, the same for both:
1. it connects and loads the model;
2. it runs a joint PD holding its start pose for 3,000 cycles of torque control;
3. it starts a second motion and stops sending: a robot meets that with
   communication_constraints_violation after 20 lost packets;
4. a raw Connect of research-interface version 9, which a robot refuses;
5. the hand: homing, then a grasp of 2 cm with nothing between the fingers.

The figures:
- cycles_per_s: the torque loop's rate;
- success_rate: the robot's control_command_success_rate at its end;
- silence: what the client met when it stopped sending (pylibfranka's exception, or "nothing"
  after 1,000 reads);
- gravity_n_m: the norm of libfranka's Model.gravity at the start;
- refuses_version_9: whether the peer refused the wrong version;
- empty_grasp_succeeds: what franka::Gripper::grasp returned for the grasp of nothing (a real
  hand: False).

franky-sim is a test-only dependency (the dev extra): without it, its figures are absent.
"""

from __future__ import annotations

import importlib.util
import select
import socket
import struct
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.protocol.json_record import JsonRecord
from tankguard.services.errors import ServiceError
from tankguard.services.fci_wire.addresses import free_robot_address
from tankguard.services.fci_wire.packets import HEADER, ROBOT_PORT, Command
from tankguard.services.launcher import tankguard_command

__all__ = ["PeerFigures", "WireFigures", "run"]

_CYCLES: Final = 3000
_SILENT_READS: Final = 1000
_START_S: Final = 60.0
_GAIN: Final = (200.0, 20.0)  # the client's joint PD: stiffness [N m/rad], damping [N m s/rad]


@dataclass(frozen=True)
class PeerFigures(JsonRecord):
    """One peer's figures (the module's docstring)."""

    cycles_per_s: float
    success_rate: float
    silence: str
    gravity_n_m: float
    refuses_version_9: bool
    empty_grasp_succeeds: bool


@dataclass(frozen=True)
class WireFigures(JsonRecord):
    """The two peers' figures, from one run."""

    tankguard: PeerFigures
    franky_sim: PeerFigures | None


@contextmanager
def _peer(command: list[str], ready: str, address: str) -> Iterator[str]:
    """A peer process, once it has said `ready` on stdout or stderr; stopped at the end."""
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert process.stdout is not None
    try:
        deadline = time.monotonic() + _START_S
        while time.monotonic() < deadline and process.poll() is None:
            if (
                select.select([process.stdout], [], [], 0.5)[0]
                and ready in process.stdout.readline()
            ):
                break
        else:
            raise ServiceError(f"{command[2]} did not start on {address} in {_START_S:.0f} s")
        yield address
    finally:
        process.terminate()
        try:
            process.wait(timeout=10)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def _refuses_version_9(address: str) -> bool:
    with socket.create_connection((address, ROBOT_PORT), timeout=5.0) as conn:
        conn.sendall(HEADER.pack(Command.CONNECT, 0, HEADER.size + 4) + struct.pack("<HH", 9, 1))
        reply = conn.recv(64)
    return len(reply) > HEADER.size and reply[HEADER.size] == 1


def _client(address: str) -> tuple[float, float, str, float]:
    """The client's run: cycles per second, success rate, silence, gravity's norm."""
    import pylibfranka as pf  # noqa: PLC0415 - the fci extra, only for this benchmark

    robot = pf.Robot(address, pf.RealtimeConfig.kIgnore)
    first = robot.read_once()
    gravity = float(np.linalg.norm(robot.load_model().gravity(first)))
    start = np.asarray(first.q)
    control = robot.start_torque_control()
    began = time.perf_counter()
    for _ in range(_CYCLES):
        state, _ = control.readOnce()
        tau = _GAIN[0] * (start - np.asarray(state.q)) - _GAIN[1] * np.asarray(state.dq)
        control.writeOnce(pf.Torques(tau.tolist()))
    rate = _CYCLES / (time.perf_counter() - began)
    success = float(state.control_command_success_rate)
    last = pf.Torques([0.0] * 7)
    last.motion_finished = True
    control.writeOnce(last)
    del control
    silence = "nothing"
    control = robot.start_torque_control()
    try:
        for _ in range(_SILENT_READS):
            control.readOnce()
    except RuntimeError as exc:  # pylibfranka's ControlException
        silence = str(exc)
    del control
    return round(rate, 1), success, silence, round(gravity, 3)


def _empty_grasp_succeeds(address: str) -> bool:
    import pylibfranka as pf  # noqa: PLC0415 - the fci extra, only for this benchmark

    gripper = pf.Gripper(address)
    gripper.homing()
    return bool(gripper.grasp(0.02, 0.1, 20.0))


def _figures(address: str) -> PeerFigures:
    # The client is gone when _client returns: a robot serves one client at a time.
    return PeerFigures(
        *_client(address), _refuses_version_9(address), _empty_grasp_succeeds(address)
    )


def run() -> WireFigures:
    """Both peers, one after the other."""
    address = free_robot_address()
    ours = tankguard_command("fci-server", "--address", address)
    with _peer(ours, "the robot is at", address):
        tankguard = _figures(address)
    if importlib.util.find_spec("franky_sim") is None:
        return WireFigures(tankguard, None)
    address = free_robot_address()
    theirs = [sys.executable, "-m", "franky_sim.run_server", "-s", "mujoco", "--hostname", address]
    with _peer(theirs, "Connect to the server", address):
        return WireFigures(tankguard, _figures(address))
