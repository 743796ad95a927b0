"""The Franka Hand through pylibfranka's Gripper, behind the gripper server's GripperBackend.

pylibfranka holds the GIL through its blocking calls (a homing stalls every other thread of
the process for ~1 s, measured), so a worker thread would stall the robot's 1 kHz loop. The
Gripper lives in a worker process instead; requests and results cross a pipe that the robot
loop only ever polls. The hand takes one connection at a time, so the worker runs one request
after another: a stop sent during an action runs when the action has ended, and the state is
read between requests (every ~20 ms when idle).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import sys
from multiprocessing.connection import Connection
from typing import TYPE_CHECKING, Final, NamedTuple, TypeAlias

from tankguard.backends.errors import FciError
from tankguard.backends.fci.config import SERVICE
from tankguard.protocol.messages import GripperGrasp, GripperMove, GripperState

if TYPE_CHECKING:
    import pylibfranka

__all__ = ["FciHand", "open_hand"]

_IDLE_READ_S: Final = 0.02
_START_TIMEOUT_S: Final = 30.0  # a spawned interpreter imports pylibfranka and connects


class _Request(NamedTuple):
    """To the worker: run an action of the hand with its arguments."""

    action: str
    args: tuple[float, ...]


class _State(NamedTuple):
    """From the worker: the hand's state as last read."""

    width: float
    max_width: float
    is_grasped: bool


class _Result(NamedTuple):
    """From the worker: an action's end."""

    success: bool
    error: str


class _Failed(NamedTuple):
    """From the worker: it could not connect to the hand."""

    reason: str


_Reply: TypeAlias = _State | _Result | _Failed


def _act(gripper: pylibfranka.Gripper, request: _Request) -> bool:
    """Run one action (blocking: pylibfranka's calls return when the hand is done)."""
    match request.action:
        case "homing":
            return bool(gripper.homing())
        case "move":
            return bool(gripper.move(*request.args))
        case "grasp":
            return bool(gripper.grasp(*request.args))
        case "stop":
            return bool(gripper.stop())
        case other:
            raise RuntimeError(f"no hand action {other!r}")


def _serve(address: str, conn: Connection[_Reply, _Request]) -> None:
    """The worker: connect, then run requests and report states until the pipe closes."""
    import pylibfranka  # noqa: PLC0415 - only the worker needs it

    errors = (pylibfranka.NetworkException, pylibfranka.CommandException, RuntimeError)
    try:
        gripper = pylibfranka.Gripper(address)
    except errors as exc:
        conn.send(_Failed(f"{type(exc).__name__}: {exc}"))
        return
    try:
        while True:
            if conn.poll(_IDLE_READ_S):
                request = conn.recv()
                try:
                    conn.send(_Result(_act(gripper, request), ""))
                except errors as exc:
                    conn.send(_Result(False, f"{type(exc).__name__}: {exc}"))
            state = gripper.read_once()
            conn.send(_State(state.width, state.max_width, state.is_grasped))
    except pylibfranka.NetworkException as exc:  # the hand went away: told, then the end
        with contextlib.suppress(BrokenPipeError):
            conn.send(_Failed(f"the hand's connection was lost: {exc}"))
    except (EOFError, BrokenPipeError, KeyboardInterrupt):
        return


class FciHand:
    """The worker process as a GripperBackend; the robot loop only polls its pipe."""

    def __init__(self, conn: Connection[_Request, _Reply], first: GripperState) -> None:
        self._conn = conn
        self._state = first
        self._pending: list[str] = []  # actions sent whose results have not come back
        self._result: tuple[bool, str] | None = None

    def _send(self, name: str, *args: float) -> None:
        self._conn.send(_Request(name, args))
        self._pending.append(name)

    def start_homing(self) -> None:
        """Open fully and find the maximum width."""
        self._send("homing")

    def start_move(self, request: GripperMove) -> None:
        """Move to a width at a speed; the hand judges the values."""
        self._send("move", request.width, request.speed)

    def start_grasp(self, request: GripperGrasp) -> None:
        """Close until an object is held with the request's force."""
        self._send(
            "grasp",
            request.width,
            request.speed,
            request.force,
            request.epsilon_inner,
            request.epsilon_outer,
        )

    def stop(self) -> None:
        """Stop the hand (after the running action: the worker runs one at a time)."""
        self._send("stop")

    def poll(self) -> tuple[bool, str] | None:
        """The last action's result, once; stop's own result is not an action's."""
        while self._conn.poll():
            message = self._conn.recv()
            if isinstance(message, _State):
                self._state = GripperState(0, *message)
            elif isinstance(message, _Failed):  # the worker's end: no more states or results
                print(f"{SERVICE}: {message.reason}", file=sys.stderr, flush=True)
                if self._pending:
                    self._pending.clear()
                    self._result = (False, message.reason)
            elif isinstance(message, _Result):
                name = self._pending.pop(0)
                # Only the newest action's result answers a query: the server has answered
                # older ones as preempted.
                if name != "stop" and all(n == "stop" for n in self._pending):
                    self._result = (message.success, message.error)
        result, self._result = self._result, None
        return result

    def state(self, time_ns: int) -> GripperState:
        """The hand's last state read by the worker, stamped now."""
        return GripperState(
            time_ns, self._state.width, self._state.max_width, self._state.is_grasped
        )


def open_hand(address: str) -> FciHand:
    """Start the worker and connect the hand at address; FciError when it cannot."""
    context = multiprocessing.get_context("spawn")  # no fork of zenoh's threads
    pipe: tuple[Connection[_Request, _Reply], Connection[_Reply, _Request]] = context.Pipe()
    ours, theirs = pipe
    # Daemonic: it ends with the robot-server, and on its own when the pipe closes.
    process = context.Process(target=_serve, args=(address, theirs), name="fci-hand", daemon=True)
    process.start()
    theirs.close()
    silent = _Failed(f"no answer within {_START_TIMEOUT_S:.0f} s")
    message = ours.recv() if ours.poll(_START_TIMEOUT_S) else silent
    if not isinstance(message, _State):
        process.join(timeout=5.0)
        why = message.reason if isinstance(message, _Failed) else f"it answered {message}"
        raise FciError(f"no Franka Hand at {address} (gripper port 1338): {why}")
    return FciHand(ours, GripperState(0, *message))
