"""The MCAP ROS 2 profile as tankguard writes it, and the one place mcap's Writer is configured.

A file is readable by rosbags' AnyReader (which refuses any profile but ``ros2``), by mcap_ros2's
decoder and by Foxglove when: the header profile is ``ros2``, each schema is ``ros2msg`` text
with its dependencies, each channel's message encoding is ``cdr`` and carries the
``offered_qos_profiles`` metadata that rosbag2 writes.
"""

from __future__ import annotations

import sys
from enum import Enum
from typing import IO, Final

from mcap.writer import CompressionType, IndexType, Writer

from tankguard import __version__

__all__ = [
    "LIBRARY",
    "MAGIC",
    "MESSAGE_ENCODING",
    "OFFERED_QOS_PROFILES",
    "PROFILE",
    "SCHEMA_ENCODING",
    "Compression",
    "channel_metadata",
    "make_mcap_writer",
]

PROFILE: Final = "ros2"
SCHEMA_ENCODING: Final = "ros2msg"
MESSAGE_ENCODING: Final = "cdr"
LIBRARY: Final = f"tankguard/{__version__}"
MAGIC: Final = b"\x89MCAP0\r\n"

# rosbag2 (Jazzy, metadata version 9) writes a YAML list of the publishers' QoS profiles, with
# durations of rclcpp::Duration::max() for "infinite". Zenoh has no QoS to report, so this is
# the profile `ros2 bag play` should republish with: reliable, volatile, keep last 10. rosbags
# parses it into one Qos (an empty string would parse to no profile at all, which `ros2 bag
# play` answers with a warning and its own defaults).
_INFINITE: Final = "\n    sec: 9223372036\n    nsec: 854775807"
OFFERED_QOS_PROFILES: Final = (
    "- history: keep_last\n"
    "  depth: 10\n"
    "  reliability: reliable\n"
    "  durability: volatile\n"
    f"  deadline:{_INFINITE}\n"
    f"  lifespan:{_INFINITE}\n"
    "  liveliness: automatic\n"
    f"  liveliness_lease_duration:{_INFINITE}\n"
    "  avoid_ros_namespace_conventions: false"
)


def channel_metadata() -> dict[str, str]:
    """The metadata of every channel tankguard writes (a fresh dict: mcap keeps a reference)."""
    return {"offered_qos_profiles": OFFERED_QOS_PROFILES}


class Compression(Enum):
    """Chunk compression; the value is the MCAP chunk record's compression string."""

    NONE = ""
    LZ4 = "lz4"
    ZSTD = "zstd"


_MCAP_COMPRESSION: Final = {
    Compression.NONE: CompressionType.NONE,
    Compression.LZ4: CompressionType.LZ4,
    Compression.ZSTD: CompressionType.ZSTD,
}

# mcap's Writer closes a chunk by itself once it exceeds chunk_size, but then leaves the bytes in
# the stream's buffer. Chunks are closed only by our flush (which also flushes the stream), so
# mcap's own limit is set out of reach.
_NEVER: Final = sys.maxsize


def make_mcap_writer(
    stream: IO[bytes],
    compression: Compression,
    *,
    profile: str = PROFILE,
    library: str = LIBRARY,
    chunk_size: int | None = None,
) -> Writer:
    """An mcap Writer, started, that chunks, indexes and checksums everything.

    Chunk CRCs are on so that ``recover`` can tell a damaged chunk from a good one.
    chunk_size: [bytes] let mcap close chunks at this size; None: only ``flush()`` closes them.
    """
    writer = Writer(
        stream,
        chunk_size=_NEVER if chunk_size is None else chunk_size,
        compression=_MCAP_COMPRESSION[compression],
        index_types=IndexType.ALL,
        repeat_channels=True,
        repeat_schemas=True,
        use_chunking=True,
        use_statistics=True,
        use_summary_offsets=True,
        enable_crcs=True,
    )
    writer.start(profile=profile, library=library)
    return writer
