"""Shared pieces of the recording tests: messages, a hand-driven clock, third-party readers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

from tankguard.protocol import codec, messages
from tankguard.recording import McapWriter, WriterOptions

STATE_TOPIC = "tankguard/panda/state"
COMMAND_TOPIC = "tankguard/panda/command"
STATE_TYPE = codec.typename_of(messages.RobotState)
COMMAND_TYPE = codec.typename_of(messages.TorqueCommand)
START_NS = 1_700_000_000_000_000_000  # [ns] a wall-clock-like epoch, as the recorder gets
TICK_NS = 1_000_000  # [ns] 1 kHz: one state and one command per tick


class Written(NamedTuple):
    """What a test handed to the writer."""

    topic: str
    typename: str
    log_time_ns: int
    payload: bytes
    seq: int


class Decoded(NamedTuple):
    """What a third-party reader gave back, reduced to what the tests compare."""

    topic: str
    log_time_ns: int
    seq: int
    vector: tuple[float, ...]  # q of a RobotState, tau_d of a TorqueCommand
    payload: bytes


class HandClock:
    """The writer's clock, advanced by the test: flushing becomes deterministic."""

    def __init__(self) -> None:
        self.now_ns = 0

    def __call__(self) -> int:
        return self.now_ns


def state_payload(seq: int) -> bytes:
    """A RobotState whose q encodes seq, so a decoded message can be checked field by field."""
    state = messages.RobotState(
        seq=seq,
        time=seq * TICK_NS,
        q=np.arange(7, dtype=np.float64) + 0.001 * seq,
        dq=np.full(7, -0.5 * seq),
        tau_j=np.linspace(-1.0, 1.0, 7) * seq,
        control_command_success_rate=1.0,
    )
    state.current_errors.joint_reflex = seq % 2 == 1
    return codec.encode(state)


def command_payload(seq: int) -> bytes:
    """A TorqueCommand whose tau_d encodes seq."""
    return codec.encode(messages.TorqueCommand(seq=seq, tau_d=np.linspace(0.0, 1.0, 7) * (seq + 1)))


def expected_vector(topic: str, seq: int) -> tuple[float, ...]:
    """The vector field written for (topic, seq)."""
    if topic == STATE_TOPIC:
        return tuple(float(x) for x in np.arange(7, dtype=np.float64) + 0.001 * seq)
    return tuple(float(x) for x in np.linspace(0.0, 1.0, 7) * (seq + 1))


def write_run(
    path: Path,
    ticks: int,
    *,
    options: WriterOptions | None = None,
    clock: HandClock | None = None,
) -> list[Written]:
    """Record `ticks` ticks of state + command, the writer's clock following the log times."""
    clock = clock if clock is not None else HandClock()
    written: list[Written] = []
    with McapWriter(path, options, clock=clock) as writer:
        for seq in range(ticks):
            t = START_NS + seq * TICK_NS
            clock.now_ns = seq * TICK_NS
            for topic, typename, payload, log_time in (
                (STATE_TOPIC, STATE_TYPE, state_payload(seq), t),
                (COMMAND_TOPIC, COMMAND_TYPE, command_payload(seq), t + 300_000),
            ):
                writer.write(topic, typename, payload, log_time)
                written.append(Written(topic, typename, log_time, payload, seq))
    return written


def read_with_rosbags(path: Path) -> list[Decoded]:
    """Every message as rosbags' AnyReader decodes it, with the typestore built from the file."""
    out: list[Decoded] = []
    with AnyReader([path]) as reader:
        for connection, timestamp, raw in reader.messages():
            message: Any = reader.deserialize(raw, connection.msgtype)
            vector = message.q if connection.msgtype == STATE_TYPE else message.tau_d
            out.append(
                Decoded(
                    connection.topic,
                    timestamp,
                    int(message.seq),
                    tuple(float(x) for x in vector),
                    bytes(raw),
                )
            )
    return out


def read_with_mcap_ros2(path: Path) -> list[Decoded]:
    """Every message as mcap's reader with mcap_ros2's decoder gives it, in log-time order."""
    out: list[Decoded] = []
    with path.open("rb") as stream:
        reader: Any = make_reader(stream, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
            vector = decoded.q if schema.name == STATE_TYPE else decoded.tau_d
            out.append(
                Decoded(
                    channel.topic,
                    message.log_time,
                    int(decoded.seq),
                    tuple(float(x) for x in vector),
                    bytes(message.data),
                )
            )
    return out


READERS: dict[str, Callable[[Path], list[Decoded]]] = {
    "rosbags": read_with_rosbags,
    "mcap_ros2": read_with_mcap_ros2,
}


def seqs_by_topic(decoded: list[Decoded]) -> dict[str, list[int]]:
    """The sequence numbers read per topic, in the order read."""
    out: dict[str, list[int]] = {}
    for message in decoded:
        out.setdefault(message.topic, []).append(message.seq)
    return out


@dataclass(frozen=True)
class Recording:
    """A finished test recording and what went into it."""

    path: Path
    ticks: int
    written: list[Written]
