"""What a robot's loop publishes for the recorder beside the loop itself: the states it sent,
the commands it took and the sim's truth (ground, world, human) of each tick.

Only the recorder hears these, so each goes ten ticks a Bundle (BundledPublisher), and each
stream flushes on a tick of its own (phases 0, 2, 4...), never all on one tick.
"""

from __future__ import annotations

from collections.abc import Iterator

import zenoh

from tankguard.backends.seam import GroundTruthSource
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import (
    RobotState,
    SimGroundTruth,
    SimHumanTruth,
    SimWorldTruth,
    TorqueCommand,
)
from tankguard.services.bundled_publisher import RECORD_BUNDLE_TICKS, BundledPublisher

__all__ = ["RunRecord", "SimTruth", "SimTruthPublisher", "truth_of"]

SimTruth = tuple[SimGroundTruth, SimWorldTruth | None, SimHumanTruth | None]


def truth_of(source: GroundTruthSource) -> SimTruth:
    """The source's truth of its current tick (None: a scene without a world or a human)."""
    return source.ground_truth(), source.world_truth(), source.human_truth()


def _phases() -> Iterator[int]:
    return iter(range(0, RECORD_BUNDLE_TICKS, 2))


class SimTruthPublisher:
    """The sim's truth on the sim keys; phases: its three streams', distinct from those of the
    other bundled streams of the same loop (default: the first three)."""

    def __init__(
        self, session: zenoh.Session, keys: RobotKeys, phases: Iterator[int] | None = None
    ) -> None:
        phases = _phases() if phases is None else phases
        kinds = (
            (keys.sim_ground_truth, SimGroundTruth),
            (keys.sim_world_truth, SimWorldTruth),
            (keys.sim_human_truth, SimHumanTruth),
        )
        self._publishers = tuple(
            BundledPublisher(session, key, cls, RECORD_BUNDLE_TICKS, next(phases))
            for key, cls in kinds
        )

    def put(self, truth: SimTruth) -> None:
        for publisher, message in zip(self._publishers, truth, strict=True):
            if message is not None:
                publisher.put(message)

    def flush(self) -> None:
        """Send what is still bundling (at a run's end)."""
        for publisher in self._publishers:
            publisher.flush()


class RunRecord:
    """The loop's record on the robot's state and command keys (the topics a recording has),
    and with truth the sim's truth too."""

    def __init__(self, session: zenoh.Session, keys: RobotKeys, *, truth: bool) -> None:
        phases = _phases()
        self.states = BundledPublisher(
            session, keys.state, RobotState, RECORD_BUNDLE_TICKS, next(phases)
        )
        self.commands = BundledPublisher(
            session, keys.command, TorqueCommand, RECORD_BUNDLE_TICKS, next(phases)
        )
        self.truth = SimTruthPublisher(session, keys, phases) if truth else None

    def flush(self) -> None:
        """Send what is still bundling (at a run's end, or a client's)."""
        self.states.flush()
        self.commands.flush()
        if self.truth is not None:
            self.truth.flush()
