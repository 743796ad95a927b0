"""The virtual reference frame Psi_v (Fig. 2), moved from pose to pose along the task's phases.

The thesis's controller stepped the virtual frame from one pose to the next, and its torques
jumped with it (chapter 4: the stiffness was non-zero at the switch). Here each phase instead
moves the frame from the previous phase's pose (the first phase: from where the robot is) to
its own along a minimum-jerk profile over the phase's duration: the position on a straight line,
the orientation about one fixed axis (the geodesic), both with zero velocity and acceleration at
the phase's ends. Position, velocity and acceleration of the frame are continuous across phase
switches, and so is the spring's wrench.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from tankguard.control.errors import ControlError
from tankguard.control.timeline import PhaseTimeline
from tankguard.protocol.robot import Vector

__all__ = ["VirtualFrameSample", "VirtualFrameTrajectory", "minimum_jerk"]


def minimum_jerk(x: float) -> tuple[float, float]:
    """s(x) = 10 x^3 - 15 x^4 + 6 x^5 and ds/dx, with x clipped to [0, 1] [-]."""
    x = min(max(x, 0.0), 1.0)
    x2 = x * x
    return x2 * x * (10.0 - 15.0 * x + 6.0 * x2), 30.0 * x2 * (1.0 - 2.0 * x + x2)


class VirtualFrameSample(NamedTuple):
    """The virtual frame at one instant.

    phase: the running phase's index; s: its minimum-jerk progress in [0, 1]; ds_dt [1/s];
    T_world_v: the frame's 4x4 pose [m]; twist: its [v; w] in base-frame axes [m/s, rad/s].
    """

    phase: int
    s: float
    ds_dt: float
    T_world_v: Vector
    twist: Vector


class VirtualFrameTrajectory:
    """Minimum-jerk pose-to-pose motion of the virtual frame over a timeline.

    Args:
        timeline: the task's phases in time.
        targets: the 4x4 target pose of each phase, in the base frame [m].
        T_world_start: where the frame starts (the robot's TCP at the first tick) [m].
    """

    def __init__(
        self, timeline: PhaseTimeline, targets: Sequence[Vector], T_world_start: Vector
    ) -> None:
        if len(targets) != len(timeline.phases):
            raise ControlError(
                f"expected one target per phase ({len(timeline.phases)}), got {len(targets)}"
            )
        self._timeline = timeline
        self._durations_s = [
            (end - start) * 1e-9
            for start, end in zip(timeline.starts_ns, timeline.ends_ns, strict=True)
        ]
        starts = [np.asarray(T_world_start, dtype=np.float64), *targets[:-1]]
        # Per phase: start position and rotation, the straight line and the rotation's axis-angle
        # (in the start frame), computed once so the 1 kHz path only scales them.
        self._p0 = [T[:3, 3].copy() for T in starts]
        self._R0 = [T[:3, :3].copy() for T in starts]
        self._dp = [target[:3, 3] - T[:3, 3] for T, target in zip(starts, targets, strict=True)]
        self._dw = [
            np.array(pin.log3(T[:3, :3].T @ target[:3, :3]))
            for T, target in zip(starts, targets, strict=True)
        ]

    def at(self, t: int) -> VirtualFrameSample:
        """The frame at t [ns] since the task's start."""
        index, elapsed = self._timeline.elapsed_in_phase(t)
        duration = self._durations_s[index]
        s, ds_dx = minimum_jerk(elapsed * 1e-9 / duration)
        ds_dt = ds_dx / duration
        transform = np.eye(4)
        R0 = self._R0[index]
        transform[:3, :3] = R0 @ pin.exp3(s * self._dw[index])
        transform[:3, 3] = self._p0[index] + s * self._dp[index]
        # d/dt R0 exp(s w^) = R0 exp(s w^) (ds/dt w)^: the world angular velocity is R0 w ds/dt.
        twist = np.concatenate((ds_dt * self._dp[index], ds_dt * (R0 @ self._dw[index])))
        return VirtualFrameSample(index, s, ds_dt, transform, twist)
