"""The controller's side of the gripper: a task's gripper actions as non-blocking queries.

The thesis's control node raised a flag for its gripper node at phase boundaries; here the
controller sends the request and keeps commanding the arm while the hand works (a blocking
call would stall the 1 kHz loop, and in lock-step the hand only moves as the loop ticks).
"""

from __future__ import annotations

import sys
from typing import Final

import zenoh

from tankguard.control.gripper_request import request_payload
from tankguard.control.task_schema import GripperAction
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import ServiceReply
from tankguard.services.lease_client import RobotLease
from tankguard.services.queries import read_answer

__all__ = ["GripperClient"]

_TIMEOUT_S: Final = 60.0


class GripperClient:
    """Sends gripper actions (with the robot's lease) and collects their answers without
    blocking."""

    def __init__(self, lease: RobotLease, keys: RobotKeys, service: str) -> None:
        self._lease = lease
        self._keys = keys
        self._service = service
        self._pending: list[tuple[GripperAction, zenoh.Handler[zenoh.Reply]]] = []

    def request(self, action: GripperAction) -> None:
        """Send an action; its answer comes back through poll()."""
        key, payload = request_payload(self._keys, action)
        replies = self._lease.get(key, payload, _TIMEOUT_S)
        self._pending.append((action, replies))

    def poll(self) -> list[tuple[GripperAction, ServiceReply]]:
        """The answers that have arrived since the last poll."""
        done: list[tuple[GripperAction, ServiceReply]] = []
        waiting = []
        for action, replies in self._pending:
            try:
                reply = replies.try_recv()
            except zenoh.ZError:  # finished without an answer: nobody serves the gripper
                done.append((action, ServiceReply(False, "no gripper answered")))
                continue
            if reply is None:
                waiting.append((action, replies))
            else:
                done.append((action, read_answer(reply)))
        self._pending = waiting
        for action, answer in done:
            outcome = "done" if answer.success else f"failed: {answer.error}"
            print(f"{self._service}: gripper {action.action} {outcome}", file=sys.stderr)
        return done
