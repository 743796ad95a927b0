"""Small readers of recorded MCAP files: messages in log-time order, counts per topic.

They use mcap's seeking reader (the chunk index, so a long recording is not scanned to count
it), with chunk CRCs checked: a flipped bit is an error, not a silently different payload. A
file that is truncated or corrupt raises DamagedFileError: run ``recover`` on it first.
"""

from __future__ import annotations

import os
import struct
from collections.abc import Collection, Iterator
from pathlib import Path
from typing import IO, Final, NamedTuple

import zstandard
from mcap.exceptions import McapError
from mcap.reader import make_reader

from tankguard.recording.errors import (
    DamagedFileError,
    EmptyFileError,
    MissingDataError,
    NotMcapError,
)
from tankguard.recording.profile import MAGIC

__all__ = [
    "MCAP_READ_ERRORS",
    "RecordedMessage",
    "count_messages",
    "open_checked",
    "read_messages",
    "recording_time_range",
]

# What mcap's reader raises on bytes it cannot make sense of: its own errors, CRC mismatches
# and bad UTF-8 (ValueError), short fields (struct.error), unknown channel ids (KeyError),
# lz4 (RuntimeError) and zstd failures.
MCAP_READ_ERRORS: Final = (
    McapError,
    ValueError,
    struct.error,
    KeyError,
    RuntimeError,
    zstandard.ZstdError,
)


class RecordedMessage(NamedTuple):
    """One recorded message.

    topic: the channel's topic (the zenoh key expression).
    typename: the ROS 2 type name of its schema ('' for a schemaless channel).
    log_time_ns: [ns] receive time (a bundled message's: when it was made).
    payload: the CDR bytes, as received.
    """

    topic: str
    typename: str
    log_time_ns: int
    payload: bytes


def open_checked(path: Path) -> IO[bytes]:
    """Open an MCAP file for reading, having checked both magics (so mcap's errors mean damage)."""
    stream = path.open("rb")
    try:
        head = stream.read(len(MAGIC))
        if not head:
            raise EmptyFileError(f"{path} is empty (0 bytes): not an MCAP file")
        if head != MAGIC:
            raise NotMcapError(
                f"{path} is not an MCAP file: it starts with {head!r}, not {MAGIC!r}"
            )
        size = stream.seek(0, os.SEEK_END)
        if size < 2 * len(MAGIC):
            raise DamagedFileError(f"{path} is truncated ({size} bytes); recover() it")
        stream.seek(-len(MAGIC), os.SEEK_END)
        if stream.read(len(MAGIC)) != MAGIC:
            raise DamagedFileError(
                f"{path} does not end with the MCAP magic: truncated (a killed recorder?); "
                "recover() it"
            )
        stream.seek(0)
    except BaseException:
        stream.close()
        raise
    return stream


def read_messages(
    path: str | os.PathLike[str],
    topics: Collection[str] | None = None,
    *,
    start_ns: int | None = None,
) -> Iterator[RecordedMessage]:
    """Iterate the messages of a complete MCAP file in log-time order (file order on ties).

    topics: only these topics; default: all. start_ns: only from this log time on (the
    file's index skips the chunks before it).
    Raises EmptyFileError / NotMcapError / DamagedFileError (a missing end) at once, and
    DamagedFileError during the iteration where the file stops making sense.
    """
    source = Path(path)
    # Checked eagerly, so a wrong file fails at the call, not at the first next().
    open_checked(source).close()
    return _iterate(source, None if topics is None else list(topics), start_ns)


def _iterate(
    source: Path, topics: list[str] | None, start_ns: int | None
) -> Iterator[RecordedMessage]:
    with open_checked(source) as stream:
        reader = make_reader(stream, validate_crcs=True)
        try:
            for schema, channel, message in reader.iter_messages(
                topics=topics, starting_at=start_ns, log_time_order=True
            ):
                yield RecordedMessage(
                    channel.topic,
                    "" if schema is None else schema.name,
                    message.log_time,
                    message.data,
                )
        except MCAP_READ_ERRORS as exc:
            raise DamagedFileError(f"{source} is damaged: {exc}; recover() it") from exc


def recording_time_range(path: str | os.PathLike[str]) -> tuple[int, int]:
    """The first and the last message's log time [ns] of a complete MCAP file (from its
    statistics, else by reading); MissingDataError when it holds no message."""
    source = Path(path)
    with open_checked(source) as stream:
        reader = make_reader(stream, validate_crcs=True)
        try:
            summary = reader.get_summary()
        except MCAP_READ_ERRORS as exc:
            raise DamagedFileError(f"{source} is damaged: {exc}; recover() it") from exc
    statistics = None if summary is None else summary.statistics
    if statistics is not None and statistics.message_count > 0:
        return statistics.message_start_time, statistics.message_end_time
    times = [message.log_time_ns for message in read_messages(source)]
    if not times:
        raise MissingDataError(f"{source} holds no message")
    return min(times), max(times)


def count_messages(path: str | os.PathLike[str]) -> dict[str, int]:
    """Messages per topic of a complete MCAP file, from its statistics when it has them.

    Every channel's topic is a key, with 0 for a channel without messages.
    """
    source = Path(path)
    counts: dict[str, int] = {}
    with open_checked(source) as stream:
        reader = make_reader(stream, validate_crcs=True)
        try:
            summary = reader.get_summary()
            if summary is not None and summary.statistics is not None:
                for channel in summary.channels.values():
                    counts[channel.topic] = 0
                for channel_id, n in summary.statistics.channel_message_counts.items():
                    counts[summary.channels[channel_id].topic] += n
                return counts
        except MCAP_READ_ERRORS as exc:
            raise DamagedFileError(f"{source} is damaged: {exc}; recover() it") from exc
    # No statistics (another writer's file): count by reading.
    for message in read_messages(source):
        counts[message.topic] = counts.get(message.topic, 0) + 1
    return counts
