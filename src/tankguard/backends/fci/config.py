"""The real robot's settings: where it is, how strict about real time, and its thresholds.

A plain dataclass without pylibfranka, so the robot-server's config loads (and is checked)
on a machine that has no pylibfranka.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from enum import StrEnum
from typing import Final

import numpy as np

from tankguard.backends.errors import BackendConfigError
from tankguard.protocol.messages import CollisionBehavior
from tankguard.protocol.robot import (
    CONTROL_PERIOD_NS,
    DEFAULT_LOWER_FORCE_THRESHOLDS,
    DEFAULT_LOWER_TORQUE_THRESHOLDS,
    DEFAULT_UPPER_FORCE_THRESHOLDS,
    DEFAULT_UPPER_TORQUE_THRESHOLDS,
)
from tankguard.protocol.validation import (
    boolean,
    choice,
    integer,
    record_from_table,
    reraised,
    string,
)
from tankguard.sim_robot.collision import CollisionThresholds
from tankguard.sim_robot.errors import CollisionBehaviorError

__all__ = ["SERVICE", "FciConfig", "RealtimeConfig"]

SERVICE: Final = "robot-server"  # whose stderr the bridge and its hand worker write to
_TABLE: Final = "robot_server.fci"
# Below 50 us no controller over zenoh answers; above 900 us nothing of the 1 ms is left for
# libfranka's send, the network and the robot's own step.
_MIN_DEADLINE_US: Final = 50
_MAX_DEADLINE_US: Final = CONTROL_PERIOD_NS // 1000 - 100
_THRESHOLDS: Final = (
    "lower_torque_thresholds",
    "upper_torque_thresholds",
    "lower_force_thresholds",
    "upper_force_thresholds",
)


class RealtimeConfig(StrEnum):
    """libfranka's RealtimeConfig: enforce a real-time kernel (a real robot) or not (a sim)."""

    ENFORCE = "enforce"
    IGNORE = "ignore"


@dataclass(frozen=True)
class FciConfig:
    """How the robot-server reaches a robot through pylibfranka.

    robot_ip: the robot's FCI address (the Control's, not the Arm's base); required.
    realtime: "enforce" (libfranka's default) refuses a kernel without real-time scheduling;
        "ignore" runs anyway, for an FCI simulator such as franky-sim, never for a real arm.
    command_deadline_us: how long after a state is published the controller's command may
        arrive [us]; later, the last torque is held and the command counted late. The rest of
        the 1 ms period is libfranka's: its send, the network and the robot's own step.
    gripper: connect the Franka Hand and serve it (false for an arm without a hand).
    lower_/upper_torque_thresholds, lower_/upper_force_thresholds: set_collision_behavior at
        connect [N m], [N, N m]; the defaults are franka_ros's.
    """

    robot_ip: str | None = None
    realtime: RealtimeConfig = RealtimeConfig.ENFORCE
    command_deadline_us: int = 300
    gripper: bool = True
    lower_torque_thresholds: tuple[float, ...] = tuple(DEFAULT_LOWER_TORQUE_THRESHOLDS.tolist())
    upper_torque_thresholds: tuple[float, ...] = tuple(DEFAULT_UPPER_TORQUE_THRESHOLDS.tolist())
    lower_force_thresholds: tuple[float, ...] = tuple(DEFAULT_LOWER_FORCE_THRESHOLDS.tolist())
    upper_force_thresholds: tuple[float, ...] = tuple(DEFAULT_UPPER_FORCE_THRESHOLDS.tolist())

    def __post_init__(self) -> None:
        with reraised(BackendConfigError.from_validation):
            if self.robot_ip is not None:
                string(f"{_TABLE}.robot_ip", self.robot_ip)
            object.__setattr__(
                self, "realtime", choice(f"{_TABLE}.realtime", self.realtime, RealtimeConfig)
            )
            integer(
                f"{_TABLE}.command_deadline_us",
                self.command_deadline_us,
                minimum=_MIN_DEADLINE_US,
                maximum=_MAX_DEADLINE_US,
            )
            boolean(f"{_TABLE}.gripper", self.gripper)
        try:
            thresholds = CollisionThresholds.create(
                self.lower_torque_thresholds,
                self.upper_torque_thresholds,
                self.lower_force_thresholds,
                self.upper_force_thresholds,
            )
        except CollisionBehaviorError as exc:
            raise BackendConfigError(f"{_TABLE} thresholds: {exc}") from exc
        arrays = (
            thresholds.lower_torque,
            thresholds.upper_torque,
            thresholds.lower_force,
            thresholds.upper_force,
        )
        for name, values in zip(_THRESHOLDS, arrays, strict=True):
            object.__setattr__(self, name, tuple(values.tolist()))

    @property
    def command_deadline_ns(self) -> int:
        """command_deadline_us [ns]."""
        return self.command_deadline_us * 1000

    def collision_behavior(self) -> CollisionBehavior:
        """The thresholds to set at connect, as the protocol's request."""
        return CollisionBehavior(*(np.array(getattr(self, name)) for name in _THRESHOLDS))

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, object]) -> FciConfig:
        """From the [robot_server.fci] table; unknown keys are refused, naming the valid ones."""
        return record_from_table(cls, mapping, _TABLE)
