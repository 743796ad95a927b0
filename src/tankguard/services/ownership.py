"""Who may command the robot: one lease holder at a time, as libfranka allows one client.

A controller declares a liveliness token ``tankguard/<robot>/lease/<holder>`` and claims the
robot naming that holder; it gets a random lease that it attaches to every command and query.
The lease ends with an explicit release or with the token: zenoh withdraws a token when its
session closes or its process dies (the kernel closes the socket), so a killed controller ends
its lease at once. The robot-server's loop takes the changes (take_events) and reacts:
a new lease starts a motion, a lost one is a communication_constraints_violation.

Plain state behind a lock, no zenoh: zenoh's callback threads and the loop both call it.
"""

from __future__ import annotations

import secrets
import threading
from dataclasses import dataclass
from typing import Final

from tankguard.services.errors import NoLeaseTokenError, NotOwnerError, RobotClaimedError

__all__ = ["LEASE_BYTES", "Lease", "LeaseEvent", "Ownership"]

LEASE_BYTES: Final = 16


@dataclass(frozen=True, slots=True)
class Lease:
    """A holder's name and the secret it attaches."""

    holder: str
    secret: bytes


@dataclass(frozen=True, slots=True)
class LeaseEvent:
    """A lease began (ended False) or ended; lost: it ended with its holder's token."""

    lease: Lease
    ended: bool
    lost: bool = False


class Ownership:
    """The lease of one robot and the lease tokens its network holds."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._tokens: set[str] = set()
        self._lease: Lease | None = None
        self._events: list[LeaseEvent] = []
        # Read without the lock by the loop each tick: a bool and a reference are atomic.
        self.pending = False

    @property
    def holder(self) -> str | None:
        """Who holds the robot now, if anyone."""
        lease = self._lease
        return lease.holder if lease is not None else None

    def owns(self, secret: bytes | None) -> bool:
        """Whether an attachment is the current lease (the per-command check: no lock)."""
        lease = self._lease
        return (
            lease is not None
            and secret is not None
            and secrets.compare_digest(secret, lease.secret)
        )

    def token_appeared(self, holder: str) -> None:
        """A lease liveliness token was declared."""
        with self._lock:
            self._tokens.add(holder)

    def token_vanished(self, holder: str) -> bool:
        """A lease token was withdrawn; True if it ended the lease."""
        with self._lock:
            self._tokens.discard(holder)
            lease = self._lease
            if lease is None or lease.holder != holder:
                return False
            self._end(lease, lost=True)
            return True

    def claim(self, holder: str) -> Lease:
        """A new lease for holder; RobotClaimedError while one is held, NoLeaseTokenError
        when holder keeps no token (its lease could never end with it)."""
        with self._lock:
            if self._lease is not None:
                raise RobotClaimedError(
                    f"the robot is held by {self._lease.holder!r}: it must release it or end"
                )
            if holder not in self._tokens:
                raise NoLeaseTokenError(
                    f"no liveliness token for {holder!r}: declare the lease token first"
                )
            lease = Lease(holder, secrets.token_bytes(LEASE_BYTES))
            self._lease = lease
            self._events.append(LeaseEvent(lease, ended=False))
            self.pending = True
            return lease

    def release(self, secret: bytes | None) -> Lease:
        """End the lease whose secret this is; NotOwnerError for any other."""
        with self._lock:
            lease = self._lease
            if lease is None or secret is None or not secrets.compare_digest(secret, lease.secret):
                raise NotOwnerError(self.refusal())
            self._end(lease, lost=False)
            return lease

    def refusal(self) -> str:
        """Why a session without the lease is refused."""
        holder = self.holder
        return f"held by {holder!r}" if holder is not None else "nobody holds the robot: claim it"

    def take_events(self) -> list[LeaseEvent]:
        """The changes since the last call, oldest first."""
        with self._lock:
            events, self._events = self._events, []
            self.pending = False
            return events

    def _end(self, lease: Lease, *, lost: bool) -> None:
        self._lease = None
        self._events.append(LeaseEvent(lease, ended=True, lost=lost))
        self.pending = True
