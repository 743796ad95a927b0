"""`tankguard up`: robot-server, controller and recorder as separate processes.

The launcher starts each service, waits until each has declared its liveliness token, and
watches them. A clean end of the robot-server (its tick budget spent) or SIGINT/SIGTERM stops
the others in order, the recorder last so that it keeps every message; any other death stops
all with a message that names the service.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Final

import zenoh

from tankguard.protocol.certificate_files import ServiceRole
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.transport import (
    DEFAULT_ENDPOINT,
    Role,
    SecureConfig,
    TransportConfig,
    open_session,
)
from tankguard.services.errors import LaunchError
from tankguard.services.runtime import await_tokens

__all__ = ["ServiceSpec", "StackConfig", "cpu_plan", "main", "stack_services", "tankguard_command"]

_START_TIMEOUT_S: Final = 60.0
_STOP_TIMEOUT_S: Final = 10.0
_FCI_SERVER: Final = "fci-server"
UNPINNED_POLL_US: Final = 2000
"""The controller's poll for each state in real time on CPUs of its own (ControllerConfig.poll_us):
longer than a period, so that its CPU never idles between two states."""


@dataclass(frozen=True)
class ServiceSpec:
    """One service process: its name and its command-line arguments after `tankguard`."""

    name: str
    args: tuple[str, ...]


@dataclass(frozen=True)
class StackConfig:
    """What `tankguard up` runs.

    ticks: robot ticks before the robot-server ends the run (None: until stopped).
    stats_file: where the robot-server writes its timing figures (JSON).
    pin: put the robot-server and the controller on one CPU and the recorder on the others.
        On the 2-core VMs this was measured on, a wake-up across cores cost ~150-200 us of
        round trip against ~45 us within one, and the two ends of the loop never run at once.
        Unpinned in real time, the controller polls for its states (UNPINNED_POLL_US).
    config_file: a TOML file handed to every service (its [robot_server], [controller] and
    [recorder] tables).
    robot, robot_ip, mode: the robot-server's --robot, --robot-ip and --mode; None leaves
    each to the config file or the robot-server's default (the sim, in lock-step).
    secure: the certificate directory of the secure profile, handed to every service as
    --secure (the launcher watches them with the monitor's certificate); endpoint must then
    be a tls/ one.
    serve_fci: instead of the robot-server and the controller, `tankguard fci-server` at
    robot_ip (default 127.0.0.1) as the hub, its whole record to the recorder: the emulated
    robot on libfranka's wire for a user's own libfranka program, recorded.
    view_port: also `tankguard view`, Foxglove's live view, on this loopback port (None: none).
    """

    robot: str | None = None
    robot_ip: str | None = None
    robot_name: str = DEFAULT_ROBOT_NAME
    mode: str | None = None
    ticks: int | None = None
    output: Path = Path("recordings/run.mcap")
    endpoint: str = DEFAULT_ENDPOINT
    config_file: Path | None = None
    overwrite: bool = False
    stats_file: Path | None = None
    pin: bool = True
    secure: Path | None = None
    serve_fci: bool = False
    view_port: int | None = None

    def __post_init__(self) -> None:
        if self.serve_fci and (self.secure is not None or self.robot not in (None, "fci")):
            raise LaunchError(
                "--serve-fci serves the emulated robot on libfranka's wire: it takes no --robot "
                "and, as libfranka's wire itself, no secure profile"
            )


_OFF_LOOP: Final = frozenset({"recorder", "view"})


def tankguard_command(*args: str) -> list[str]:
    """The command line that runs `tankguard ARGS...` with this interpreter."""
    return [sys.executable, "-m", "tankguard.cli", *args]


def stack_services(config: StackConfig) -> tuple[ServiceSpec, ...]:
    """The three services, the robot-server (the zenoh hub) first; with serve_fci, fci-server
    (the hub) and the recorder; then the live view, if asked for."""
    services = _loop_services(config)
    if config.view_port is None:
        return services
    client = (*_common(config), "--connect", config.endpoint)
    view = ServiceSpec("view", ("view", *client, "--port", str(config.view_port)))
    return (*services, view)


def _common(config: StackConfig) -> tuple[str, ...]:
    """The flags every service of the stack gets."""
    common: tuple[str, ...] = ("--robot-name", config.robot_name)
    if config.config_file is not None:
        common = (*common, "--config", str(config.config_file))
    if config.secure is not None:
        common = (*common, "--secure", str(config.secure))
    return common


def _loop_services(config: StackConfig) -> tuple[ServiceSpec, ...]:
    common = _common(config)
    record = ["--output", str(config.output), *(["--overwrite"] if config.overwrite else [])]
    client = (*common, "--connect", config.endpoint)
    if config.serve_fci:
        wire = ["--address", config.robot_ip or "127.0.0.1", "--listen", config.endpoint]
        wire += ["--mode", config.mode] if config.mode is not None else []
        return (
            ServiceSpec(_FCI_SERVER, (_FCI_SERVER, *common, *wire)),
            ServiceSpec("recorder", ("recorder", *client, *record)),
        )
    server = [*common, "--listen", config.endpoint]
    for flag, value in (
        ("--robot", config.robot),
        ("--robot-ip", config.robot_ip),
        ("--mode", config.mode),
    ):
        if value is not None:
            server += [flag, value]
    server += ["--await", "controller,recorder"]
    if config.ticks is not None:
        server += ["--ticks", str(config.ticks)]
    if config.stats_file is not None:
        server += ["--stats", str(config.stats_file)]
    controller = [*client]
    if config.mode == "realtime" and not config.pin and len(os.sched_getaffinity(0)) > 1:
        controller += ["--poll-us", str(UNPINNED_POLL_US)]
    return (
        ServiceSpec("robot-server", ("robot-server", *server)),
        ServiceSpec("recorder", ("recorder", *client, *record)),
        ServiceSpec("controller", ("controller", *controller)),
    )


def cpu_plan(names: list[str], available: set[int]) -> dict[str, set[int]]:
    """CPUs per service: the loop's two ends share the first CPU, the recorder and the live
    view (neither of them on the loop) have the rest."""
    cpus = sorted(available)
    if len(cpus) < 2:
        return {}
    loop, rest = {cpus[0]}, set(cpus[1:])
    return {name: rest if name in _OFF_LOOP else loop for name in names}


class _Stack:
    def __init__(self, config: StackConfig) -> None:
        self.config = config
        self.keys = RobotKeys(config.robot_name)
        self.processes: dict[str, subprocess.Popen[bytes]] = {}
        self.stop = threading.Event()
        names = [spec.name for spec in stack_services(config)]
        self.cpus = cpu_plan(names, os.sched_getaffinity(0)) if config.pin else {}

    def start(self, spec: ServiceSpec) -> None:
        # A session of its own: Ctrl-C reaches the launcher only, which then stops in order.
        command = tankguard_command(*spec.args)
        process = subprocess.Popen(command, start_new_session=True)
        if spec.name in self.cpus:
            # Before the child has imported anything: every thread it starts inherits this.
            os.sched_setaffinity(process.pid, self.cpus[spec.name])
        self.processes[spec.name] = process

    def dead(self) -> tuple[str, int] | None:
        for name, process in self.processes.items():
            code = process.poll()
            if code is not None:
                return name, code
        return None

    def wait_alive(self, session: zenoh.Session, names: list[str]) -> None:
        deadline = time.monotonic() + _START_TIMEOUT_S

        def keep_waiting() -> bool:
            if (dead := self.dead()) is not None:
                raise LaunchError(f"{dead[0]} exited with code {dead[1]} while starting")
            return time.monotonic() < deadline and not self.stop.is_set()

        missing = await_tokens(session, self.keys.alive_prefix, set(names), keep_waiting)
        if missing and not self.stop.is_set():
            raise LaunchError(f"not alive after {_START_TIMEOUT_S:.0f} s: {sorted(missing)}")

    def stop_all(self) -> None:
        """SIGTERM in start order (the recorder after the robot and controller), then wait."""
        order = [_FCI_SERVER, "robot-server", "controller", "recorder", "view"]
        for name in sorted(self.processes, key=order.index):
            process = self.processes[name]
            if process.poll() is None:
                process.send_signal(signal.SIGTERM)
                try:
                    process.wait(timeout=_STOP_TIMEOUT_S)
                except subprocess.TimeoutExpired:
                    print(
                        f"up: {name} did not stop in {_STOP_TIMEOUT_S:.0f} s; killing it",
                        file=sys.stderr,
                    )
                    process.kill()
                    process.wait()


def main(config: StackConfig) -> int:
    """Run the stack until the robot-server ends, a service dies or a signal; the exit code."""
    stack = _Stack(config)
    config.output.parent.mkdir(parents=True, exist_ok=True)

    def on_signal(signum: int, frame: FrameType | None) -> None:
        stack.stop.set()

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    specs = stack_services(config)
    try:
        stack.start(specs[0])
        secure = (
            SecureConfig(config.secure, ServiceRole.MONITOR) if config.secure is not None else None
        )
        watcher = TransportConfig(role=Role.CLIENT, connect=(config.endpoint,), secure=secure)
        with open_session(watcher) as session:  # it waits for the hub
            for spec in specs[1:]:
                stack.start(spec)
            stack.wait_alive(session, [spec.name for spec in specs])
        if not stack.stop.is_set():
            print(f"up: {', '.join(s.name for s in specs)} alive", file=sys.stderr, flush=True)
        while not stack.stop.wait(0.1):
            dead = stack.dead()
            if dead is None:
                continue
            name, code = dead
            if name == specs[0].name and code == 0:  # the robot's end is the run's
                break
            raise LaunchError(f"{name} died with exit code {code}; stopping the stack")
        return 0
    except LaunchError as exc:
        print(f"up: {exc}", file=sys.stderr, flush=True)
        return 1
    finally:
        stack.stop_all()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
