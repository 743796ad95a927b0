"""`tankguard bench kill`: from a dead or a frozen controller to the robot's reflex, in real time.

A robot-server runs in real-time mode; a controller service (the hold law) claims the robot
and runs it, sharing one CPU with the server as `tankguard up` places them. Once the robot has
been in MOVE for a while, the controller is killed with SIGKILL (its process and its zenoh
session end: the robot sees its lease token go) or frozen with SIGSTOP (its session stays open:
only its missing commands tell, FCI's 20 lost in a row). The figure is the wall time from the
signal to the arrival, at this benchmark's session, of the first state in REFLEX with
communication_constraints_violation (each state is stamped in zenoh's callback, as it
arrives), and the robot's ticks in between. Then the controller is killed (if frozen), and this
benchmark takes the lease, recovers the robot and releases it for the next controller, as the
next lease holder must.

A kill counts only if the robot was still in MOVE when it was sent: on a host that stalls the
loop, 20 lost commands in a row may have stopped the robot before, and such an attempt is
reported as `reflex_before_kill`, not timed.
"""

from __future__ import annotations

import os
import signal
import statistics
import subprocess
import threading
import time
from dataclasses import dataclass
from typing import Final

import zenoh

from tankguard.protocol.codec import decode
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.messages import RobotMode, RobotState
from tankguard.protocol.transport import Role, TransportConfig, free_loopback_endpoint, open_session
from tankguard.services.errors import LeaseError
from tankguard.services.launcher import tankguard_command
from tankguard.services.lease_client import RobotLease

__all__ = ["KillFigures", "run"]

_KILLS: Final = 20
_ATTEMPTS: Final = 40
_MOVING_TICKS: Final = 500  # states in MOVE after the controller's claim before the kill
_TIMEOUT_S: Final = 60.0


class _States:
    """Every state with the time it arrived [ns, perf_counter], stamped in zenoh's thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._arrived: list[tuple[int, bytes]] = []

    def on_sample(self, sample: zenoh.Sample) -> None:
        stamp = time.perf_counter_ns()
        with self._lock:
            self._arrived.append((stamp, sample.payload.to_bytes()))

    def take(self) -> list[tuple[int, RobotState]]:
        with self._lock:
            arrived, self._arrived = self._arrived, []
        return [(stamp, decode(payload, RobotState)) for stamp, payload in arrived]


def _wait(states: _States, until: object, what: str) -> tuple[int, RobotState]:
    """The first arriving state for which until(state) holds."""
    deadline = time.monotonic() + _TIMEOUT_S
    while time.monotonic() < deadline:
        for stamp, state in states.take():
            if until(state):  # type: ignore[operator]
                return stamp, state
        time.sleep(0.0002)
    raise RuntimeError(f"no state {what} within {_TIMEOUT_S:.0f} s")


@dataclass(frozen=True)
class KillFigures(JsonRecord):
    """[ms] from the signal to the reflex state's arrival; [ticks] of the robot in between;
    attempts where 20 lost commands had stopped the robot before the signal (not timed)."""

    kills: int
    kill_to_reflex_ms_median: float
    kill_to_reflex_ms_max: float
    kill_to_reflex_ticks_median: float
    kill_to_reflex_ticks_max: int
    stops: int
    stop_to_reflex_ms_median: float
    stop_to_reflex_ms_max: float
    stop_to_reflex_ticks_median: float
    stop_to_reflex_ticks_max: int
    reflex_before_signal: int


def _reflexed(state: RobotState) -> bool:
    return (
        state.mode is RobotMode.REFLEX and state.current_errors.communication_constraints_violation
    )


def _signal_once(
    endpoint: str, states: _States, cpu: set[int], sig: signal.Signals
) -> tuple[float, int] | None:
    """One controller run and signal: ([ms], [ticks]) to the reflex, None if it came first."""
    command = tankguard_command("controller", "--connect", endpoint)
    controller = subprocess.Popen(command, stderr=subprocess.DEVNULL)
    try:
        os.sched_setaffinity(controller.pid, cpu)
        states.take()
        _, moving = _wait(states, lambda s: s.mode is RobotMode.MOVE, "in MOVE")
        _, last = _wait(
            states,
            lambda s: s.seq >= moving.seq + _MOVING_TICKS or s.mode is not RobotMode.MOVE,
            "after the controller's start",
        )
        killed_ns = time.perf_counter_ns()
        controller.send_signal(sig)
        before = [state for _, state in states.take()]
        if last.mode is not RobotMode.MOVE or any(s.mode is not RobotMode.MOVE for s in before):
            return None
        arrived_ns, reflex = _wait(states, _reflexed, "in the reflex after the kill")
        newest = before[-1].seq if before else last.seq
        return (arrived_ns - killed_ns) / 1e6, reflex.seq - newest
    finally:
        controller.kill()
        controller.wait(timeout=10)


def _recover(session: zenoh.Session, keys: RobotKeys) -> None:
    """As the next lease holder: recover the robot, then give it back. The killed controller's
    token may still be on its way out: its lease is then held a moment longer."""
    deadline = time.monotonic() + _TIMEOUT_S
    while True:
        try:
            with RobotLease(session, keys, "bench") as lease:
                answer = lease.query(keys.automatic_error_recovery)
                if not answer.success:
                    raise RuntimeError(f"the robot did not recover: {answer.error}")
                return
        except LeaseError as exc:
            if "RobotClaimedError" not in str(exc) or time.monotonic() > deadline:
                raise
            time.sleep(0.01)


def _timed(
    endpoint: str, session: zenoh.Session, states: _States, cpu: set[int], sig: signal.Signals
) -> tuple[list[tuple[float, int]], int]:
    """_KILLS timed signals (at most _ATTEMPTS tries) and the attempts that reflexed first."""
    timed: list[tuple[float, int]] = []
    early = 0
    for _ in range(_ATTEMPTS):
        if len(timed) == _KILLS:
            break
        result = _signal_once(endpoint, states, cpu, sig)
        if result is None:
            early += 1
        else:
            timed.append(result)
        _recover(session, RobotKeys(DEFAULT_ROBOT_NAME))
    if not timed:
        raise RuntimeError(f"every one of {early} attempts reflexed before its {sig.name}")
    return timed, early


def _summary(timed: list[tuple[float, int]]) -> tuple[int, float, float, float, int]:
    millis, ticks = [m for m, _ in timed], [t for _, t in timed]
    return (
        len(timed),
        round(statistics.median(millis), 2),
        round(max(millis), 2),
        statistics.median(ticks),
        max(ticks),
    )


def run() -> KillFigures:
    """_KILLS controllers killed, then as many frozen; the figures."""
    endpoint = free_loopback_endpoint()
    keys = RobotKeys(DEFAULT_ROBOT_NAME)
    cpu = {min(os.sched_getaffinity(0))}
    server_command = tankguard_command(
        "robot-server", "--listen", endpoint, "--mode", "realtime", "--await", "controller"
    )
    server = subprocess.Popen(server_command, stderr=subprocess.DEVNULL)
    try:
        os.sched_setaffinity(server.pid, cpu)
        with open_session(TransportConfig(role=Role.CLIENT, connect=(endpoint,))) as session:
            states = _States()
            subscriber = session.declare_subscriber(keys.loop_state, states.on_sample)
            kills, early_kills = _timed(endpoint, session, states, cpu, signal.SIGKILL)
            stops, early_stops = _timed(endpoint, session, states, cpu, signal.SIGSTOP)
            subscriber.undeclare()
    finally:
        server.terminate()
        server.wait(timeout=10)
    return KillFigures(*_summary(kills), *_summary(stops), early_kills + early_stops)
