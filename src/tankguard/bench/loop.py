"""`tankguard bench loop`: the 1 kHz loop's throughput and timing, measured side by side.

- batch_ticks_per_s: the emulated robot and the hold law in one process, no transport.
- lockstep_ticks_per_s, rtt_p50_us, rtt_p99_us: robot-server, controller and recorder as three
  processes over loopback zenoh, as `tankguard up` runs them; the server measures the round
  trip from publishing a state to receiving its command.
- realtime_on_time_fraction: the same stack in real-time mode (1 ms wall-clock period): the
  fraction of ticks whose command arrived before the next tick; realtime_slips: the ticks whose
  deadline the robot moved after a stall of its own (each still gave half a period);
  realtime_reflexes: the motions the robot ended by a reflex (lost commands, for the hold law).
- unpinned_realtime_*: the same real-time run with no CPU pinned, as containers run it: the
  controller then polls for its states (launcher.UNPINNED_POLL_US).
- secure_lockstep_ticks_per_s, secure_rtt_p50_us, secure_rtt_p99_us: the lock-step stack again
  in the secure profile (mutual TLS on every link, the hub's access control), its runs
  alternating with the plain ones so that both see the same machine.
- sleep_loop_on_time_fraction: the ceiling this machine sets on that figure: a loop that does
  nothing but sleep to 1 ms boundaries, the fraction of its wake-ups less than half a period late.
Each figure is the median of its repetitions.
"""

from __future__ import annotations

import json
import statistics
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from tankguard.control.joint_impedance import HoldPose
from tankguard.protocol.certificates import create_certificates
from tankguard.protocol.json_record import JsonObject, JsonRecord, json_object
from tankguard.protocol.messages import TorqueCommand
from tankguard.protocol.robot import CONTROL_PERIOD_NS
from tankguard.protocol.transport import free_loopback_endpoint
from tankguard.services import launcher
from tankguard.services.timing import fine_timer_slack, sleep_until
from tankguard.sim_robot.config import SimConfig
from tankguard.sim_robot.robot import SimRobot

__all__ = [
    "LoopFigures",
    "batch_ticks_per_s",
    "run",
    "sleep_loop_on_time_fraction",
    "stack_stats",
]


def batch_ticks_per_s(ticks: int = 5000, repeats: int = 3) -> float:
    """Median steps per second of SimRobot + HoldPose in one process."""
    rates = []
    for _ in range(repeats):
        robot = SimRobot(SimConfig(seed=0))
        law = HoldPose()
        state = robot.state
        start = time.perf_counter()
        for _ in range(ticks):
            state = robot.step(TorqueCommand(seq=state.seq, tau_d=law.tick(state)))
        rates.append(ticks / (time.perf_counter() - start))
    return statistics.median(rates)


def sleep_loop_on_time_fraction(ticks: int = 10_000) -> float:
    """The fraction of 1 ms boundaries a bare sleeping loop wakes within half a period of."""
    fine_timer_slack()
    on_time = 0
    target = time.perf_counter_ns() + CONTROL_PERIOD_NS
    for _ in range(ticks):
        sleep_until(target)
        on_time += time.perf_counter_ns() - target <= CONTROL_PERIOD_NS // 2
        target += CONTROL_PERIOD_NS
    return on_time / ticks


@dataclass(frozen=True)
class LoopFigures(JsonRecord):
    """The figures of the module's docstring; each the median of its repetitions."""

    lockstep_ticks_per_s: float
    batch_ticks_per_s: float
    realtime_on_time_fraction: float
    realtime_ticks: int | float
    realtime_overruns: int | float
    realtime_slips: int | float
    realtime_reflexes: int | float
    unpinned_realtime_on_time_fraction: float
    unpinned_realtime_late_commands: int | float
    unpinned_realtime_slips: int | float
    unpinned_realtime_reflexes: int | float
    sleep_loop_on_time_fraction: float
    rtt_p50_us: float
    rtt_p99_us: float
    secure_lockstep_ticks_per_s: float
    secure_rtt_p50_us: float
    secure_rtt_p99_us: float
    lockstep_runs: int
    lockstep_ticks: int


def stack_stats(
    mode: str, ticks: int, secure: Path | None = None, *, pin: bool = True
) -> JsonObject:
    """Run the three-process stack for ticks (in the secure profile with the certificates in
    secure; pin as StackConfig) and return the robot-server's timing figures."""
    with tempfile.TemporaryDirectory() as tmp:
        stats = Path(tmp) / "stats.json"
        config = launcher.StackConfig(
            mode=mode,
            ticks=ticks,
            output=Path(tmp) / "bench.mcap",
            endpoint=free_loopback_endpoint(secure=secure is not None),
            stats_file=stats,
            secure=secure,
            pin=pin,
        )
        code = launcher.main(config)
        if code != 0:
            raise RuntimeError(f"the {mode} stack ended with exit code {code}")
        return json_object(json.loads(stats.read_text(encoding="utf-8")))


def _figure(stats: JsonObject, key: str) -> int | float:
    """One number of the robot-server's timing figures, as written (a RuntimeError naming it if
    absent)."""
    value = stats.get(key)
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RuntimeError(f"the robot-server's timing figures lack the number {key!r}")
    return value


def run(realtime_seconds: float = 60.0, lockstep_ticks: int = 10_000) -> LoopFigures:
    """All figures of this benchmark."""
    lockstep: list[JsonObject] = []
    secure: list[JsonObject] = []
    with tempfile.TemporaryDirectory() as certs:
        create_certificates(Path(certs))
        for _ in range(3):
            lockstep.append(stack_stats("lockstep", lockstep_ticks))
            secure.append(stack_stats("lockstep", lockstep_ticks, Path(certs)))
    realtime = stack_stats("realtime", int(realtime_seconds * 1000))
    unpinned = stack_stats("realtime", int(realtime_seconds * 1000), pin=False)

    def median(key: str, runs: list[JsonObject] = lockstep) -> float:
        return round(statistics.median(_figure(r, key) for r in runs), 1)

    return LoopFigures(
        lockstep_ticks_per_s=median("ticks_per_s"),
        batch_ticks_per_s=round(batch_ticks_per_s(), 1),
        realtime_on_time_fraction=_figure(realtime, "on_time_fraction"),
        realtime_ticks=_figure(realtime, "ticks"),
        realtime_overruns=_figure(realtime, "overruns"),
        realtime_slips=_figure(realtime, "slips"),
        realtime_reflexes=_figure(realtime, "reflexes"),
        unpinned_realtime_on_time_fraction=_figure(unpinned, "on_time_fraction"),
        unpinned_realtime_late_commands=_figure(unpinned, "late_commands"),
        unpinned_realtime_slips=_figure(unpinned, "slips"),
        unpinned_realtime_reflexes=_figure(unpinned, "reflexes"),
        sleep_loop_on_time_fraction=sleep_loop_on_time_fraction(),
        rtt_p50_us=median("rtt_p50_us"),
        rtt_p99_us=median("rtt_p99_us"),
        secure_lockstep_ticks_per_s=median("ticks_per_s", secure),
        secure_rtt_p50_us=median("rtt_p50_us", secure),
        secure_rtt_p99_us=median("rtt_p99_us", secure),
        lockstep_runs=len(lockstep),
        lockstep_ticks=lockstep_ticks,
    )
