"""The one check of a vector of numbers that the robot's settings and requests share."""

from __future__ import annotations

import numpy as np

from tankguard.protocol.robot import Vector
from tankguard.sim_robot.errors import SimRobotError

__all__ = ["finite_vector"]


def finite_vector(label: str, value: object, size: int, error: type[SimRobotError]) -> Vector:
    """value as `size` finite float64s, or `error` naming label and what was expected."""
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise error(f"{label} must be {size} numbers, got {value!r}") from exc
    if array.shape != (size,):
        raise error(f"{label} must have {size} entries, got {value!r}")
    if not np.isfinite(array).all():
        raise error(f"{label} must be finite, got {value!r}")
    return array
