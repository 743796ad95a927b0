"""libfranka's limit errors in torque control, checked on the robot's measured q, dq and tau_J.

- joint_position_limits_violation: a joint past Q_MIN/Q_MAX. The threshold is the limit itself:
  these are the FCI's q limits (libfranka's docs and the URDF give the same numbers, and no
  margin to the end stops), and the plant's hard end stop is at the limit too, so a joint that
  reaches the stop is a few 0.1 mrad past it and trips; a margin beyond would never be reached.
- joint_velocity_violation: |dq| above DQ_MAX.
- tau_j_range_violation: |tau_J| above TAU_J_RANGE.

Acceleration and jerk limits are not checked: libfranka checks them on a motion generator's
commanded q_c/dq_c (the joint_motion_generator_* errors), which pure torque control has not.

After a recovery with a joint still past its limit (the stop held it there), that joint trips
again only once it has been back inside its range: otherwise the first tick would re-raise the
error, and the controller could never drive the joint out. The plant's stop keeps it from
going further meanwhile.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from tankguard.protocol.robot import DQ_MAX, NUM_JOINTS, Q_MAX, Q_MIN, TAU_MAX, Vector

__all__ = ["LIMIT_ERRORS", "TAU_J_RANGE", "LimitMonitor"]

LIMIT_ERRORS: Final = (
    "joint_position_limits_violation",
    "joint_velocity_violation",
    "tau_j_range_violation",
)
"""The Errors flags LimitMonitor.check answers, in its order."""

TAU_J_RANGE: Final = TAU_MAX * 1.1
"""[N m] the torque sensors' safe range. libfranka and Franka's docs give no number ("if the
torque sensor limit is reached"); the one report (mc_franka #5) has joint 5 trip at its 12 N m.
The rated torque plus 10 %: a saturated command with the robot's own gravity compensation on
top stays inside at the start pose, a saturated wrist command against a load does not."""
TAU_J_RANGE.setflags(write=False)


class LimitMonitor:
    """The three limit checks of one tick, and the joints re-armed after a recovery.

    A tick's q, dq and tau_J, side by side, are checked against one pair of bounds: the 1 kHz
    path pays a handful of numpy calls, and the per-joint detail only when a bound is passed.
    """

    __slots__ = ("_above", "_armed", "_below", "_high", "_low", "_rearming")

    def __init__(self) -> None:
        self._low = np.concatenate([Q_MIN, -DQ_MAX, -TAU_J_RANGE])
        self._high = np.concatenate([Q_MAX, DQ_MAX, TAU_J_RANGE])
        self._below = np.zeros(3 * NUM_JOINTS, dtype=bool)
        self._above = np.zeros(3 * NUM_JOINTS, dtype=bool)
        self._armed = np.ones(NUM_JOINTS, dtype=bool)
        self._rearming = False

    def check(self, measured: Vector) -> tuple[bool, bool, bool]:
        """(position, velocity, tau_J range) violated this tick, as LIMIT_ERRORS; measured is
        the tick's q, dq and tau_J side by side (21 numbers)."""
        n = NUM_JOINTS
        out = np.logical_or(
            np.less(measured, self._low, out=self._below),
            np.greater(measured, self._high, out=self._above),
            out=self._below,
        )
        if self._rearming:
            self._armed |= ~out[:n]
            self._rearming = not self._armed.all()
        # count_nonzero: a fraction of ndarray.any()'s cost on these few elements.
        if not np.count_nonzero(out):
            return False, False, False
        position = bool((out[:n] & self._armed).any())
        return position, bool(out[n : 2 * n].any()), bool(out[2 * n :].any())

    def recovered(self, q: Vector) -> None:
        """Automatic error recovery at q: a joint past its limit is disarmed until back inside."""
        np.logical_and(q >= Q_MIN, q <= Q_MAX, out=self._armed)
        self._rearming = not self._armed.all()
