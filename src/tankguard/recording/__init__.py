"""MCAP recording with the ROS 2 profile: the recorder's writer, recovery, small readers.

Plain Python, no zenoh: the recorder service hands each received sample to ``McapWriter.write``
as (key expression, type name, CDR bytes, receive time [ns]) and calls ``flush_if_due`` on a
timer. Files are readable by rosbags' AnyReader, mcap_ros2 and Foxglove; a killed recorder's
file is repaired by ``recover``.
"""

from tankguard.recording.errors import (
    DamagedFileError,
    EmptyFileError,
    MessageRejectedError,
    MissingDataError,
    NotBagError,
    NotMcapError,
    OutputExistsError,
    RecordingConfigError,
    RecordingError,
    UnknownTypeError,
    WriterStateError,
)
from tankguard.recording.profile import (
    MESSAGE_ENCODING,
    OFFERED_QOS_PROFILES,
    PROFILE,
    SCHEMA_ENCODING,
    Compression,
)
from tankguard.recording.reader import (
    RecordedMessage,
    count_messages,
    read_messages,
    recording_time_range,
)
from tankguard.recording.recover import Damage, RecoveryReport, recover
from tankguard.recording.sink import RecordingSink
from tankguard.recording.writer import (
    DEFAULT_FLUSH_INTERVAL_NS,
    DURABILITY_NS,
    McapWriter,
    WriterOptions,
    tankguard_schemas,
)

__all__ = [
    "DEFAULT_FLUSH_INTERVAL_NS",
    "DURABILITY_NS",
    "MESSAGE_ENCODING",
    "OFFERED_QOS_PROFILES",
    "PROFILE",
    "SCHEMA_ENCODING",
    "Compression",
    "Damage",
    "DamagedFileError",
    "EmptyFileError",
    "McapWriter",
    "MessageRejectedError",
    "MissingDataError",
    "NotBagError",
    "NotMcapError",
    "OutputExistsError",
    "RecordedMessage",
    "RecordingConfigError",
    "RecordingError",
    "RecordingSink",
    "RecoveryReport",
    "UnknownTypeError",
    "WriterOptions",
    "WriterStateError",
    "count_messages",
    "read_messages",
    "recording_time_range",
    "recover",
    "tankguard_schemas",
]
