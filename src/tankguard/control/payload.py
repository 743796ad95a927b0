"""When the grasped payload is held: its weight in [0, 1] along the task, after the gripper.

A grasp fades the payload in over ramp (minimum-jerk), a move or homing (a release) fades it
out, so that the torque that compensates its gravity stays continuous. The baseline's gravity
compensation and the optimiser's model of the arm both follow this one schedule.
"""

from __future__ import annotations

from tankguard.control.errors import ControlError
from tankguard.control.task import GripperActionKind
from tankguard.control.timeline import PhaseTimeline
from tankguard.control.virtual_frame import minimum_jerk

__all__ = ["PayloadSchedule"]


class PayloadSchedule:
    """The payload's weight over a task's timeline; ramp_ns [ns] > 0 is the fade's length."""

    def __init__(self, timeline: PhaseTimeline, ramp_ns: int) -> None:
        if ramp_ns <= 0:
            raise ControlError(f"the payload's ramp must be > 0 ns, got {ramp_ns}")
        self._ramp_ns = ramp_ns
        self._events: list[tuple[int, float, float]] = []  # (time, weight then, aimed at)
        weight = 0.0
        for phase, end in zip(timeline.phases, timeline.ends_ns, strict=True):
            action = phase.gripper
            if action is None:
                continue
            target = 1.0 if action.action is GripperActionKind.GRASP else 0.0
            if self._events:
                weight = self.weight(end)  # should the previous fade not have finished
            self._events.append((end, weight, target))

    def weight(self, t: int) -> float:
        """How much of the payload is held at t [ns], in [0, 1]."""
        weight = 0.0
        for event_time, start, target in self._events:
            if t <= event_time:
                break
            s, _ = minimum_jerk((t - event_time) / self._ramp_ns)
            weight = start + (target - start) * s
        return weight
