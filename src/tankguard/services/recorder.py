"""The recorder service: every message under tankguard/** into one MCAP file, bytes unchanged.

The type of each sample comes from its encoding ("application/cdr;<type name>"), so the recorder
needs no table of keys; a Bundle is written as the messages it carries, on its key. A sample
that does not name a tankguard type, or a malformed one, is counted and reported, never
silently dropped. A timer flushes the open chunk so that a SIGKILL loses at most 100 ms.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import zenoh

from tankguard.protocol.bundles import unbundle
from tankguard.protocol.codec import decode, typename_of
from tankguard.protocol.errors import DecodeError
from tankguard.protocol.keys import ALL, DEFAULT_ROBOT_NAME
from tankguard.protocol.messages import Bundle
from tankguard.protocol.transport import TransportConfig, typename_from_encoding
from tankguard.protocol.validation import boolean, path, reraised, string
from tankguard.recording import (
    DURABILITY_NS,
    McapWriter,
    RecordingSink,
    UnknownTypeError,
    WriterOptions,
)
from tankguard.services.errors import ServiceConfigError
from tankguard.services.runtime import ServiceRuntime

__all__ = ["RecorderConfig", "main", "run_recorder"]

SERVICE = "recorder"
_FLUSH_PERIOD_S: Final = DURABILITY_NS / 4e9  # well inside the writer's flush budget
_QUEUE: Final = 1 << 16  # zenoh's FIFO; when full it pushes back rather than drop
_BUNDLE: Final = typename_of(Bundle)


@dataclass(frozen=True)
class RecorderConfig:
    """output: the MCAP file; key: what to record; overwrite: replace an existing file."""

    robot_name: str = DEFAULT_ROBOT_NAME
    output: Path = Path("recordings/run.mcap")
    key: str = ALL
    overwrite: bool = False
    transport: TransportConfig = field(default_factory=TransportConfig)

    def __post_init__(self) -> None:
        with reraised(ServiceConfigError.from_validation):
            string("recorder.robot_name", self.robot_name)
            # A TOML table gives a string, a flag a path.
            object.__setattr__(self, "output", path("recorder.output", self.output))
            boolean("recorder.overwrite", self.overwrite)


def _flush_periodically(sink: RecordingSink, stop: threading.Event) -> None:
    while not stop.wait(_FLUSH_PERIOD_S):
        sink.flush_if_due()


def run_recorder(runtime: ServiceRuntime, sink: RecordingSink, key: str) -> None:
    """Write every sample on key to sink until the session closes, draining what is queued."""
    subscriber = runtime.session.declare_subscriber(key, zenoh.handlers.FifoChannel(_QUEUE))
    runtime.announce_alive()
    flusher = threading.Thread(
        target=_flush_periodically, args=(sink, runtime.stop), name="recorder-flush", daemon=True
    )
    flusher.start()
    skipped: dict[str, int] = {}
    receive = subscriber.handler.recv
    try:
        _record_until_closed(receive, sink, skipped)
    finally:
        for topic, n in sorted(skipped.items()):
            print(f"{SERVICE}: {n} message(s) on {topic} not recorded", file=sys.stderr)


def _write_bundle(sink: RecordingSink, topic: str, payload: bytes) -> None:
    """Each message of a Bundle on its key, at its own log time (DecodeError if malformed)."""
    message = decode(payload, Bundle)
    for log_time, data in unbundle(message):
        sink.write(topic, message.type_name, data, log_time)


def _record_until_closed(
    receive: Callable[[], zenoh.Sample], sink: RecordingSink, skipped: dict[str, int]
) -> None:
    while True:  # ends when the closed session's queue is empty (zenoh.ZError)
        sample = receive()
        topic = str(sample.key_expr)
        typename = typename_from_encoding(sample.encoding)
        try:
            if typename is None:
                raise UnknownTypeError(f"encoding {sample.encoding} names no CDR type")
            if typename == _BUNDLE:
                _write_bundle(sink, topic, sample.payload.to_bytes())
            else:
                sink.write(topic, typename, sample.payload.to_bytes(), time.time_ns())
        except (UnknownTypeError, DecodeError) as exc:
            skipped[topic] = skipped.get(topic, 0) + 1
            if skipped[topic] == 1:  # every one is counted; the first of a topic is told
                print(
                    f"{SERVICE}: not recording {topic}: {type(exc).__name__}: {exc}",
                    file=sys.stderr,
                    flush=True,
                )


def main(config: RecorderConfig) -> int:
    """Record until SIGINT/SIGTERM; the file is complete and indexed when it returns."""
    config.output.parent.mkdir(parents=True, exist_ok=True)
    options = WriterOptions(overwrite=config.overwrite)
    with (
        McapWriter(config.output, options) as writer,
        ServiceRuntime(SERVICE, config.robot_name, config.transport) as runtime,
    ):
        code = runtime.run(lambda: run_recorder(runtime, writer, config.key))
    counts = ", ".join(f"{topic}: {n}" for topic, n in sorted(writer.counts().items()))
    print(f"{SERVICE}: wrote {config.output} ({counts or 'no messages'})", file=sys.stderr)
    return code
