"""The robot's clock on this host: its timing modes, fine timer slack, sleeping to a deadline."""

from __future__ import annotations

import contextlib
import ctypes
import time
from enum import StrEnum

__all__ = ["TimingMode", "fine_timer_slack", "name_this_thread", "sleep_until", "unstalled"]

_PR_SET_NAME = 15
_PR_SET_TIMERSLACK = 29
_COMM_CHARS = 15  # what Linux keeps of a thread's name


class TimingMode(StrEnum):
    """lockstep: wait for each command; realtime: a 1 ms wall-clock period."""

    LOCKSTEP = "lockstep"
    REALTIME = "realtime"


def fine_timer_slack() -> None:
    """Ask Linux for 1 ns timer slack so that sleeps end within microseconds of their target."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).prctl(_PR_SET_TIMERSLACK, 1, 0, 0, 0)


def name_this_thread(name: str) -> None:
    """Give the calling thread a name the OS shows (top -H, /proc, py-spy), so that a service's
    loop stands apart from zenoh's rx/tx threads and Python's others."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).prctl(_PR_SET_NAME, name[:_COMM_CHARS].encode(), 0, 0, 0)


def sleep_until(target_ns: int) -> None:
    """Sleep until perf_counter_ns() reaches target_ns."""
    # A sleep, not a spin: the controller may share this CPU (see launcher.cpu_plan), and a
    # spinning server would take the time it needs to answer.
    remaining = target_ns - time.perf_counter_ns()
    if remaining > 0:
        time.sleep(remaining / 1e9)


def unstalled(scheduled_ns: int, period_ns: int) -> int:
    """When a clocked robot's next tick is due: on schedule, unless the robot's own tick (a
    stall of this host) left its controller less than half a period to answer the state just
    sent. Then the robot slips its clock rather than charge its own lateness to the controller
    as lost packets: a real robot does not stall."""
    return max(scheduled_ns, time.perf_counter_ns() + period_ns // 2)
