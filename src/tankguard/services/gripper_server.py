"""The gripper service: franka_gripper's homing, move, grasp and stop as zenoh queries.

It lives in the robot-server's process because the emulated hand moves in the robot's physics:
a request starts an action, the robot's ticks carry it out, and the query is answered when it
ends (success or not, with the reason), as franka::Gripper's blocking calls return. A new
request preempts a running one, whose query is answered with failure. GripperState is
published every `publish_every` ticks and recorded like everything else. Only the robot's lease
holder may move the hand: `refused` answers anyone else's request (and says so).
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import zenoh

from tankguard.backends.seam import GripperBackend
from tankguard.protocol.codec import decode
from tankguard.protocol.errors import DecodeError
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import GripperGrasp, GripperMove, GripperState
from tankguard.protocol.transport import TypedPublisher
from tankguard.services.queries import answer, reply_error, request_bytes

__all__ = ["GripperServer"]


class GripperServer:
    """Queryables and the state publisher of one robot's hand; on_tick runs in the robot loop."""

    def __init__(
        self,
        session: zenoh.Session,
        keys: RobotKeys,
        backend: GripperBackend,
        lock: threading.Lock,
        publish_every: int,
        refused: Callable[[zenoh.Query], bool],
    ) -> None:
        self._backend = backend
        self._lock = lock  # the robot-server's: actions start between ticks, never inside one
        self._publish_every = publish_every
        self._refused = refused
        self._pending: zenoh.Query | None = None
        self._states = TypedPublisher(session, keys.gripper_state, GripperState, realtime=False)
        self._queryables = [
            session.declare_queryable(keys.gripper_homing, self._on_homing),
            session.declare_queryable(keys.gripper_move, self._on_move),
            session.declare_queryable(keys.gripper_grasp, self._on_grasp),
            session.declare_queryable(keys.gripper_stop, self._on_stop),
        ]

    def _start(self, query: zenoh.Query, start: Callable[[], None]) -> None:
        """Start an action and keep the query to answer when it ends; a request that does not
        decode or that the hand refuses is answered at once."""
        if self._refused(query):
            return
        try:
            with self._lock:
                start()
                previous, self._pending = self._pending, query
        except (DecodeError, ValueError) as exc:
            answer(query, False, reply_error(exc))
            return
        if previous is not None:
            answer(previous, False, "preempted by a newer gripper request")

    def _on_homing(self, query: zenoh.Query) -> None:
        self._start(query, self._backend.start_homing)

    def _on_move(self, query: zenoh.Query) -> None:
        self._start(
            query, lambda: self._backend.start_move(decode(request_bytes(query), GripperMove))
        )

    def _on_grasp(self, query: zenoh.Query) -> None:
        self._start(
            query, lambda: self._backend.start_grasp(decode(request_bytes(query), GripperGrasp))
        )

    def _on_stop(self, query: zenoh.Query) -> None:
        if self._refused(query):
            return
        with self._lock:
            self._backend.stop()
        answer(query, True)

    def on_tick(self, seq: int, time_ns: int) -> None:
        """After each robot tick (under the robot-server's lock): finish actions, publish."""
        result = self._backend.poll()
        if result is not None and self._pending is not None:
            query, self._pending = self._pending, None
            answer(query, *result)
        if seq % self._publish_every == 0:
            self._states.put(self._backend.state(time_ns))
