"""The robot's side of FCI's TCP port (1337) and of a torque motion: each command of the
client answered from the emulated robot (a SimBackend), the motion started, driven by the
client's UDP commands, and ended."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.backends.sim import SimBackend
from tankguard.protocol.messages import CollisionBehavior, RobotMode, RobotState, TorqueCommand
from tankguard.services.errors import ServiceError
from tankguard.services.fci_wire.connection import notice
from tankguard.services.fci_wire.model_urdf import arm_urdf
from tankguard.services.fci_wire.packets import (
    MOVE_REQUEST,
    TORQUE_MOVE,
    Command,
    Header,
    Modes,
    RobotCommand,
    WireError,
    doubles,
    response,
)

__all__ = ["ArmService"]

_SUCCESS: Final = 0
_NOT_POSSIBLE: Final = 1  # kCommandNotPossibleRejected of the plain and setter commands
_INVALID_ARGUMENT: Final = 2  # a setter's kInvalidArgumentRejected
_MOVE_NOT_POSSIBLE: Final = 5  # Move's kCommandNotPossibleRejected
_MOVE_STARTED: Final = 1  # Move's kMotionStarted: its first reply
_MOVE_PREEMPTED: Final = 2
_MOVE_REFLEX_ABORTED: Final = 8
_MODES_DELAY_TICKS: Final = 2
# Setters accepted and reported, not applied: payload doubles each.
_REPORTED_SETTERS: Final = {
    Command.SET_JOINT_IMPEDANCE: 7,
    Command.SET_CARTESIAN_IMPEDANCE: 6,
    Command.SET_EE_TO_K: 16,
    Command.SET_NE_TO_EE: 16,
    Command.SET_LOAD: 13,
}


@dataclass
class _Motion:
    """A Move under way: its id (for its final reply), the first tick whose state shows it,
    and whether the robot's motion runs."""

    command_id: int
    shown_from: int
    running: bool = False


class ArmService:
    """The robot's commands and its motion, for one client at a time."""

    def __init__(self, backend: SimBackend) -> None:
        self._backend = backend
        # No motion until a client starts one: the robot idles, holding its pose.
        backend.end_motion(lost=False)
        self._urdf = arm_urdf().encode()
        self._motion: _Motion | None = None
        self._after_state: list[bytes] = []  # replies to send after the next state

    def tick(self, command: RobotCommand | None) -> tuple[RobotState, Modes, TorqueCommand | None]:
        """One step of the robot; in a motion, with the client's command (None: lost). The
        state, the modes it shows, and the torque command the robot applied, if one."""
        motion = self._motion
        if motion is None:
            state, _ = self._backend.step(None)
            return state, Modes.IDLE, None
        if not motion.running:
            if self._backend.state.seq < motion.shown_from:
                state, _ = self._backend.step(None)
                return state, Modes.IDLE, None
            self._backend.begin_motion()
            motion.running = True
            command = None  # it answered a state of no motion
        torque = (
            None
            if command is None
            else TorqueCommand(seq=command.message_id, tau_d=np.array(command.tau_j_d))
        )
        state, refusal = self._backend.step(torque)
        if refusal is not None:
            notice(f"refused a command: {refusal.error}: {refusal.detail}")
            torque = None
        if command is not None and command.finished:
            self._backend.end_motion(lost=False)
            self._end_motion(_SUCCESS)
            return self._backend.state, Modes.IDLE, torque
        if state.mode is not RobotMode.MOVE:
            self._end_motion(_MOVE_REFLEX_ABORTED)
            return state, Modes.IDLE, torque
        return state, Modes.TORQUE, torque

    def _end_motion(self, status: int) -> None:
        """The Move's final reply (its status), after the first state that shows no motion."""
        motion = self._motion
        if motion is not None:
            self._after_state.append(response(Command.MOVE, motion.command_id, status))
            self._motion = None

    def _start_motion(self, command_id: int, payload: bytes) -> bytes:
        """A torque motion, if one can start: its first reply (motion started)."""
        if len(payload) < MOVE_REQUEST.size:
            raise WireError(f"a Move of {len(payload)} bytes")
        kind = MOVE_REQUEST.unpack_from(payload)
        if self._motion is not None or kind != TORQUE_MOVE:
            why = "a motion runs" if self._motion is not None else "only torque control is served"
            notice(f"a Move refused: {why}")
            return response(Command.MOVE, command_id, _MOVE_NOT_POSSIBLE)
        if self._backend.state.mode is RobotMode.REFLEX:
            notice("a Move refused: the robot is in a reflex (automatic_error_recovery first)")
            return response(Command.MOVE, command_id, _MOVE_NOT_POSSIBLE)
        # The state shows the motion two ticks after this reply: the client must read the
        # reply first, or it takes it for the Move's final one.
        self._motion = _Motion(command_id, self._backend.state.seq + _MODES_DELAY_TICKS)
        return response(Command.MOVE, command_id, _MOVE_STARTED)

    def running(self) -> bool:
        """Whether a motion runs (the client's commands drive the robot)."""
        return self._motion is not None and self._motion.running

    def replies_due(self) -> list[bytes]:
        """The replies whose effect the state just sent shows, once each."""
        replies, self._after_state = self._after_state, []
        return replies

    def client_gone(self) -> None:
        """The client went away: a motion under way is lost, as on FCI."""
        if self._motion is not None:
            self._backend.end_motion(lost=True)
            self._motion = None
        self._after_state.clear()

    def _stop_motion(self, command_id: int) -> None:
        """StopMove: a running motion ends in a safe stop, its Move preempted."""
        if self._motion is not None:
            self._backend.end_motion(lost=False)
            self._end_motion(_MOVE_PREEMPTED)
        self._after_state.append(response(Command.STOP_MOVE, command_id, _SUCCESS))

    def answer(self, header: Header[Command], payload: bytes) -> bytes | None:
        """The reply to send now; None when it goes after the next state (it changes it)."""
        command, command_id = header.command, header.command_id
        if command is Command.GET_ROBOT_MODEL:
            return response(command, command_id, _SUCCESS, self._urdf)
        if command is Command.SET_COLLISION_BEHAVIOR:
            return response(command, command_id, self._set_collision_behavior(payload))
        if command is Command.AUTOMATIC_ERROR_RECOVERY:
            if self._motion is not None:
                return response(command, command_id, _NOT_POSSIBLE)
            try:
                self._backend.automatic_error_recovery()
            except ServiceError as exc:
                notice(f"automatic error recovery refused: {exc}")
                return response(command, command_id, _NOT_POSSIBLE)
            self._backend.end_motion(lost=False)  # recovered to idle: no motion runs
            self._after_state.append(response(command, command_id, _SUCCESS))
            return None
        if command in _REPORTED_SETTERS:
            values = doubles(payload, _REPORTED_SETTERS[command], command.name)
            if not np.isfinite(values).all():
                return response(command, command_id, _INVALID_ARGUMENT)
            notice(f"{command.name} accepted (reported, not emulated): {values.tolist()}")
            return response(command, command_id, _SUCCESS)
        if command is Command.MOVE:
            return self._start_motion(command_id, payload)
        if command is Command.STOP_MOVE:
            self._stop_motion(command_id)
            return None
        if command is Command.CONNECT:
            raise WireError("a second Connect on one connection")
        notice(f"{command.name} is not served; answered 'command not possible'")
        return response(command, command_id, _NOT_POSSIBLE)

    def _set_collision_behavior(self, payload: bytes) -> int:
        """The nominal thresholds (the sim has one set; the acceleration phase's are reported)."""
        arrays = doubles(payload, 52, "SetCollisionBehavior")
        sizes = (7, 7, 7, 7, 6, 6, 6, 6)
        parts = np.split(arrays, np.cumsum(sizes)[:-1])
        lower_acc, upper_acc, lower_torque, upper_torque = parts[:4]
        lower_force_acc, upper_force_acc, lower_force, upper_force = parts[4:]
        behavior = CollisionBehavior(lower_torque, upper_torque, lower_force, upper_force)
        try:
            self._backend.set_collision_behavior(behavior)
        except ValueError as exc:
            notice(f"SetCollisionBehavior refused: {exc}")
            return _INVALID_ARGUMENT
        if not (
            np.array_equal(lower_acc, lower_torque)
            and np.array_equal(upper_acc, upper_torque)
            and np.array_equal(lower_force_acc, lower_force)
            and np.array_equal(upper_force_acc, upper_force)
        ):
            notice("SetCollisionBehavior: the acceleration phase's thresholds are not emulated")
        return _SUCCESS
