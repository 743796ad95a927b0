"""The robot's built-in contact/collision detector: libfranka's setCollisionBehavior semantics.

Between the lower and the upper threshold a *contact* is reported, and it clears when the
signal drops again; above the upper threshold a *collision* is latched until automatic error
recovery, and the robot answers with a reflex. Joint thresholds apply to |tau_ext_hat_filtered|
per joint, Cartesian ones to |O_F_ext_hat_K| per component [fx fy fz tx ty tz].
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from tankguard.protocol.messages import CollisionBehavior
from tankguard.protocol.robot import (
    DEFAULT_LOWER_FORCE_THRESHOLDS,
    DEFAULT_LOWER_TORQUE_THRESHOLDS,
    DEFAULT_UPPER_FORCE_THRESHOLDS,
    DEFAULT_UPPER_TORQUE_THRESHOLDS,
    NUM_JOINTS,
    Vector,
)
from tankguard.protocol.validation import reraised, vector
from tankguard.sim_robot.errors import CollisionBehaviorError

__all__ = ["CollisionDetector", "CollisionThresholds"]

_CARTESIAN = 6


def _threshold_vector(name: str, values: object, size: int) -> Vector:
    with reraised(CollisionBehaviorError.from_validation):
        array = vector(name, values, size)
    if (array < 0).any():
        raise CollisionBehaviorError(f"{name} must be >= 0, got {array.tolist()}")
    array.setflags(write=False)
    return array


@dataclass(frozen=True, slots=True)
class CollisionThresholds:
    """Validated set_collision_behavior thresholds (read-only arrays).

    Attributes:
        lower_torque: contact above this, per joint [N m].
        upper_torque: collision above this, per joint [N m].
        lower_force: contact above this, [fx fy fz] [N] and [tx ty tz] [N m].
        upper_force: collision above this, same units.
    """

    lower_torque: Vector
    upper_torque: Vector
    lower_force: Vector
    upper_force: Vector

    @classmethod
    def create(
        cls,
        lower_torque: Sequence[float] | Vector = DEFAULT_LOWER_TORQUE_THRESHOLDS,
        upper_torque: Sequence[float] | Vector = DEFAULT_UPPER_TORQUE_THRESHOLDS,
        lower_force: Sequence[float] | Vector = DEFAULT_LOWER_FORCE_THRESHOLDS,
        upper_force: Sequence[float] | Vector = DEFAULT_UPPER_FORCE_THRESHOLDS,
    ) -> CollisionThresholds:
        """Validated thresholds: sizes 7, 7, 6, 6; finite; >= 0; lower <= upper.

        Raises CollisionBehaviorError naming the first violation.
        """
        lt = _threshold_vector("lower_torque_thresholds", lower_torque, NUM_JOINTS)
        ut = _threshold_vector("upper_torque_thresholds", upper_torque, NUM_JOINTS)
        lf = _threshold_vector("lower_force_thresholds", lower_force, _CARTESIAN)
        uf = _threshold_vector("upper_force_thresholds", upper_force, _CARTESIAN)
        for kind, lower, upper in (("torque", lt, ut), ("force", lf, uf)):
            crossed = np.flatnonzero(lower > upper)
            if crossed.size:
                raise CollisionBehaviorError(
                    f"lower_{kind}_thresholds must be <= upper_{kind}_thresholds; "
                    f"not at indices {crossed.tolist()}: lower {lower.tolist()}, "
                    f"upper {upper.tolist()}"
                )
        return cls(lt, ut, lf, uf)

    @classmethod
    def from_message(cls, behavior: CollisionBehavior) -> CollisionThresholds:
        """From the protocol's CollisionBehavior request (validated as create)."""
        return cls.create(
            behavior.lower_torque_thresholds,
            behavior.upper_torque_thresholds,
            behavior.lower_force_thresholds,
            behavior.upper_force_thresholds,
        )

    def to_message(self) -> CollisionBehavior:
        """As the protocol's CollisionBehavior (copies)."""
        return CollisionBehavior(
            self.lower_torque.copy(),
            self.upper_torque.copy(),
            self.lower_force.copy(),
            self.upper_force.copy(),
        )


def _latch(above: npt.NDArray[np.bool_], latched: Vector) -> bool:
    """Latch the flags above in place; whether one of them was not latched yet."""
    if not np.count_nonzero(above):
        return False
    new = bool(np.count_nonzero(latched[above] == 0.0))
    latched[above] = 1.0
    return new


class CollisionDetector:
    """Contact flags (live) and collision flags (latched) from the robot's external estimates."""

    __slots__ = (
        "_above",
        "_above_force",
        "_above_torque",
        "_abs_force",
        "_abs_torque",
        "_lower",
        "_magnitude",
        "_thresholds",
        "_upper",
        "cartesian_collision",
        "joint_collision",
    )

    def __init__(self, thresholds: CollisionThresholds) -> None:
        self.thresholds = thresholds
        self.joint_collision = np.zeros(NUM_JOINTS)
        self.cartesian_collision = np.zeros(_CARTESIAN)
        self._magnitude = np.zeros(NUM_JOINTS + _CARTESIAN)
        self._above = np.zeros(NUM_JOINTS + _CARTESIAN, dtype=bool)
        self._abs_torque, self._abs_force = np.split(self._magnitude, [NUM_JOINTS])
        self._above_torque, self._above_force = np.split(self._above, [NUM_JOINTS])

    @property
    def thresholds(self) -> CollisionThresholds:
        """The thresholds in force (set_collision_behavior replaces them)."""
        return self._thresholds

    @thresholds.setter
    def thresholds(self, thresholds: CollisionThresholds) -> None:
        self._thresholds = thresholds
        # The joints' torques and the wrench side by side: one comparison a tick for both.
        self._lower = np.concatenate([thresholds.lower_torque, thresholds.lower_force])
        self._upper = np.concatenate([thresholds.upper_torque, thresholds.upper_force])

    def clear(self) -> None:
        """Drop the latched collisions (automatic error recovery)."""
        self.joint_collision[:] = 0.0
        self.cartesian_collision[:] = 0.0

    def update(self, tau_ext: Vector, f_ext: Vector) -> tuple[Vector, Vector, bool, bool]:
        """One tick: (joint_contact, cartesian_contact, new joint collision, new cartesian one).

        Args:
            tau_ext: tau_ext_hat_filtered [N m].
            f_ext: O_F_ext_hat_K [N, N m].

        The contact arrays are new (0./1.); the latched collisions are updated in
        self.joint_collision and self.cartesian_collision. "New" means a threshold crossed
        that was not latched yet.
        """
        n = NUM_JOINTS
        magnitude, above = self._magnitude, self._above
        np.abs(tau_ext, out=self._abs_torque)
        np.abs(f_ext, out=self._abs_force)
        np.greater(magnitude, self._lower, out=above)
        contact = above.astype(np.float64)
        # lower <= upper: nothing above the lower thresholds, nothing above the upper ones.
        if not np.count_nonzero(above):
            return contact[:n], contact[n:], False, False
        np.greater(magnitude, self._upper, out=above)
        new_joint = _latch(self._above_torque, self.joint_collision)
        new_cartesian = _latch(self._above_force, self.cartesian_collision)
        return contact[:n], contact[n:], new_joint, new_cartesian
