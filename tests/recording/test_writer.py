"""The recorder's MCAP writer, checked with the third-party readers it promises to satisfy."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosReliability

from tankguard.protocol import codec
from tankguard.protocol.messages import TorqueCommand
from tankguard.recording import (
    DEFAULT_FLUSH_INTERVAL_NS,
    DURABILITY_NS,
    MessageRejectedError,
    MissingDataError,
    OutputExistsError,
    RecordingConfigError,
    RecordingSink,
    UnknownTypeError,
    WriterOptions,
    WriterStateError,
    count_messages,
    read_messages,
    recording_time_range,
    recover,
)
from tankguard.recording import McapWriter as Writer

from .helpers import (
    COMMAND_TOPIC,
    COMMAND_TYPE,
    READERS,
    START_NS,
    STATE_TOPIC,
    STATE_TYPE,
    TICK_NS,
    HandClock,
    Recording,
    command_payload,
    expected_vector,
    seqs_by_topic,
    state_payload,
    write_run,
)


@pytest.mark.parametrize("reader", sorted(READERS))
def test_third_party_readers_decode_every_message_unchanged(
    recording: Recording, reader: str
) -> None:
    decoded = READERS[reader](recording.path)

    every_seq = list(range(recording.ticks))
    assert seqs_by_topic(decoded) == {STATE_TOPIC: every_seq, COMMAND_TOPIC: every_seq}
    written = {(w.topic, w.seq): w for w in recording.written}
    for message in decoded:
        sent = written[message.topic, message.seq]
        assert message.payload == sent.payload
        assert message.log_time_ns == sent.log_time_ns
        assert message.vector == pytest.approx(expected_vector(message.topic, message.seq))


def test_rosbags_sees_the_ros2_profile_types_and_qos(recording: Recording) -> None:
    with AnyReader([recording.path]) as reader:
        by_topic = {c.topic: c for c in reader.connections}
        assert {t: c.msgtype for t, c in by_topic.items()} == {
            STATE_TOPIC: STATE_TYPE,
            COMMAND_TOPIC: COMMAND_TYPE,
        }
        assert {t: c.msgcount for t, c in by_topic.items()} == {
            STATE_TOPIC: recording.ticks,
            COMMAND_TOPIC: recording.ticks,
        }
        for connection in by_topic.values():
            ext: Any = connection.ext
            assert ext.serialization_format == "cdr"
            (qos,) = ext.offered_qos_profiles
            assert qos.reliability is QosReliability.RELIABLE
        # A nested type (Errors inside RobotState) came from the file's own schema text.
        raw = next(raw for c, _, raw in reader.messages() if c.topic == STATE_TOPIC)
        state: Any = reader.deserialize(raw, STATE_TYPE)
        assert type(state).__module__.startswith("rosbags")
        assert state.current_errors.joint_reflex is False


def test_file_is_indexed_ros2_profile_with_per_channel_sequences(recording: Recording) -> None:
    with recording.path.open("rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary: Any = reader.get_summary()
        assert summary is not None
        assert summary.statistics.message_count == 2 * recording.ticks
        # The default 50 ms interval cut 0.4 s of log time into ~8 chunks, each under 50 ms.
        assert len(summary.chunk_indexes) >= 7
        for index in summary.chunk_indexes:
            assert index.message_end_time - index.message_start_time <= 50 * TICK_NS
        for schema in summary.schemas.values():
            assert schema.encoding == "ros2msg"
            assert schema.data.decode() == codec.schema_text(schema.name)
        for channel in summary.channels.values():
            assert channel.message_encoding == "cdr"
            assert "offered_qos_profiles" in channel.metadata
        sequences: dict[str, list[int]] = {}
        for _, channel, message in reader.iter_messages(log_time_order=True):
            sequences.setdefault(channel.topic, []).append(message.sequence)
            assert message.publish_time == message.log_time
    assert sequences == {t: list(range(recording.ticks)) for t in (STATE_TOPIC, COMMAND_TOPIC)}


def test_own_readers_give_log_time_order_and_counts(tmp_path: Path) -> None:
    path = tmp_path / "order.mcap"
    # Received out of order (two subscribers' threads): read back sorted by log time.
    times = [START_NS + dt for dt in (5, 1, 4, 2, 3, 0)]
    with Writer(path) as writer:
        for i, t in enumerate(times):
            writer.write(STATE_TOPIC, STATE_TYPE, state_payload(i), t, publish_time_ns=t - 7)
        assert writer.counts() == {STATE_TOPIC: len(times)}
    read = list(read_messages(path))
    assert [m.log_time_ns for m in read] == sorted(times)
    assert all(m.typename == STATE_TYPE and m.topic == STATE_TOPIC for m in read)
    assert {m.payload for m in read} == {state_payload(i) for i in range(len(times))}
    assert count_messages(path) == {STATE_TOPIC: len(times)}
    assert [m.topic for m in read_messages(path, topics=[COMMAND_TOPIC])] == []
    with path.open("rb") as stream:
        publish = [m.publish_time for _, _, m in make_reader(stream).iter_messages()]
    assert sorted(publish) == sorted(t - 7 for t in times)


def test_a_protocol_message_is_written_under_its_own_type(tmp_path: Path) -> None:
    path = tmp_path / "typed.mcap"
    command = TorqueCommand(seq=3, tau_d=np.arange(7.0))
    with Writer(path) as writer:
        writer.write_message(COMMAND_TOPIC, command, START_NS)
    (message,) = read_messages(path)
    assert message.typename == codec.typename_of(TorqueCommand)
    assert message.payload == codec.encode(command)
    np.testing.assert_array_equal(codec.decode(message.payload, TorqueCommand).tau_d, command.tau_d)


def test_writes_hand_a_chunk_to_the_kernel_once_it_is_due(tmp_path: Path) -> None:
    """What makes a SIGKILL cheap: the file on disk, read while the writer is open, has every
    message older than the flush interval."""
    path, copy = tmp_path / "live.mcap", tmp_path / "copy.mcap"
    clock = HandClock()
    interval = 20 * TICK_NS
    with Writer(path, WriterOptions(flush_interval_ns=interval), clock=clock) as writer:
        for seq in range(100):
            clock.now_ns = seq * TICK_NS
            writer.write(STATE_TOPIC, STATE_TYPE, state_payload(seq), START_NS + seq * TICK_NS)
            if seq % 10 == 9:
                report = recover(path, copy, overwrite=True)
                kept = report.messages_per_topic.get(STATE_TOPIC, 0)
                # Flushes at seq 20, 41, 62, 83: what is missing is younger than the interval.
                assert seq + 1 - kept <= interval // TICK_NS
                assert report.truncated


def test_flush_if_due_covers_a_pause_in_the_traffic(tmp_path: Path) -> None:
    path, copy = tmp_path / "pause.mcap", tmp_path / "copy.mcap"
    clock = HandClock()
    with Writer(path, clock=clock) as writer:
        for seq in range(3):
            writer.write(STATE_TOPIC, STATE_TYPE, state_payload(seq), START_NS + seq)
        assert writer.unflushed
        # The timer fires before the interval is up: nothing to do yet.
        assert not writer.flush_if_due(DEFAULT_FLUSH_INTERVAL_NS - 1)
        assert recover(path, copy, overwrite=True).message_count == 0
        assert writer.flush_if_due(DEFAULT_FLUSH_INTERVAL_NS)
        assert not writer.unflushed
        assert recover(path, copy, overwrite=True).message_count == 3
        assert not writer.flush_if_due(DURABILITY_NS)  # nothing pending
    assert not writer.flush_if_due()  # a timer firing after close is harmless


def test_a_topic_that_changes_type_gets_its_own_channel(tmp_path: Path) -> None:
    path = tmp_path / "retyped.mcap"
    with Writer(path) as writer:
        writer.write("tankguard/panda/x", STATE_TYPE, state_payload(0), START_NS)
        writer.write("tankguard/panda/x", COMMAND_TYPE, command_payload(0), START_NS)
        writer.write("tankguard/panda/x", STATE_TYPE, state_payload(1), START_NS + 1)
    assert [m.typename for m in read_messages(path)] == [STATE_TYPE, COMMAND_TYPE, STATE_TYPE]
    with AnyReader([path]) as reader:
        assert sorted(c.msgtype for c in reader.connections) == sorted([COMMAND_TYPE, STATE_TYPE])


def test_unknown_type_is_refused_with_the_known_ones_named(tmp_path: Path) -> None:
    path = tmp_path / "unknown.mcap"
    with Writer(path) as writer:
        with pytest.raises(UnknownTypeError, match="tankguard_msgs/msg/RobotState"):
            writer.write("tankguard/x", "std_msgs/msg/String", b"\x00\x01\x00\x00", START_NS)
        writer.write(STATE_TOPIC, STATE_TYPE, state_payload(0), START_NS)
    assert count_messages(path) == {STATE_TOPIC: 1}


def test_bad_arguments_are_refused_without_damaging_the_chunk(tmp_path: Path) -> None:
    path = tmp_path / "bad.mcap"
    with Writer(path) as writer:
        writer.write(STATE_TOPIC, STATE_TYPE, state_payload(0), START_NS)
        with pytest.raises(MessageRejectedError, match="log_time_ns=-1"):
            writer.write(STATE_TOPIC, STATE_TYPE, state_payload(1), -1)
        with pytest.raises(MessageRejectedError, match="publish_time_ns"):
            writer.write(STATE_TOPIC, STATE_TYPE, state_payload(1), START_NS, 1 << 64)
        with pytest.raises(MessageRejectedError, match="integer"):
            writer.write(STATE_TOPIC, STATE_TYPE, state_payload(1), 1.7e18)  # type: ignore[arg-type]
        with pytest.raises(MessageRejectedError, match="str"):
            writer.write(STATE_TOPIC, STATE_TYPE, "not bytes", START_NS)  # type: ignore[arg-type]
        writer.write(STATE_TOPIC, STATE_TYPE, memoryview(state_payload(2)), START_NS + 2)
    assert [m.payload for m in read_messages(path)] == [state_payload(0), state_payload(2)]


def test_lifecycle(tmp_path: Path) -> None:
    path = tmp_path / "life.mcap"
    writer: RecordingSink = Writer(path)  # what the recorder service is given
    assert isinstance(writer, Writer)
    assert not path.exists()  # the constructor does no I/O
    with pytest.raises(WriterStateError, match="not open"):
        writer.write(STATE_TOPIC, STATE_TYPE, state_payload(0), START_NS)
    with writer:
        assert path.stat().st_size > 0  # magic and header are on disk at once
        with pytest.raises(WriterStateError, match="already open"):
            writer.open()
    writer.close()  # idempotent
    with pytest.raises(WriterStateError, match="closed"):
        writer.write(STATE_TOPIC, STATE_TYPE, state_payload(0), START_NS)
    with pytest.raises(WriterStateError, match="closed"):
        writer.flush()
    assert count_messages(path) == {}

    with pytest.raises(OutputExistsError, match="overwrite=True"), Writer(path):
        pass
    with Writer(path, WriterOptions(overwrite=True)) as writer:
        writer.write(STATE_TOPIC, STATE_TYPE, state_payload(0), START_NS)
    assert count_messages(path) == {STATE_TOPIC: 1}


def test_an_exception_in_the_with_block_still_leaves_a_complete_file(tmp_path: Path) -> None:
    path = tmp_path / "crash.mcap"

    def failing_service() -> None:
        with Writer(path) as writer:
            writer.write(STATE_TOPIC, STATE_TYPE, state_payload(0), START_NS)
            raise RuntimeError("service failed")

    with pytest.raises(RuntimeError, match="service failed"):
        failing_service()
    assert count_messages(path) == {STATE_TOPIC: 1}


@pytest.mark.parametrize(
    ("options", "match"),
    [
        ({"flush_interval_ns": 200_000_000}, "100 ms"),
        ({"flush_interval_ns": 0}, "1 ms"),
        ({"chunk_size": 10}, "4096"),
        ({"compression": "zstd"}, "NONE, LZ4, ZSTD"),
    ],
)
def test_options_are_validated(options: dict[str, object], match: str) -> None:
    with pytest.raises(RecordingConfigError, match=match):
        WriterOptions(**options)  # type: ignore[arg-type]


def test_size_limit_closes_chunks_when_the_clock_stands_still(tmp_path: Path) -> None:
    path = tmp_path / "big.mcap"
    clock = HandClock()  # never advances: only the size limit can close a chunk
    write_run(path, 200, options=WriterOptions(chunk_size=64 * 1024), clock=clock)
    with path.open("rb") as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    # 200 ticks of ~1.6 KB states and ~0.1 KB commands: ~340 KB in chunks of 64 KB, each
    # overshooting by at most the message that crossed the limit (and two channel records).
    assert len(summary.chunk_indexes) >= 5
    for index in summary.chunk_indexes:
        assert index.uncompressed_size < 64 * 1024 + 2 * 1024


def test_a_read_may_start_at_a_log_time_and_a_file_tells_its_span(recording: Recording) -> None:
    middle = START_NS + (recording.ticks // 2) * TICK_NS
    later = list(read_messages(recording.path, start_ns=middle))
    expected = sorted(w.log_time_ns for w in recording.written if w.log_time_ns >= middle)
    assert [m.log_time_ns for m in later] == expected  # across chunks: the index skips
    first, last = (
        min(w.log_time_ns for w in recording.written),
        max(w.log_time_ns for w in recording.written),
    )
    assert recording_time_range(recording.path) == (first, last)


def test_a_file_without_messages_has_no_span(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    with Writer(path):
        pass
    with pytest.raises(MissingDataError, match="holds no message"):
        recording_time_range(path)
