"""The seam between the controller service and its control law."""

from __future__ import annotations

from typing import Protocol

from tankguard.protocol.messages import RobotState
from tankguard.protocol.robot import Vector

__all__ = ["ControlLaw"]


class ControlLaw(Protocol):
    """Maps one robot state to the torque to command, as a libfranka torque callback does.

    The result is tau_d [N m] without gravity and friction (the robot adds them). A law keeps
    its own state between ticks; the controller service calls it once per RobotState.
    """

    def tick(self, state: RobotState) -> Vector:
        """The torque command answering this state."""
        ...
