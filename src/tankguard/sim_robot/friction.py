"""Joint friction of the Panda: the model identified by Gaz et al. (RA-L 2019).

tau_f(dq) = p1 / (1 + exp(-p2 (dq + p3))) - p1 / (1 + exp(-p2 p3)), so tau_f(0) = 0: a smooth
sigmoid, with no stiction. It is the torque the motors must add to overcome friction, so the
friction acting on the link is -tau_f(dq).
"""

from __future__ import annotations

from typing import Final

import numpy as np

from tankguard.protocol.robot import Vector

__all__ = ["GAZ_P1", "GAZ_P2", "GAZ_P3", "GazFriction"]


def _frozen(values: list[float]) -> Vector:
    array = np.array(values, dtype=np.float64)
    array.setflags(write=False)
    return array


GAZ_P1: Final = _frozen([0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489])  # [N m]
GAZ_P2: Final = _frozen([5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336])  # [s/rad]
GAZ_P3: Final = _frozen(
    [0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526]
)  # [rad/s]


class GazFriction:
    """The Gaz friction torques, one row per scale factor, into preallocated buffers.

    Several rows are evaluated in one pass (the robot's compensation at the measured velocity
    and the plant's physical friction at the true one), which halves the numpy calls per tick.

    Args:
        scales: one factor per row, multiplying p1 (1 = the identified Panda, 0 = none) [-].
    """

    __slots__ = ("_arg", "_neg_p2", "_offset", "_out", "_p1", "_p3", "scales")

    def __init__(self, scales: tuple[float, ...] = (1.0,)) -> None:
        self.scales = tuple(float(scale) for scale in scales)
        rows = len(self.scales)
        self._p1 = np.outer(self.scales, GAZ_P1)
        self._neg_p2 = np.tile(-GAZ_P2, (rows, 1))
        self._p3 = np.tile(GAZ_P3, (rows, 1))
        self._offset = self._p1 / (1.0 + np.exp(-GAZ_P2 * GAZ_P3))
        self._arg = np.zeros((rows, GAZ_P1.size))
        self._out = np.zeros((rows, GAZ_P1.size))

    def torque(self, dq: Vector) -> Vector:
        """tau_f(dq) [N m] for joint velocities dq [rad/s], shape (rows, 7) (or broadcastable).

        The result is an internal (rows, 7) buffer, overwritten by the next call.
        """
        arg = self._arg
        np.add(dq, self._p3, out=arg)
        np.multiply(arg, self._neg_p2, out=arg)
        np.exp(arg, out=arg)
        arg += 1.0
        np.divide(self._p1, arg, out=self._out)
        self._out -= self._offset
        return self._out
