"""The columnar reader against the message reader: same messages, same order, same values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from tankguard.protocol import codec, messages
from tankguard.recording import (
    Compression,
    DamagedFileError,
    WriterOptions,
    read_messages,
)
from tankguard.recording.columns import read_tables

from .helpers import STATE_TYPE, write_run


@pytest.mark.parametrize("compression", list(Compression))
def test_tables_hold_what_read_messages_gives(tmp_path: Path, compression: Compression) -> None:
    path = tmp_path / "run.mcap"
    # Small chunks: many of them, so their order and boundaries matter.
    write_run(path, 300, options=WriterOptions(chunk_size=4096, compression=compression))
    recording = read_tables(path, [messages.RobotState, messages.TorqueCommand, messages.TankState])
    states = recording.tables[messages.RobotState]
    expected = [m for m in read_messages(path) if m.typename == STATE_TYPE]
    assert list(states.log_time_ns) == [m.log_time_ns for m in expected]
    assert states.records is not None
    for row, message in zip(states.records, expected, strict=True):
        decoded = codec.decode(message.payload, messages.RobotState)
        assert row["seq"] == decoded.seq
        np.testing.assert_array_equal(row["q"], decoded.q)
        assert row["current_errors.joint_reflex"] == decoded.current_errors.joint_reflex
    assert len(recording.tables[messages.TankState]) == 0
    assert recording.counts == {STATE_TYPE: 300, codec.typename_of(messages.TorqueCommand): 300}


def test_a_file_without_a_chunk_index_is_read_the_slow_way(tmp_path: Path) -> None:
    path = tmp_path / "unchunked.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream, use_chunking=False)
        writer.start(profile="ros2")
        schema = writer.register_schema(
            STATE_TYPE, "ros2msg", codec.schema_text(STATE_TYPE).encode()
        )
        channel = writer.register_channel("tankguard/panda/state", "cdr", schema)
        for seq in (0, 1, 2):
            payload = codec.encode(messages.RobotState(seq=seq, time=seq))
            writer.add_message(channel, log_time=seq, data=payload, publish_time=seq)
        writer.finish()
    states = read_tables(path, [messages.RobotState]).tables[messages.RobotState]
    assert states.records is not None
    assert list(states.records["seq"]) == [0, 1, 2]


def test_a_payload_of_the_wrong_size_is_damage(tmp_path: Path) -> None:
    path = tmp_path / "foreign.mcap"
    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2")
        schema = writer.register_schema(STATE_TYPE, "ros2msg", b"")
        channel = writer.register_channel("tankguard/panda/state", "cdr", schema)
        writer.add_message(channel, log_time=0, data=b"\x00\x01\x00\x00short", publish_time=0)
        writer.finish()
    with pytest.raises(DamagedFileError, match="RobotState payload is not"):
        read_tables(path, [messages.RobotState])
