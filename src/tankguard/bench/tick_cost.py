"""`tankguard bench tick`: where a tick's CPU goes, per process and per thread, over the stack.

`tankguard up` runs the three services as it always does (lock-step by default, or real time);
this benchmark reads each thread's CPU time from /proc (user + system) once the run is warm and
again a number of robot ticks later, and divides by the ticks in between. A tick is counted
from the hand's state (100 Hz, the time of its robot tick), so that this benchmark adds no
subscriber to the 1 kHz state. Threads are grouped by their name: a service's loop (named
`<service>-loop`), zenoh's receive (`rx-*`), transmit (`tx-*`) and other runtime threads, and
Python's others (the main thread, zenoh's callbacks). Medians over the runs.
"""

from __future__ import annotations

import os
import re
import statistics
import subprocess
import tempfile
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import zenoh

from tankguard.protocol.codec import decode
from tankguard.protocol.json_record import JsonObject, JsonRecord
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.messages import GripperState
from tankguard.protocol.transport import Role, TransportConfig, free_loopback_endpoint, open_session
from tankguard.services.launcher import tankguard_command

__all__ = ["TickCost", "run"]

_SERVICES: Final = ("robot-server", "controller", "recorder")
_WARM_TICKS: Final = 2000
_TIMEOUT_S: Final = 120.0
_CLOCK_TICKS: Final = os.sysconf("SC_CLK_TCK")
_ZENOH_THREAD = re.compile(r"(rx|tx|acc|net|app)-\d+")


def _group(comm: str) -> str:
    if comm.endswith("-loop"):
        return "loop"
    match = _ZENOH_THREAD.fullmatch(comm)
    if match is not None:
        return f"zenoh {match[1]}" if match[1] in {"rx", "tx"} else "zenoh other"
    return "python other"


def _cpu_by_group(pid: int) -> dict[str, float]:
    """[s] of CPU per thread group of a process so far."""
    cpu: dict[str, float] = defaultdict(float)
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            comm = (task / "comm").read_text(encoding="ascii").strip()
            fields = (task / "stat").read_text(encoding="ascii").rsplit(")", 1)[1].split()
        except OSError:
            continue  # the thread ended meanwhile
        cpu[_group(comm)] += (int(fields[11]) + int(fields[12])) / _CLOCK_TICKS
    return cpu


def _services(launcher_pid: int) -> dict[str, int]:
    """The service processes the launcher started, by service name."""
    found: dict[str, int] = {}
    for child in Path(f"/proc/{launcher_pid}/task/{launcher_pid}/children").read_text().split():
        command = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")
        for service in _SERVICES:
            if service.encode() in command:
                found[service] = int(child)
    return found


def _tick_now(hand: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]], newest: int) -> int:
    while (sample := hand.handler.try_recv()) is not None:
        newest = decode(sample.payload.to_bytes(), GripperState).time // 1_000_000
    return newest


def _until_tick(
    hand: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]], tick: int
) -> tuple[int, float]:
    deadline = time.monotonic() + _TIMEOUT_S
    newest = -1
    while (newest := _tick_now(hand, newest)) < tick:
        if time.monotonic() > deadline:
            raise RuntimeError(f"the robot did not reach tick {tick} in {_TIMEOUT_S:.0f} s")
        time.sleep(0.002)
    return newest, time.perf_counter()


def _one_run(mode: str, ticks: int) -> dict[str, float]:
    """[us] of CPU per tick for each service's thread group, and [us] of wall time per tick."""
    endpoint = free_loopback_endpoint()
    keys = RobotKeys(DEFAULT_ROBOT_NAME)
    with tempfile.TemporaryDirectory() as tmp:
        ticks_in_all = str(_WARM_TICKS + ticks + 1000)
        command = tankguard_command(
            "up", "--mode", mode, "--endpoint", endpoint, "--ticks", ticks_in_all,
            "-o", f"{tmp}/tick.mcap",
        )  # fmt: skip
        launcher = subprocess.Popen(command, stderr=subprocess.DEVNULL)
        try:
            config = TransportConfig(role=Role.CLIENT, connect=(endpoint,))
            with open_session(config) as session:
                hand = session.declare_subscriber(
                    keys.gripper_state, zenoh.handlers.FifoChannel(1024)
                )
                first, started = _until_tick(hand, _WARM_TICKS)
                pids = _services(launcher.pid)
                before = {name: _cpu_by_group(pid) for name, pid in pids.items()}
                last, ended = _until_tick(hand, first + ticks)
                after = {name: _cpu_by_group(pid) for name, pid in pids.items()}
        finally:
            launcher.wait(timeout=_TIMEOUT_S)
    counted = last - first
    cost = {"wall": (ended - started) / counted * 1e6}
    for name in pids:
        for group, seconds in after[name].items():
            cost[f"{name} {group}"] = (seconds - before[name].get(group, 0.0)) / counted * 1e6
    return cost


@dataclass(frozen=True)
class TickCost(JsonRecord):
    """[us] per robot tick, medians of the runs: the wall time, and the CPU of each service's
    thread groups."""

    mode: str
    runs: int
    ticks: int
    us_per_tick: JsonObject


def run(mode: str = "lockstep", ticks: int = 10_000, runs: int = 3) -> TickCost:
    """The stack `runs` times for `ticks` counted ticks; the medians."""
    results = [_one_run(mode, ticks) for _ in range(runs)]
    keys = sorted({key for result in results for key in result})
    medians: JsonObject = {
        key: round(statistics.median(r.get(key, 0.0) for r in results), 1) for key in keys
    }
    return TickCost(mode=mode, runs=runs, ticks=ticks, us_per_tick=medians)
