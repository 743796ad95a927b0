"""Whether a recorded run was nominal, the one test every learning from runs applies (the
budget's calibration and adaptation, the feed-forward's learning): a run in which the tanks saw
a collision or reacted to one, a run with a reflex, and a run whose task was not completed
teach nothing, so that a collision is never learned as the plant's nominal behaviour."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

from tankguard.analysis.task_verdict import TaskVerdict
from tankguard.protocol.messages import SafetyEvent, SafetyEventKind

__all__ = ["why_not_nominal"]

_COLLISION: Final = frozenset(
    {SafetyEventKind.COLLISION_DETECTED, SafetyEventKind.DRAIN_STARTED, SafetyEventKind.COMPLIANT}
)


def why_not_nominal(events: Sequence[SafetyEvent], verdict: TaskVerdict) -> str | None:
    """Why the run with these safety events and this verdict was not nominal (None: it was)."""
    saw = sorted({SafetyEventKind(e.kind).name for e in events if e.kind in _COLLISION})
    if saw:
        return f"the tanks saw a collision ({', '.join(saw)})"
    if verdict.reflex:
        return "the robot went into a reflex"
    if not verdict.task_completed:
        return "the task was not completed"
    return None
