"""`tankguard bench start`: how long each service takes to come up, and its resident memory then.

Each service is started as `tankguard` starts it (a process running the command line), a client
of a robot-server on loopback that is up before the clock starts (the controller claims the
robot before it announces itself). Up is when its liveliness token arrives: it has opened its
session, declared what it subscribes to and, the controller, holds the robot's lease. The
resident memory is read from /proc at that moment: what the libraries it loaded cost. Medians
of five starts each.
"""

from __future__ import annotations

import statistics
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import zenoh

from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.transport import Role, TransportConfig, free_loopback_endpoint, open_session
from tankguard.services.launcher import tankguard_command

__all__ = ["StartFigures", "run"]

_STARTS: Final = 5
_TIMEOUT_S: Final = 60.0
# service -> its command line after the connect flag; the controller holds (no plan needed).
_SERVICES: Final = {
    "recorder": ("recorder", "--output", "{dir}/start-{n}.mcap"),
    "controller": ("controller", "--law", "hold"),
}


def _resident_kib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text(encoding="ascii").splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError(f"no VmRSS for process {pid}")


def _await_token(
    tokens: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]],
    process: subprocess.Popen[bytes],
    service: str,
) -> None:
    deadline = time.perf_counter() + _TIMEOUT_S
    while time.perf_counter() < deadline:
        sample = tokens.handler.try_recv()
        if sample is not None and sample.kind == zenoh.SampleKind.PUT:
            return
        if process.poll() is not None:
            raise RuntimeError(f"{service} exited with {process.returncode} at start")
        time.sleep(0.001)
    raise RuntimeError(f"{service} did not come up within {_TIMEOUT_S:.0f} s")


def _spawn(*args: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(tankguard_command(*args))


def _start_once(service: str, directory: Path, n: int) -> tuple[float, int]:
    """[s] from spawn to the service's liveliness token; [KiB] its resident memory then."""
    endpoint = free_loopback_endpoint()
    keys = RobotKeys(DEFAULT_ROBOT_NAME)
    robot = _spawn("robot-server", "--listen", endpoint, "--await", service)
    try:
        with open_session(TransportConfig(role=Role.CLIENT, connect=(endpoint,))) as session:
            watch = session.liveliness().declare_subscriber
            _await_token(watch(keys.alive("robot-server"), history=True), robot, "robot-server")
            tokens = watch(keys.alive(service), zenoh.handlers.FifoChannel(16))
            args = [a.format(dir=directory, n=n) for a in _SERVICES[service]]
            started = time.perf_counter()
            process = _spawn(args[0], "--connect", endpoint, *args[1:])
            try:
                _await_token(tokens, process, service)
                return time.perf_counter() - started, _resident_kib(process.pid)
            finally:
                process.terminate()
                process.wait(timeout=10)
    finally:
        robot.terminate()
        robot.wait(timeout=10)


@dataclass(frozen=True)
class StartFigures(JsonRecord):
    """Medians of the starts: [ms] from spawn to the liveliness token, [MiB] resident then."""

    recorder_start_ms: float
    recorder_rss_mib: float
    controller_start_ms: float
    controller_rss_mib: float


def _median_start(service: str, directory: Path) -> tuple[float, float]:
    starts = [_start_once(service, directory, n) for n in range(_STARTS)]
    return (
        round(1e3 * statistics.median(s for s, _ in starts), 1),
        round(statistics.median(kib for _, kib in starts) / 1024, 1),
    )


def run() -> StartFigures:
    """Each service started five times; the medians."""
    with tempfile.TemporaryDirectory() as tmp:
        recorder = _median_start("recorder", Path(tmp))
        controller = _median_start("controller", Path(tmp))
    return StartFigures(*recorder, *controller)
