"""A publisher that sends its messages in bundles (Bundle.msg) of a fixed count.

For streams only the recorder needs at 1 kHz (the sim's truth, the loop's record): on
these VMs each message to another process costs its sender a socket write and a wake-up on the
other CPU, and the loop pays them on the CPUs it needs.
"""

from __future__ import annotations

import time
from typing import Final

import zenoh

from tankguard.protocol.bundles import bundle
from tankguard.protocol.codec import encode, typename_of
from tankguard.protocol.messages import Bundle
from tankguard.protocol.transport import TypedPublisher

__all__ = ["RECORD_BUNDLE_TICKS", "BundledPublisher"]

# Ticks a Bundle of the recorder's streams holds: the recording's lag (10 ms) and what a
# process killed at once loses of them.
RECORD_BUNDLE_TICKS: Final = 10


class BundledPublisher:
    """Messages of one type on key, published as a Bundle of every `count`; flush() sends the
    rest (at the end of a run: nothing is left behind). phase: the first bundle holds that many
    fewer, so that publishers of one loop given different phases flush on different ticks."""

    __slots__ = ("_count", "_due", "_log_times", "_payloads", "_publisher", "_type_name")

    def __init__(
        self, session: zenoh.Session, key: str, cls: type, count: int, phase: int = 0
    ) -> None:
        if count < 1:
            raise ValueError(f"a bundle holds at least one message, not {count}")
        if not 0 <= phase < count:
            raise ValueError(f"a bundle's phase is 0 to {count - 1}, not {phase}")
        self._type_name = typename_of(cls)
        self._publisher = TypedPublisher(session, key, Bundle, realtime=False)
        self._count = count
        self._due = count - phase
        self._log_times: list[int] = []
        self._payloads: list[bytes] = []

    def put(self, message: object) -> None:
        """Add one message, made now; publish the bundle when it is full."""
        self.put_encoded(encode(message))

    def put_encoded(self, payload: bytes) -> None:
        """Add one message already in CDR (the bytes sent or received in the loop), now."""
        self._log_times.append(time.time_ns())
        self._payloads.append(payload)
        if len(self._payloads) >= self._due:
            self.flush()

    def flush(self) -> None:
        """Publish what is waiting, if anything."""
        if self._payloads:
            self._publisher.put(bundle(self._type_name, self._log_times, self._payloads))
            self._log_times, self._payloads = [], []
            self._due = self._count
