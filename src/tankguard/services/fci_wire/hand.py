"""The emulated Franka Hand behind its own port (1338) of the robot's address.

One client at a time. Homing, Move and Grasp start the sim hand's action and are answered when
it ends: SUCCESS, or UNSUCCESSFUL (libfranka returns False) with the reason told on stderr. A
request the hand refuses (a width or speed out of range) is answered FAIL at once and leaves the
running action alone; a new action or a Stop preempts the running one, which is answered ABORTED
(libfranka raises "Command aborted!"). The state goes to the client's UDP port every 16 ticks
(62.5 Hz), its message id the robot's tick.
"""

from __future__ import annotations

import socket
from collections.abc import Callable
from typing import Final

from tankguard.backends.sim import SimHand
from tankguard.protocol.messages import GripperGrasp, GripperMove
from tankguard.services.fci_wire.connection import notice
from tankguard.services.fci_wire.hand_packets import (
    GRASP_DOUBLES,
    HAND_STATE,
    MOVE_DOUBLES,
    HandCommand,
    HandStatus,
    hand_response,
)
from tankguard.services.fci_wire.packets import Header, WireError, doubles
from tankguard.sim_robot.errors import GripperCommandError

__all__ = ["HandSession"]

_STATE_EVERY_TICKS: Final = 16
_TEMPERATURE: Final = 0  # [degC] the sim's hand has none


class HandSession:
    """One client of the hand: its TCP connection and the UDP port it named."""

    def __init__(
        self, hand: SimHand, conn: socket.socket, udp: socket.socket, target: tuple[str, int]
    ) -> None:
        self.conn = conn
        self._hand = hand
        self._udp = udp
        self._target = target
        self._running: tuple[HandCommand, int] | None = None  # the action awaiting its reply

    def close(self) -> None:
        self.conn.close()
        self._udp.close()

    def answer(self, header: Header[HandCommand], payload: bytes) -> None:
        """Start the action the message asks for (WireError on a malformed one)."""
        command, hand = header.command, self._hand
        if command is HandCommand.HOMING:
            self._start(header, hand.start_homing)
        elif command is HandCommand.MOVE:
            width, speed = doubles(payload, MOVE_DOUBLES, "Move")
            self._start(header, lambda: hand.start_move(GripperMove(width, speed)))
        elif command is HandCommand.GRASP:
            width, inner, outer, speed, force = doubles(payload, GRASP_DOUBLES, "Grasp")
            grasp = GripperGrasp(width, speed, force, inner, outer)
            self._start(header, lambda: hand.start_grasp(grasp))
        elif command is HandCommand.STOP:
            self._start(header, hand.stop)
        else:
            raise WireError("a second Connect on one connection")

    def _start(self, header: Header[HandCommand], start: Callable[[], None]) -> None:
        try:
            start()
        except GripperCommandError as exc:
            notice(f"the hand refused a {header.command.name}: {exc}")
            self._reply(header.command, header.command_id, HandStatus.FAIL)
            return
        if self._running is not None:
            self._reply(*self._running, HandStatus.ABORTED)
        self._running = (header.command, header.command_id)

    def on_tick(self, tick: int, time_ns: int) -> None:
        """After the robot's tick: the running action's reply if it ended, the state if due."""
        result = self._hand.poll()
        if result is not None and self._running is not None:
            success, error = result
            if not success:
                notice(f"the hand's {self._running[0].name} was unsuccessful: {error}")
            status = HandStatus.SUCCESS if success else HandStatus.UNSUCCESSFUL
            self._reply(*self._running, status)
            self._running = None
        if tick % _STATE_EVERY_TICKS == 0:
            state = self._hand.state(time_ns)
            packet = HAND_STATE.pack(
                tick & 0xFFFFFFFF, state.width, state.max_width, state.is_grasped, _TEMPERATURE
            )
            self._udp.sendto(packet, self._target)

    def _reply(self, command: HandCommand, command_id: int, status: HandStatus) -> None:
        self.conn.sendall(hand_response(command, command_id, status))
