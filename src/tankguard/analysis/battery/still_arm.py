"""Where the arm stands still, and how far a force estimate has moved since it settled there.

An energy detector is blind on a still arm: a body part pressing it does almost no work on it
(tau dq ~ 0). A force estimate is not, but under the `panda` profile it carries a pose-dependent
bias of 1.5-2 N and drifting sensor offsets, and the task presses the spring plate while barely
moving; so its level says little, its change while the arm stays put says much. The check
(detector_table's fused row) arms once the arm has been still for STILL_SETTLE_NS (the stop's
transient over), takes the estimate there as its baseline, and reads the change from it until
the arm moves again.

- still: the TCP's measured speed over the STILL_WINDOW_NS before a tick under STILL_MM_S (the
  measured position's noise, ~16 um a tick, is ~1 mm/s over the window);
- the change, per channel: |s(t) - s(t_armed)| on armed ticks, 0 elsewhere.
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from tankguard.protocol.robot import Vector

__all__ = [
    "STILL_MM_S",
    "STILL_SETTLE_NS",
    "STILL_WINDOW_NS",
    "settled_change",
    "still_ticks",
    "tcp_speeds_mm_s",
]

STILL_MM_S: Final = 5.0
STILL_WINDOW_NS: Final = 20_000_000
STILL_SETTLE_NS: Final = 200_000_000


def tcp_speeds_mm_s(time_ns: npt.NDArray[np.int64], tcp_position: Vector) -> Vector:
    """[mm/s] per tick, the TCP's mean speed over the STILL_WINDOW_NS before it (the first
    tick: 0)."""
    start = np.searchsorted(time_ns, time_ns - STILL_WINDOW_NS)
    span_s = (time_ns - time_ns[start]) * 1e-9
    moved = np.linalg.norm(tcp_position - tcp_position[start], axis=1)
    speeds: Vector = np.divide(1e3 * moved, span_s, out=np.zeros_like(moved), where=span_s > 0.0)
    return speeds


def still_ticks(time_ns: npt.NDArray[np.int64], tcp_position: Vector) -> npt.NDArray[np.bool_]:
    """Per tick, whether the arm stands still (module doc)."""
    return np.asarray(tcp_speeds_mm_s(time_ns, tcp_position) < STILL_MM_S, dtype=np.bool_)


def settled_change(time_ns: npt.NDArray[np.int64], tcp_position: Vector, signals: Vector) -> Vector:
    """Per tick and channel, how far signals (ticks x channels) moved since the arm settled
    (module doc); 0 where the check is not armed."""
    still = still_ticks(time_ns, tcp_position).astype(np.int8)
    edges = np.diff(np.concatenate(([0], still, [0])))
    change: Vector = np.zeros_like(signals)
    for first, end in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True):
        armed = int(np.searchsorted(time_ns, time_ns[first] + STILL_SETTLE_NS))
        if armed < end:
            change[armed:end] = np.abs(signals[armed:end] - signals[armed])
    return change
