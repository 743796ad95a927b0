"""Recovery of truncated and corrupt recordings into files both third-party readers accept."""

from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import breakup_chunk

from tankguard.recording import (
    Compression,
    Damage,
    DamagedFileError,
    EmptyFileError,
    NotMcapError,
    OutputExistsError,
    WriterOptions,
    count_messages,
    read_messages,
    recover,
)

from .helpers import COMMAND_TOPIC, READERS, STATE_TOPIC, Recording, Written, write_run


class Layout:
    """Where the records of a complete file are: chunks, their messages, the summary."""

    def __init__(self, path: Path) -> None:
        self.data = path.read_bytes()
        with path.open("rb") as stream:
            summary: Any = make_reader(stream).get_summary()
        self.chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
        self.summary_start = int.from_bytes(self.data[-37 + 9 : -37 + 17], "little")
        self.counts = []
        for index in self.chunks:
            start = index.chunk_start_offset + 9
            body = self.data[start : index.chunk_start_offset + index.chunk_length]
            chunk = Chunk.read(ReadDataStream(io.BytesIO(body)))
            self.counts.append(sum(isinstance(r, Message) for r in breakup_chunk(chunk)))

    def chunk_end(self, i: int) -> int:
        """Offset just past chunk i and its message indexes."""
        c = self.chunks[i]
        return int(c.chunk_start_offset + c.chunk_length + c.message_index_length)

    def messages_before(self, cut: int) -> int:
        """How many messages lie in chunks that end (with their indexes or not) before cut."""
        return sum(
            n
            for c, n in zip(self.chunks, self.counts, strict=True)
            if c.chunk_start_offset + c.chunk_length <= cut
        )


def cut_file(source: Path, cut: int, target: Path) -> Path:
    target.write_bytes(source.read_bytes()[:cut])
    return target


def assert_prefix_in_both_readers(path: Path, written: list[Written], n: int) -> None:
    """Both readers read exactly the first n written messages, bytes unchanged, no seq gap."""
    expected = sorted(written[:n], key=lambda w: w.log_time_ns)
    for name, read in READERS.items():
        decoded = read(path)
        assert [
            (m.topic, m.seq, m.payload) for m in sorted(decoded, key=lambda m: m.log_time_ns)
        ] == [(w.topic, w.seq, w.payload) for w in expected], name
        for topic in (STATE_TOPIC, COMMAND_TOPIC):
            seqs = sorted(m.seq for m in decoded if m.topic == topic)
            assert seqs == list(range(len(seqs))), (name, topic)


CUTS: dict[str, Callable[[Layout], int]] = {
    "after the header": lambda lay: int(lay.chunks[0].chunk_start_offset),
    "inside a record head": lambda lay: int(lay.chunks[3].chunk_start_offset) + 4,
    "mid first chunk": lambda lay: int(
        lay.chunks[0].chunk_start_offset + lay.chunks[0].chunk_length // 2
    ),
    "between chunks": lambda lay: lay.chunk_end(2),
    "mid fourth chunk": lambda lay: int(lay.chunks[3].chunk_start_offset) + 100,
    "mid message index": lambda lay: lay.chunk_end(3) - 5,
    "in the summary": lambda lay: lay.summary_start + 10,
    "before the closing magic": lambda lay: len(lay.data) - 1,
}


@pytest.mark.parametrize("where", sorted(CUTS))
def test_truncated_file_recovers_a_prefix_both_readers_accept(
    recording: Recording, tmp_path: Path, where: str
) -> None:
    layout = Layout(recording.path)
    cut = CUTS[where](layout)
    damaged = cut_file(recording.path, cut, tmp_path / "cut.mcap")
    with pytest.raises(DamagedFileError, match="recover"):
        count_messages(damaged)
    with pytest.raises(DamagedFileError, match="recover"):
        read_messages(damaged)

    report = recover(damaged, tmp_path / "fixed.mcap")

    expected = layout.messages_before(cut)
    assert report.truncated
    assert report.damage is Damage.TRUNCATED
    assert report.message_count == expected
    assert report.damage_offset is not None
    assert report.damage_offset <= cut
    assert report.data_complete == (cut > layout.summary_start)
    assert report.input_size == cut
    assert report.profile == "ros2"
    assert_prefix_in_both_readers(report.destination, recording.written, expected)
    if expected:
        assert report.last_log_time_ns == max(w.log_time_ns for w in recording.written[:expected])
        assert report.messages_per_topic == count_messages(report.destination)


def test_complete_file_is_copied_through(recording: Recording, tmp_path: Path) -> None:
    report = recover(recording.path, tmp_path / "copy.mcap")

    assert report.damage is Damage.NONE
    assert report.damage_offset is None
    assert report.data_complete
    assert not report.truncated
    assert dict(report.messages_per_topic) == {
        STATE_TOPIC: recording.ticks,
        COMMAND_TOPIC: recording.ticks,
    }
    assert "complete" in report.describe()
    assert_prefix_in_both_readers(report.destination, recording.written, len(recording.written))

    def everything(path: Path) -> list[tuple[Any, ...]]:
        with path.open("rb") as stream:
            reader: Any = make_reader(stream)
            return [
                (
                    s.name,
                    s.encoding,
                    s.data,
                    c.topic,
                    c.message_encoding,
                    c.metadata,
                    m.log_time,
                    m.publish_time,
                    m.sequence,
                    m.data,
                )
                for s, c, m in reader.iter_messages(log_time_order=True)
            ]

    assert everything(report.destination) == everything(recording.path)
    with report.destination.open("rb") as stream:
        assert make_reader(stream).get_header().profile == "ros2"


@pytest.mark.parametrize("compression", list(Compression))
def test_corrupt_chunk_ends_the_recovery_before_it(
    tmp_path: Path, compression: Compression
) -> None:
    path = tmp_path / "run.mcap"
    written = write_run(path, 300, options=WriterOptions(compression=compression))
    layout = Layout(path)
    damaged = bytearray(layout.data)
    chunk = layout.chunks[3]
    # One flipped bit in the chunk's payload bytes: only its CRC (or lz4/zstd) can tell.
    damaged[chunk.chunk_start_offset + chunk.chunk_length - 20] ^= 0x10
    (tmp_path / "bad.mcap").write_bytes(bytes(damaged))
    with pytest.raises(DamagedFileError, match="recover"):
        list(read_messages(tmp_path / "bad.mcap"))

    report = recover(tmp_path / "bad.mcap", tmp_path / "fixed.mcap")

    assert report.damage is Damage.CORRUPT
    assert report.damage_offset == chunk.chunk_start_offset
    assert "CHUNK" in report.detail
    assert report.message_count == sum(layout.counts[:3])
    assert_prefix_in_both_readers(report.destination, written, report.message_count)


def test_garbage_opcode_is_corruption(recording: Recording, tmp_path: Path) -> None:
    layout = Layout(recording.path)
    damaged = bytearray(layout.data)
    damaged[layout.chunks[2].chunk_start_offset] = 0x00
    (tmp_path / "bad.mcap").write_bytes(bytes(damaged))

    report = recover(tmp_path / "bad.mcap", tmp_path / "fixed.mcap")

    assert report.damage is Damage.CORRUPT
    assert "opcode 0x00" in report.detail
    assert report.message_count == sum(layout.counts[:2])


def test_random_bytes_are_not_mcap(tmp_path: Path) -> None:
    path = tmp_path / "noise.mcap"
    path.write_bytes(np.random.default_rng(7).bytes(4096))
    for call in (
        lambda: recover(path, tmp_path / "out.mcap"),
        lambda: count_messages(path),
        lambda: read_messages(path),
    ):
        with pytest.raises(NotMcapError, match="not an MCAP file"):
            call()
    assert not (tmp_path / "out.mcap").exists()
    assert not (tmp_path / "out.mcap.partial").exists()


def test_empty_file_is_a_named_error(tmp_path: Path) -> None:
    path = tmp_path / "empty.mcap"
    path.touch()
    for call in (
        lambda: recover(path, tmp_path / "out.mcap"),
        lambda: count_messages(path),
        lambda: read_messages(path),
    ):
        with pytest.raises(EmptyFileError, match="empty"):
            call()


def test_a_file_cut_inside_its_magic_recovers_to_an_empty_recording(tmp_path: Path) -> None:
    path = tmp_path / "stub.mcap"
    path.write_bytes(b"\x89MCA")

    report = recover(path, tmp_path / "out.mcap")

    assert report.truncated
    assert report.damage_offset == 0
    assert report.message_count == 0
    for read in READERS.values():
        assert read(report.destination) == []


def test_output_is_never_the_input_nor_overwritten_unasked(
    recording: Recording, tmp_path: Path
) -> None:
    with pytest.raises(OutputExistsError, match="its input"):
        recover(recording.path, recording.path, overwrite=True)
    other = tmp_path / "other.mcap"
    other.write_bytes(b"keep me")
    with pytest.raises(OutputExistsError, match="overwrite=True"):
        recover(recording.path, other)
    assert other.read_bytes() == b"keep me"
    assert recover(recording.path, other, overwrite=True).damage is Damage.NONE
