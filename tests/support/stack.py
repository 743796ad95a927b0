"""Real services on loopback zenoh: subprocesses, client sessions, bounded waits (no sleeps)."""

from __future__ import annotations

import dataclasses
import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

import zenoh

from tankguard.protocol.codec import decode
from tankguard.protocol.transport import (
    Role,
    TransportConfig,
    free_loopback_endpoint,
    open_session,
)
from tankguard.services import launcher

M = TypeVar("M")
WAIT_S = 30.0  # generous: a service imports MuJoCo and builds its model before it listens


def tankguard_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "tankguard.cli", *args]


@contextmanager
def service(*args: str) -> Iterator[subprocess.Popen[bytes]]:
    """A tankguard service as a process; SIGTERM (then SIGKILL) when the block ends."""
    process = subprocess.Popen(tankguard_command(*args))
    try:
        yield process
    finally:
        stop(process)


def stop(
    process: subprocess.Popen[Any], sig: signal.Signals = signal.SIGTERM, timeout: float = 10.0
) -> None:
    """Signal a process that still runs and wait for it; SIGKILL if it outlives timeout [s]."""
    if process.poll() is not None:
        return
    process.send_signal(sig)
    try:
        process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait()


@contextmanager
def client(endpoint: str) -> Iterator[zenoh.Session]:
    with _closing(open_session(TransportConfig(role=Role.CLIENT, connect=(endpoint,)))) as s:
        yield s


@contextmanager
def hub(endpoint: str) -> Iterator[zenoh.Session]:
    """A session listening on endpoint, as the robot-server's (its own puts reach it too)."""
    with _closing(open_session(TransportConfig(role=Role.HUB, listen=(endpoint,)))) as s:
        yield s


@contextmanager
def _closing(session: zenoh.Session) -> Iterator[zenoh.Session]:
    try:
        yield session
    finally:
        session.close()


def receive(
    subscriber: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]],
    cls: type[M],
    timeout_s: float = WAIT_S,
    where: Callable[[M], bool] = lambda _: True,
) -> M:
    """The next message of cls on subscriber that satisfies where, within timeout_s."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        sample = subscriber.handler.try_recv()
        if sample is None:
            time.sleep(0.0005)
            continue
        message = decode(sample.payload.to_bytes(), cls)
        if where(message):
            return message
    raise AssertionError(f"no {cls.__name__} within {timeout_s} s")


def run_stack(directory: Path, config: launcher.StackConfig) -> tuple[Path, dict[str, Any]]:
    """Run config's stack to its end on a free loopback endpoint, recorded into directory: the
    recording and the robot-server's timing figures."""
    recording, stats = directory / "run.mcap", directory / "stats.json"
    run = dataclasses.replace(
        config, output=recording, stats_file=stats, endpoint=free_loopback_endpoint()
    )
    assert launcher.main(run) == 0
    return recording, json.loads(stats.read_text())
