"""Bundles (Bundle.msg): many messages of one key as one, and back, bytes unchanged."""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from tankguard.protocol.errors import DecodeError
from tankguard.protocol.messages import Bundle

__all__ = ["BundleError", "bundle", "unbundle"]


class BundleError(DecodeError):
    """A Bundle's lists do not agree: its messages cannot be told apart."""


def bundle(type_name: str, log_times: Sequence[int], payloads: Sequence[bytes]) -> Bundle:
    """One Bundle of payloads (CDR of type_name), each made at its log time [ns]."""
    if len(log_times) != len(payloads):
        raise ValueError(f"{len(log_times)} log times for {len(payloads)} payloads")
    return Bundle(
        type_name=type_name,
        log_times=np.array(log_times, dtype=np.int64),
        sizes=np.array([len(p) for p in payloads], dtype=np.uint32),
        payloads=np.frombuffer(b"".join(payloads), dtype=np.uint8),
    )


def unbundle(message: Bundle) -> Iterator[tuple[int, memoryview]]:
    """Each message's (log time [ns], CDR bytes); BundleError, before any, if they disagree."""
    sizes = message.sizes.astype(np.int64)
    if len(sizes) != len(message.log_times):
        raise BundleError(f"{len(message.log_times)} log times for {len(sizes)} messages")
    if int(sizes.sum()) != len(message.payloads):
        raise BundleError(
            f"the sizes add up to {int(sizes.sum())} bytes, the payloads hold "
            f"{len(message.payloads)}"
        )
    data = memoryview(message.payloads.tobytes())
    ends = np.cumsum(sizes)
    for log_time, end, size in zip(
        message.log_times.tolist(), ends.tolist(), sizes.tolist(), strict=True
    ):
        yield log_time, data[end - size : end]
