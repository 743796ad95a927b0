"""`tankguard replay`: a recording published back onto zenoh with its timing.

Each message goes out on its recorded topic with its recorded payload, tagged with the encoding
the services use (application/cdr;<type>), so a recorder, a detector or an analysis client
cannot tell it from the live run. Message i is sent at start + (log_time_i - log_time_0) / rate
(rate 1: real time; rate 0: as fast as possible). Alone, replay is the hub (it listens, as the
robot-server does); with --connect it joins a running hub. It can wait for services' liveliness
tokens first (--await), so nothing is sent before they subscribe.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from tankguard.protocol.codec import MESSAGE_CLASSES, typename_of
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME
from tankguard.protocol.transport import TransportConfig, TypedPublisher
from tankguard.recording import read_messages
from tankguard.services.errors import ServiceConfigError
from tankguard.services.runtime import ServiceRuntime, await_tokens

__all__ = ["ReplayConfig", "ReplayStats", "main", "replay"]

SERVICE = "replay"
_CLASSES: Final = {typename_of(cls): cls for cls in MESSAGE_CLASSES}
_AWAIT_S: Final = 30.0


@dataclass(frozen=True)
class ReplayConfig:
    """recording: the MCAP file; rate: speed-up over the recorded timing (0: no waiting);
    await_services: liveliness tokens (service names) to wait for before the first message."""

    recording: Path
    robot_name: str = DEFAULT_ROBOT_NAME
    rate: float = 1.0
    await_services: tuple[str, ...] = ()
    transport: TransportConfig = field(default_factory=TransportConfig)

    def __post_init__(self) -> None:
        if not (self.rate >= 0.0 and self.rate < float("inf")):
            raise ServiceConfigError(f"replay rate must be >= 0 (0: no waiting), got {self.rate}")
        secure = self.transport.secure
        if secure is not None and self.robot_name != secure.replay_robot:
            # The hub would drop every message in silence: say so before the first.
            raise ServiceConfigError(
                f"under the secure profile a replay may publish only as robot "
                f"{secure.replay_robot!r} (zenoh.secure.replay_robot), not {self.robot_name!r}:"
                f" pass --robot-name {secure.replay_robot}"
            )


@dataclass
class ReplayStats:
    """published: messages sent; skipped: per type name, messages of types we cannot tag."""

    published: int = 0
    skipped: dict[str, int] = field(default_factory=dict)


def replay(
    runtime: ServiceRuntime,
    path: str | os.PathLike[str],
    rate: float,
    *,
    sleep: Callable[[float], None] = time.sleep,
) -> ReplayStats:
    """Publish the recording at path on runtime's session; stops early if runtime.stop is set."""
    stats = ReplayStats()
    publishers: dict[str, TypedPublisher] = {}
    first_log: int | None = None
    start = time.monotonic()
    try:
        for message in read_messages(path):
            if runtime.stop.is_set():
                break
            cls = _CLASSES.get(message.typename)
            if cls is None:
                stats.skipped[message.typename] = stats.skipped.get(message.typename, 0) + 1
                continue
            if first_log is None:
                first_log = message.log_time_ns
            if rate > 0.0:
                due = start + (message.log_time_ns - first_log) * 1e-9 / rate
                wait = due - time.monotonic()
                if wait > 0.0:
                    sleep(wait)
            publisher = publishers.get(message.topic)
            if publisher is None:
                publisher = TypedPublisher(runtime.session, message.topic, cls, realtime=False)
                publishers[message.topic] = publisher
            publisher.put_raw(message.payload)
            stats.published += 1
    finally:
        for publisher in publishers.values():
            publisher.undeclare()
    return stats


def _await_services(runtime: ServiceRuntime, names: tuple[str, ...]) -> None:
    deadline = time.monotonic() + _AWAIT_S
    missing = await_tokens(
        runtime.session,
        runtime.keys.alive_prefix,
        set(names),
        lambda: time.monotonic() < deadline and not runtime.stop.is_set(),
    )
    if missing and not runtime.stop.is_set():
        raise ServiceConfigError(
            f"replay: no liveliness from {', '.join(sorted(missing))} within {_AWAIT_S:.0f} s"
        )


def main(config: ReplayConfig) -> int:
    """Replay until the recording ends or SIGINT/SIGTERM; the exit code."""
    # Checked before the session opens: a wrong file fails at once, by name.
    read_messages(config.recording)
    stats = ReplayStats()

    def loop() -> None:
        nonlocal stats
        _await_services(runtime, config.await_services)
        stats = replay(runtime, config.recording, config.rate)

    with ServiceRuntime(SERVICE, config.robot_name, config.transport) as runtime:
        code = runtime.run(loop)
    skipped = ", ".join(f"{name or '(no schema)'} x{n}" for name, n in stats.skipped.items())
    print(
        f"{SERVICE}: published {stats.published} messages of {config.recording}"
        + (f"; not ours, not sent: {skipped}" if skipped else ""),
        file=sys.stderr,
    )
    return code
