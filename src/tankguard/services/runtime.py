"""What every service process shares: a session, a liveliness token, a clean shutdown.

zenoh's blocking receive releases the GIL but cannot be interrupted by a signal, so a service's
loop runs in a worker thread while the main thread waits for SIGINT/SIGTERM; stopping closes the
session, which wakes the worker's receive with an error that ends its loop.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from types import FrameType, TracebackType

import zenoh

from tankguard.protocol.errors import EXPECTED_ERRORS, report_error
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.transport import TransportConfig, open_session
from tankguard.services.errors import ServiceError
from tankguard.services.timing import name_this_thread

__all__ = ["ServiceRuntime", "await_tokens"]


def await_tokens(
    session: zenoh.Session, prefix: str, names: set[str], keep_waiting: Callable[[], bool]
) -> set[str]:
    """Wait for the liveliness tokens prefix/<name>; the names still missing when
    keep_waiting() says to stop (it may also raise, e.g. on a deadline)."""
    tokens = session.liveliness().declare_subscriber(
        f"{prefix}/*", zenoh.handlers.FifoChannel(64), history=True
    )
    missing = set(names)
    try:
        while missing and keep_waiting():
            sample = tokens.handler.try_recv()
            if sample is None:
                time.sleep(0.01)
            elif sample.kind == zenoh.SampleKind.PUT:
                missing.discard(str(sample.key_expr).rsplit("/", 1)[-1])
    finally:
        tokens.undeclare()
    return missing


class ServiceRuntime:
    """A service's session and lifecycle; use as a context manager, then call run(loop)."""

    def __init__(self, service: str, robot: str, transport: TransportConfig) -> None:
        self.service = service
        self.keys = RobotKeys(robot)
        self._transport = transport
        self._session: zenoh.Session | None = None
        self._token: zenoh.LivelinessToken | None = None
        self.stop = threading.Event()
        self._failure: BaseException | None = None

    def __enter__(self) -> ServiceRuntime:
        self._session = open_session(self._transport)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def session(self) -> zenoh.Session:
        """The open session."""
        if self._session is None:
            raise ServiceError(f"{self.service}: the session is not open (use `with`)")
        return self._session

    def announce_alive(self) -> None:
        """Declare this service's liveliness token; call once its subscriptions exist."""
        self._token = self.session.liveliness().declare_token(self.keys.alive(self.service))

    def close(self) -> None:
        """Close the session (idempotent); wakes any receive blocked on it."""
        session, self._session = self._session, None
        if session is not None:
            session.close()

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        self.stop.set()

    def run(self, loop: Callable[[], None], before_close: Callable[[], None] | None = None) -> int:
        """Run loop in a worker until it returns or a signal arrives; the exit code.
        before_close runs on a signal while the session is still open (a lease's release)."""

        def worker() -> None:
            name_this_thread(f"{self.service[:10]}-loop")
            try:
                loop()
            except zenoh.ZError as exc:
                if not self.stop.is_set():
                    self._failure = exc
            except BaseException as exc:  # reported by the main thread, never lost
                self._failure = exc
            finally:
                self.stop.set()

        previous = {
            sig: signal.signal(sig, self._on_signal) for sig in (signal.SIGINT, signal.SIGTERM)
        }
        thread = threading.Thread(target=worker, name=f"{self.service}-loop", daemon=True)
        thread.start()
        try:
            while not self.stop.wait(0.5):
                pass
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        if thread.is_alive():
            if before_close is not None:
                before_close()
            self.close()
            thread.join(timeout=5.0)
        if self._failure is None:
            return 0
        if isinstance(self._failure, EXPECTED_ERRORS):
            report_error(self.service, self._failure)
            return 1
        raise self._failure
