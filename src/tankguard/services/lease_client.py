"""A controller's hold on the robot: claim it, attach the lease, release it.

Use as a context manager on an open session: entering declares the lease liveliness token and
claims the robot (LeaseError naming the holder when another controller has it); every command
put with `attachment` and every query sent through `get` or `query` carries the lease; leaving
releases the robot (a safe stop) and withdraws the token. A process that dies without leaving
ends its lease with its token, and the robot answers that as a lost controller.
"""

from __future__ import annotations

import contextlib
import sys
import time
from types import TracebackType
from typing import Final

import zenoh

from tankguard.protocol.codec import encode
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import LeaseReply, LeaseRequest, ServiceReply
from tankguard.services.errors import LeaseError
from tankguard.services.queries import read_answer, read_reply

__all__ = ["RobotLease"]

_CLAIM_TIMEOUT_S: Final = 10.0
_QUERY_TIMEOUT_S: Final = 10.0
_RELEASE_TIMEOUT_S: Final = 1.0
# The token and the claim travel separately: the robot may see the claim first.
_TOKEN_RETRY_S: Final = 0.02


class RobotLease:
    """The lease of one robot, held by one session under a holder name unique to it;
    claim_timeout_s: how long a claim waits for the robot's answer."""

    def __init__(
        self,
        session: zenoh.Session,
        keys: RobotKeys,
        service: str,
        claim_timeout_s: float = _CLAIM_TIMEOUT_S,
    ) -> None:
        self._session = session
        self._claim_timeout_s = claim_timeout_s
        self._keys = keys
        self.holder = f"{service}-{session.zid()}"
        self._token: zenoh.LivelinessToken | None = None
        self._secret: bytes | None = None

    def __enter__(self) -> RobotLease:
        self._token = self._session.liveliness().declare_token(self._keys.lease(self.holder))
        try:
            self._secret = self._claim()
        except BaseException:
            self._withdraw()
            raise
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self.release()
        finally:
            self._withdraw()

    @property
    def attachment(self) -> bytes:
        """The lease's bytes, to attach to every command."""
        if self._secret is None:
            raise LeaseError(f"{self.holder} does not hold the robot {self._keys.name!r}")
        return self._secret

    def _claim(self) -> bytes:
        request = encode(LeaseRequest(holder=self.holder))
        deadline = time.monotonic() + self._claim_timeout_s
        while True:
            answer = self._claim_once(request)
            if answer.success:
                return bytes.fromhex(answer.lease)
            if not answer.error.startswith("NoLeaseTokenError") or time.monotonic() > deadline:
                raise LeaseError(f"the robot {self._keys.name!r} refused the claim: {answer.error}")
            time.sleep(_TOKEN_RETRY_S)

    def _claim_once(self, request: bytes) -> LeaseReply:
        key, timeout_s = self._keys.claim, self._claim_timeout_s
        for reply in self._session.get(key, payload=request, timeout=timeout_s):
            return read_reply(reply, LeaseReply)
        raise LeaseError(f"no robot answered {key} within {timeout_s:g} s")

    def get(self, key: str, payload: bytes, timeout_s: float) -> zenoh.Handler[zenoh.Reply]:
        """Send a query carrying the lease; its replies come through the handler."""
        return self._session.get(
            key, payload=payload, attachment=self.attachment, timeout=timeout_s
        )

    def query(
        self, key: str, payload: bytes = b"", timeout_s: float = _QUERY_TIMEOUT_S
    ) -> ServiceReply:
        """A robot query carrying the lease, waited for: the robot's answer."""
        for reply in self.get(key, payload, timeout_s):
            return read_answer(reply)
        return ServiceReply(False, f"no robot answered {key} within {timeout_s:.0f} s")

    def release(self) -> None:
        """Give the robot back (it stops safely); a robot that is gone is told nothing."""
        secret, self._secret = self._secret, None
        if secret is None:
            return
        try:
            replies = list(
                self._session.get(self._keys.release, attachment=secret, timeout=_RELEASE_TIMEOUT_S)
            )
        except zenoh.ZError:
            return  # the session is closed: the token, and with it the lease, is gone
        for reply in replies:
            answer = read_answer(reply)
            if not answer.success:
                print(f"{self.holder}: release refused: {answer.error}", file=sys.stderr)

    def _withdraw(self) -> None:
        token, self._token = self._token, None
        if token is not None:
            # When the session closed first, the token went with it.
            with contextlib.suppress(zenoh.ZError):
                token.undeclare()
