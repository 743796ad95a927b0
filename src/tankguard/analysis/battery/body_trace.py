"""What the body part felt over a run (sim truth, evaluation only), and its peaks in a window.

Two forces, because they differ by an order of magnitude at an impact:
- the body's force, K x: the region's spring (ISO/TS 15066's mass-spring-mass, thesis Fig. 2.3)
  at its compression; what the body, or a pressure/force measuring device of the region's
  stiffness, feels, and what the region's limit is compared to;
- the contact force on the pad, the solver's: it also stops or accelerates the pad (0.2 kg)
  within one step at the first touch, so its first tick is an impulse the spring never carries.

The energy transferred (the work on the spring and its damper) comes beside them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from tankguard.protocol.robot import CONTROL_PERIOD_NS, Vector

__all__ = ["BodyPeaks", "BodyTrace"]


@dataclass(frozen=True)
class BodyPeaks:
    """[N] the largest forces within a window (0 without contact there), to 0.01 N: the body's
    (K x) and the contact's on the pad; body_force_ns, the tick of the body's (None: none)."""

    body_force_n: float
    contact_force_n: float
    body_force_ns: int | None = None


@dataclass(frozen=True, eq=False)
class BodyTrace:
    """The body part's truth, a tick each: times [ns], the contact force's magnitude on the pad
    [N], the region's spring compression [m] (> 0 pressed) and the energy transferred so far [J].
    Empty for a run without a body part."""

    time_ns: npt.NDArray[np.int64]
    contact_force: Vector
    compression: Vector
    energy: Vector

    @classmethod
    def empty(cls) -> BodyTrace:
        """A run without a body part."""
        none = np.zeros(0)
        return cls(np.zeros(0, dtype=np.int64), none, none, none)

    def peaks(
        self, stiffness: float, start_ns: float = -math.inf, end_ns: float = math.inf
    ) -> BodyPeaks:
        """The peaks over the ticks in [start_ns, end_ns), the body's at stiffness K [N/m]."""
        inside = (self.time_ns >= start_ns) & (self.time_ns < end_ns)
        if not inside.any():
            return BodyPeaks(0.0, 0.0)
        deepest = int(np.argmax(self.compression[inside]))
        pressed = max(float(self.compression[inside][deepest]), 0.0)
        return BodyPeaks(
            body_force_n=round(stiffness * pressed, 2),
            contact_force_n=round(float(self.contact_force[inside].max()), 2),
            body_force_ns=int(self.time_ns[inside][deepest]) if pressed > 0.0 else None,
        )

    def untouched_ns(self, start_ns: float, end_ns: float) -> int:
        """[ns] the longest stretch of ticks in [start_ns, end_ns) without contact on the pad,
        a control period a tick."""
        inside = (self.time_ns >= start_ns) & (self.time_ns < end_ns)
        free = np.concatenate(([False], self.contact_force[inside] <= 0.0, [False]))
        edges = np.flatnonzero(np.diff(free.astype(np.int8)))
        if not edges.size:
            return 0
        return int((edges[1::2] - edges[::2]).max()) * CONTROL_PERIOD_NS

    def energy_until(self, end_ns: float) -> float:
        """[J] the energy transferred by end_ns (0 before the first tick)."""
        before = self.time_ns <= end_ns
        return float(self.energy[before][-1]) if before.any() else 0.0
