"""The seam between the recorder service and whatever stores its messages."""

from __future__ import annotations

from typing import Protocol

__all__ = ["RecordingSink"]


class RecordingSink(Protocol):
    """What the recorder service calls; McapWriter is the implementation, a list can be another.

    write: record one received message (bytes unchanged; times [ns]).
    flush_if_due: called on a timer so that a pause in the traffic does not hold data back;
        returns True if it wrote anything.
    """

    def write(
        self,
        topic: str,
        typename: str,
        payload: bytes | bytearray | memoryview,
        log_time_ns: int,
        publish_time_ns: int | None = None,
    ) -> None:
        """Record one message."""

    def flush_if_due(self, now_ns: int | None = None) -> bool:
        """Write out what has waited long enough; True if something was written."""
