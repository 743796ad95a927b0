"""The sim's truth of each tick on the sim keys, for the recorder: ground (contact), world and
human truth, ten ticks a Bundle each (BundledPublisher), each flushing on a tick of its own."""

from __future__ import annotations

from collections.abc import Iterator

import zenoh

from tankguard.backends.seam import GroundTruthSource
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import SimGroundTruth, SimHumanTruth, SimWorldTruth
from tankguard.services.bundled_publisher import RECORD_BUNDLE_TICKS, BundledPublisher

__all__ = ["SimTruth", "SimTruthPublisher", "truth_of"]

SimTruth = tuple[SimGroundTruth, SimWorldTruth | None, SimHumanTruth | None]


def truth_of(source: GroundTruthSource) -> SimTruth:
    """The source's truth of its current tick (None: a scene without a world or a human)."""
    return source.ground_truth(), source.world_truth(), source.human_truth()


class SimTruthPublisher:
    """Three BundledPublishers; phases: theirs, one each, distinct from the other bundled
    publishers of the same loop."""

    def __init__(self, session: zenoh.Session, keys: RobotKeys, phases: Iterator[int]) -> None:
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
