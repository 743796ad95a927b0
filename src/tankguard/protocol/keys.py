"""Every zenoh key expression of tankguard, in one place.

All keys of one robot live under ``tankguard/<robot>/``, so several robots share one zenoh
network and a recorder can take ``tankguard/**``. The simulator's ground truth lives under
``tankguard/<robot>/sim/``, a prefix no controller subscribes to. The one controller that
may command the robot holds a lease (``srv/claim``), kept alive by a token under ``lease/``.

The loop itself (a state out, its command back, every tick) runs on ``tankguard/<robot>/@loop/``:
a verbatim chunk, which ``**`` never matches, so only the two ends of the loop hear it. Each
message a third process hears costs the loop's CPUs a socket write and a wake-up, so the
robot-server bundles the states it sent and the commands it received (Bundle.msg, ten ticks a
message) onto ``state`` and ``command``, the topics a recording has.
"""

from __future__ import annotations

import re
from typing import Final

from tankguard.protocol.errors import ConfigError

__all__ = [
    "ALL",
    "DEFAULT_ROBOT_NAME",
    "ROOT",
    "RobotKeys",
    "validate_robot_name",
]

ROOT: Final = "tankguard"
ALL: Final = f"{ROOT}/**"
# The robot's name in the key space (tankguard/<name>/...) when none is given.
DEFAULT_ROBOT_NAME: Final = "panda"

_NAME = re.compile(r"[A-Za-z0-9_\-]+")


def validate_robot_name(name: str) -> str:
    """A robot name is one key chunk: letters, digits, '_' and '-'."""
    if not _NAME.fullmatch(name):
        raise ConfigError(
            f"robot name {name!r} is not valid: use letters, digits, '_' and '-' (e.g. 'panda')"
        )
    return name


class RobotKeys:
    """The key expressions of one robot."""

    __slots__ = (
        "alive_prefix",
        "all",
        "automatic_error_recovery",
        "claim",
        "command",
        "command_error",
        "gripper_grasp",
        "gripper_homing",
        "gripper_move",
        "gripper_state",
        "gripper_stop",
        "lease_prefix",
        "loop_command",
        "loop_state",
        "name",
        "release",
        "safety_events",
        "set_collision_behavior",
        "sim_ground_truth",
        "sim_human_truth",
        "sim_prefix",
        "sim_world_truth",
        "state",
        "tank_state",
    )

    def __init__(self, robot: str) -> None:
        self.name = validate_robot_name(robot)
        base = f"{ROOT}/{robot}"
        self.all = f"{base}/**"
        self.state = f"{base}/state"
        self.command = f"{base}/command"
        self.loop_state = f"{base}/@loop/state"
        self.loop_command = f"{base}/@loop/command"
        self.command_error = f"{base}/events/command_error"
        self.set_collision_behavior = f"{base}/srv/set_collision_behavior"
        self.automatic_error_recovery = f"{base}/srv/automatic_error_recovery"
        self.claim = f"{base}/srv/claim"
        self.release = f"{base}/srv/release"
        self.lease_prefix = f"{base}/lease"
        self.sim_prefix = f"{base}/sim"
        self.sim_ground_truth = f"{base}/sim/ground_truth"
        self.sim_world_truth = f"{base}/sim/world_truth"
        self.sim_human_truth = f"{base}/sim/human_truth"
        self.tank_state = f"{base}/safety/tanks"
        self.safety_events = f"{base}/safety/events"
        self.alive_prefix = f"{base}/alive"
        self.gripper_state = f"{base}/gripper/state"
        self.gripper_homing = f"{base}/gripper/srv/homing"
        self.gripper_move = f"{base}/gripper/srv/move"
        self.gripper_grasp = f"{base}/gripper/srv/grasp"
        self.gripper_stop = f"{base}/gripper/srv/stop"

    def lease(self, holder: str) -> str:
        """The liveliness token a lease holder keeps: the lease ends when the token does."""
        return f"{self.lease_prefix}/{validate_robot_name(holder)}"

    def alive(self, service: str) -> str:
        """The liveliness token of one service of this robot."""
        return f"{self.alive_prefix}/{validate_robot_name(service)}"
