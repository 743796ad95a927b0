"""Collision scenarios drawn from a seed: a battery of hundreds in one table.

A battery file's ``[[generate]]`` table (or ``tankguard experiment --generate N``)::

    [[generate]]
    count = 200                      # scenarios to draw
    seed = 7                         # the draw's seed: the same seed, the same scenarios
    regions = ["hand", "chest"]      # optional: ISO/TS 15066 regions (default: all twelve)
    phases = ["approach"]            # optional: task phases (default: those the TCP moves in)
    constrained = 0.25               # optional: the share of clamped parts (default 0.25)
    speed = [0.05, 0.3]              # optional: [m/s] a free part's speed range
    at = [0.2, 0.8]                  # optional: the range of places along a phase (0..1)
    lateral = 0.5                    # optional: the share of parts coming from the side
    mismatch = ["panda", { friction_scale = 0.85 }]   # optional: cycled over the draws
                                     # (default: the battery's profile)

Each draw is a scenario table of the scenario file's format, read by the same rules
(workflows.scenario): a part on the plan's path at a place of a phase, head-on or from a side
(moving along the base's +y or -y, the operator's left or right), free at a speed or clamped
(still). A free part moves into the path, so that the arm meets it even where the arm itself
is slow; the placement rules of the scenario files apply, and a draw that cannot be placed is
refused by name when the battery runs, counted, never dropped silently.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.control.task_schema import Task
from tankguard.protocol.body_regions import BodyRegion
from tankguard.protocol.robot import Vector
from tankguard.protocol.validation import (
    ValidationError,
    choice,
    integer,
    number,
    numbers,
    reject_unknown,
    string,
)

__all__ = ["MOVING_PHASE_M", "ScenarioGenerator", "moving_phases"]

MOVING_PHASE_M: Final = 0.02
"""[m] a phase whose target lies this far from the one before is one the TCP moves in: a
place along it is a place on a path (the first phase moves from the start pose)."""
_KEYS: Final = (
    "count",
    "seed",
    "regions",
    "phases",
    "constrained",
    "speed",
    "at",
    "lateral",
    "mismatch",
)
# A part from the side moves along one of these (the base's +y or -y) into the path.
_SIDES: Final = ((0.0, 1.0, 0.0), (0.0, -1.0, 0.0))


def moving_phases(task: Task) -> tuple[str, ...]:
    """The task's phases whose target is MOVING_PHASE_M or more from the previous one's."""
    positions = {pose.name: np.array(pose.position) for pose in task.poses}
    moving = []
    previous: Vector | None = None
    for phase in task.phases:
        here = positions[phase.pose]
        if previous is None or float(np.linalg.norm(here - previous)) >= MOVING_PHASE_M:
            moving.append(phase.name)
        previous = here
    return tuple(moving)


def _range(key: str, value: object, default: tuple[float, float]) -> tuple[float, float]:
    if value is None:
        return default
    low, high = numbers(key, value, 2)
    if not 0.0 <= low <= high:
        raise ValidationError(key, "[low, high] with 0 <= low <= high", value, "be ordered")
    return low, high


def _names(key: str, value: object, valid: tuple[str, ...]) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise ValidationError(key, "a non-empty list of names", value, "be a list")
    names = tuple(string(f"{key}[{i}]", v) for i, v in enumerate(value))
    unknown = [n for n in names if n not in valid]
    if unknown:
        raise ValidationError(key, f"names of {', '.join(valid)}", unknown, "be known")
    return names


@dataclass(frozen=True)
class ScenarioGenerator:
    """What a [[generate]] table draws from; scenarios() draws."""

    count: int
    seed: int
    regions: tuple[BodyRegion, ...]
    phases: tuple[str, ...]
    constrained: float
    speed: tuple[float, float]
    at: tuple[float, float]
    lateral: float
    mismatch: tuple[str | Mapping[str, object], ...]

    @classmethod
    def from_mapping(cls, mapping: Mapping[str, object], task: Task) -> ScenarioGenerator:
        """From a [[generate]] table, for this task's phases; ValidationError on a bad key."""
        reject_unknown(mapping, _KEYS, "[[generate]]")
        regions = mapping.get("regions")
        phases = mapping.get("phases")
        mismatch = mapping.get("mismatch", [{}])
        if not isinstance(mismatch, list) or not mismatch:
            raise ValidationError("mismatch", "a non-empty list of profiles", mismatch, "be a list")
        profiles: list[str | Mapping[str, object]] = []
        for i, profile in enumerate(mismatch):
            if not isinstance(profile, str | Mapping):
                raise ValidationError(
                    f"mismatch[{i}]", "a profile", profile, "be a name or a table"
                )
            profiles.append(profile)
        return cls(
            count=integer("count", mapping.get("count"), minimum=1),
            seed=integer("seed", mapping.get("seed", 0), minimum=0),
            regions=tuple(BodyRegion)
            if regions is None
            else tuple(
                choice(f"regions[{i}]", r, BodyRegion)
                for i, r in enumerate(_names("regions", regions, tuple(BodyRegion)))
            ),
            phases=moving_phases(task)
            if phases is None
            else _names("phases", phases, tuple(p.name for p in task.phases)),
            constrained=number(
                "constrained", mapping.get("constrained", 0.25), minimum=0.0, maximum=1.0
            ),
            speed=_range("speed", mapping.get("speed"), (0.05, 0.3)),
            at=_range("at", mapping.get("at"), (0.2, 0.8)),
            lateral=number("lateral", mapping.get("lateral", 0.5), minimum=0.0, maximum=1.0),
            mismatch=tuple(profiles),
        )

    def scenarios(self) -> list[dict[str, object]]:
        """The draws, as scenario tables, in order; the same for the same generator."""
        rng = np.random.default_rng(self.seed)
        tables: list[dict[str, object]] = []
        for i in range(self.count):
            region = self.regions[int(rng.integers(len(self.regions)))]
            phase = self.phases[int(rng.integers(len(self.phases)))]
            constrained = bool(rng.random() < self.constrained)
            speed = 0.0 if constrained else float(rng.uniform(*self.speed))
            human: dict[str, object] = {
                "region": region.value,
                "constrained": constrained,
                "speed": round(speed, 3),
                "phase": phase,
                "at": round(float(rng.uniform(*self.at)), 3),
            }
            if rng.random() < self.lateral:
                human["direction"] = list(_SIDES[int(rng.integers(len(_SIDES)))])
            tables.append(
                {
                    "name": f"gen{self.seed}_{i:04d}_{region.value}_{phase}",
                    # Each draw its own noise seed, apart from any hand-written scenario's.
                    "seed": 1_000_000 + self.seed * 10_000 + i,
                    "mismatch": self.mismatch[i % len(self.mismatch)],
                    "human": human,
                }
            )
        return tables
