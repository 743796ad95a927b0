"""A collision scenario file (TOML): who enters the robot's path, where, when, how fast.

::

    name = "chest_transfer"          # optional (default: the file's stem)
    seed = 101                       # the sim's noise seed (default 0)
    mismatch = "panda"               # a SimConfig mismatch profile, or a table of its fields
                                     # (default: the panda profile; a table's base too)

    [human]
    region = "chest"                 # protocol.body_regions: skull, face, ..., hand, thigh, ...
    constrained = true               # backed by a wall (stands still) or a free mass
    speed = 0.0                      # [m/s] an unconstrained part's speed into the path
    phase = "transfer"               # where: on the plan's TCP path, in this task phase ...
    at = 0.5                         # ... at this fraction of it (0..1): the TCP meets it then
    direction = [-1, 0, 0]           # optional: its axis, towards the robot (default: head-on)
    # or, instead of phase/at, an explicit place: position = [x, y, z] [m],
    # direction = [dx, dy, dz] (the part's motion, towards the robot), arrive_s = 12.0 [s]
    appear_s = 10.0                  # optional: when it enters the scene

On the path, the part stands (or arrives) where the plan's TCP is at that moment, facing the
TCP's motion head-on unless a direction is given; it appears at the latest tick at which the
plan's arm is still HAND_CLEARANCE from the hand and ARM_CLEARANCE from the arm's links, and
the peg PEG_CLEARANCE while it stands on its stand, so it never appears inside them (a pad
appearing in a link is struck by the contact solver, not by the robot's motion), and it is
never inside the table, the stand or the block. A part on the
path that is never clear stands farther back along its axis, ahead of the arm on its way, as far
as it takes; an explicit place that is never clear is refused. Every error is a
ScenarioFileError naming the key path (``human.speed``) and what was expected.
"""

from __future__ import annotations

import itertools
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from tankguard.control.plan import Plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_schema import Task
from tankguard.control.timeline import PhaseTimeline
from tankguard.protocol.body_regions import BodyRegion
from tankguard.protocol.robot import Vector
from tankguard.protocol.validation import (
    boolean,
    choice,
    integer,
    number,
    numbers,
    reject_unknown,
    reraised,
    table,
)
from tankguard.sim_robot.config import PANDA_PROFILE, MismatchProfile, SimConfig
from tankguard.sim_robot.errors import SimRobotError
from tankguard.sim_robot.human import HUMAN_PAD_RADIUS, HumanContact
from tankguard.workflows.errors import ScenarioFileError

__all__ = [
    "ARM_CLEARANCE",
    "HAND_CLEARANCE",
    "PEG_CLEARANCE",
    "Scenario",
    "load_scenario",
    "scenario_from_mapping",
]

ARM_CLEARANCE: Final = 0.16
"""[m] a part appears at least this far from the arm's skeleton (the segments between its
links' origins): the pad's radius, a link's radius and a margin."""
HAND_CLEARANCE: Final = 0.18
"""[m] and this far from the hand's axis (flange to TCP, and on to a held peg's tip): the pad's
radius, the hand's half-width with open fingers (~0.1 m) and a margin."""
_ARM: Final = tuple(f"panda_link{i}" for i in range(1, 9))
_REACH_BELOW_TCP: Final = 0.1  # [m] a held peg's length beyond the TCP
PEG_CLEARANCE: Final = 0.08
"""[m] and this far from the peg's axis while it stands on its stand: the pad's radius, the
peg's, and a margin (a body part touches what the robot moves, the peg too)."""
_SHIFTS: Final = 5
_SHIFT_MARGIN: Final = 0.01  # [m] beyond what a placement fell short by, each shift

_TOP_KEYS: Final = ("name", "seed", "mismatch", "human")
_HUMAN_KEYS: Final = (
    "region",
    "constrained",
    "speed",
    "phase",
    "at",
    "position",
    "direction",
    "arrive_s",
    "appear_s",
)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; human None is a nominal run. place() resolves it on a plan."""

    name: str
    seed: int = 0
    mismatch: MismatchProfile = PANDA_PROFILE
    human: Mapping[str, object] | None = None

    def sim_config(self, task: Task, plan: Plan, model: RobotModel) -> SimConfig:
        """The sim for this scenario: the task's world, its seed, mismatch and human."""
        human = None if self.human is None else _place(self.human, task, plan, model)
        return SimConfig(
            seed=self.seed, mismatch=self.mismatch, world=task.environment, human=human
        )

    def arrive_s(self, task: Task) -> float | None:
        """[s] when the part is due on the robot's path (None for a nominal run)."""
        if self.human is None:
            return None
        if "arrive_s" in self.human:
            return _number(self.human, "arrive_s")
        return _phase_time(self.human, task)


def _human(mapping: object) -> dict[str, object]:
    mapping = table("human", mapping)
    reject_unknown(mapping, _HUMAN_KEYS, "[human]", "human")
    human: dict[str, object] = {}
    if "region" not in mapping:
        raise ScenarioFileError("missing: a body part needs its region", "human.region")
    region = mapping["region"]
    if region not in {r.value for r in BodyRegion}:
        valid = ", ".join(r.value for r in BodyRegion)
        raise ScenarioFileError(f"unknown region {region!r}; valid: {valid}", "human.region")
    human["region"] = region
    constrained = boolean("human.constrained", mapping.get("constrained", False))
    human["constrained"] = constrained
    speed = number("human.speed", mapping.get("speed", 0.0), minimum=0.0)
    if constrained and speed != 0.0:
        raise ScenarioFileError(
            f"a constrained body part stands still: speed must be 0, got {speed}", "human.speed"
        )
    human["speed"] = speed
    on_path = "phase" in mapping or "at" in mapping
    explicit = [k for k in ("position", "arrive_s") if k in mapping]
    if on_path == bool(explicit):
        raise ScenarioFileError(
            "give either phase and at (a place on the plan's path) or position, direction and "
            "arrive_s (an explicit place)",
            "human",
        )
    if on_path:
        for key in ("phase", "at"):
            if key not in mapping:
                raise ScenarioFileError(f"missing: a place on the path needs {key}", f"human.{key}")
        if not isinstance(mapping["phase"], str):
            raise ScenarioFileError(
                f"expected a phase name, got {mapping['phase']!r}", "human.phase"
            )
        human["phase"] = mapping["phase"]
        at = number("human.at", mapping["at"], minimum=0.0)
        if at > 1.0:
            raise ScenarioFileError(f"expected a fraction in [0, 1], got {at}", "human.at")
        human["at"] = at
    else:
        for key in ("position", "direction", "arrive_s"):
            if key not in mapping:
                raise ScenarioFileError(f"missing: an explicit place needs {key}", f"human.{key}")
        human["position"] = numbers("human.position", mapping["position"], 3)
        human["arrive_s"] = number("human.arrive_s", mapping["arrive_s"], minimum=0.0)
    if "direction" in mapping:
        direction = numbers("human.direction", mapping["direction"], 3)
        if not any(direction):
            raise ScenarioFileError("expected a non-zero direction", "human.direction")
        human["direction"] = direction
    if "appear_s" in mapping:
        human["appear_s"] = number("human.appear_s", mapping["appear_s"], minimum=0.0)
    return human


@reraised(ScenarioFileError.from_validation)
def scenario_from_mapping(
    mapping: Mapping[str, object], default_name: str, profile: str = "panda"
) -> Scenario:
    """A scenario from a parsed TOML table (a scenario file, or a battery's [[scenarios]]);
    profile: the mismatch profile where it names none, and a mismatch table's base."""
    reject_unknown(mapping, _TOP_KEYS, "a scenario")
    name = mapping.get("name", default_name)
    if not isinstance(name, str) or not name or "/" in name:
        raise ScenarioFileError(f"expected a non-empty name without '/', got {name!r}", "name")
    seed = integer("seed", mapping.get("seed", 0), minimum=0)
    raw = mapping.get("mismatch", profile)
    try:
        table = {"profile": raw} if isinstance(raw, str) else raw
        if not isinstance(table, Mapping):
            raise ScenarioFileError(f"expected a profile name or a table, got {raw!r}", "mismatch")
        mismatch = MismatchProfile.from_mapping(table, base=profile)
    except SimRobotError as exc:
        raise ScenarioFileError(str(exc), "mismatch") from None
    human = _human(mapping["human"]) if "human" in mapping else None
    return Scenario(name=name, seed=seed, mismatch=mismatch, human=human)


def load_scenario(path: Path) -> Scenario:
    """A scenario file; ScenarioFileError (naming the file and the key) if it is invalid."""
    try:
        mapping = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioFileError(f"{path}: not TOML: {exc}") from None
    try:
        return scenario_from_mapping(mapping, path.stem)
    except ScenarioFileError as exc:
        raise ScenarioFileError(f"{path}: {exc.reason}", exc.key_path) from None


def _number(human: Mapping[str, object], key: str) -> float:
    """A number of a validated human table (validated by _human, narrowed here)."""
    return number(f"human.{key}", human[key])


def _phase_time(human: Mapping[str, object], task: Task) -> float:
    names = [phase.name for phase in task.phases]
    if human["phase"] not in names:
        raise ScenarioFileError(
            f"unknown phase {human['phase']!r}; the task's phases: {', '.join(names)}",
            "human.phase",
        )
    start = 0.0
    for phase in task.phases:
        if phase.name == human["phase"]:
            return start + _number(human, "at") * phase.duration
        start += phase.duration
    raise AssertionError("unreachable")  # pragma: no cover


def _place(human: Mapping[str, object], task: Task, plan: Plan, model: RobotModel) -> HumanContact:
    """The HumanContact on the plan: explicit, or where the TCP is at the phase's moment."""
    if "position" in human:
        position = np.array(human["position"])
        direction = np.array(human["direction"])
        arrive = _number(human, "arrive_s")
    else:
        arrive = _phase_time(human, task)
        i = min(round(arrive / plan.dt_s), plan.q.shape[0] - 2)
        position = model.t_world_tcp(plan.q[i])[:3, 3]
        velocity = model.t_world_tcp(plan.q[i + 1])[:3, 3] - position
        if "direction" in human:
            direction = np.array(human["direction"])
        elif np.linalg.norm(velocity) < 1e-9:
            raise ScenarioFileError(
                f"the plan's TCP stands still at {arrive:.2f} s: nothing would meet the part "
                "head-on (give a direction)",
                "human.at",
            )
        else:
            direction = -velocity / np.linalg.norm(velocity)  # head-on
    appear = human.get("appear_s")
    if appear is None:
        speed = _number(human, "speed")
        scene = _Scene.of(task, plan, model)
        appear, short = _appear_time(position, direction, speed, arrive, scene)
        # A part on the path that is never clear stands farther back along its axis, ahead of
        # the arm on its way, until it can appear clear (an explicit place is kept).
        for _ in range(_SHIFTS if "position" not in human else 0):
            if appear is not None:
                break
            position = position - direction / np.linalg.norm(direction) * (short + _SHIFT_MARGIN)
            appear, short = _appear_time(position, direction, speed, arrive, scene)
        if appear is None:
            raise ScenarioFileError(
                f"the part would appear inside the arm, the peg or the scene ({short:.3f} m too "
                "near even at its best moment): place it elsewhere, give it another direction "
                "or a speed, or set appear_s",
                "human.position" if "position" in human else "human.at",
            )
    try:
        return HumanContact(
            region=choice("human.region", human["region"], BodyRegion),
            position=(float(position[0]), float(position[1]), float(position[2])),
            direction=(float(direction[0]), float(direction[1]), float(direction[2])),
            arrive_s=arrive,
            appear_s=number("human.appear_s", appear),
            speed=_number(human, "speed"),
            constrained=bool(human["constrained"]),
        )
    except SimRobotError as exc:
        raise ScenarioFileError(str(exc), "human") from None


@dataclass(frozen=True)
class _Scene:
    """What a part must be clear of: the plan's arm; the peg while it stands on its stand
    (until the grasp's end [s]: then it is in the hand), as its axis (base, top) [m]; and the
    static scene, the table below its top and the stand's and block's boxes (centre, half
    sizes) [m], which a body part cannot be inside even though the sim lets it pass."""

    plan: Plan
    model: RobotModel
    peg: tuple[float, Vector, Vector]
    table_height: float
    boxes: tuple[tuple[Vector, Vector], ...]

    @classmethod
    def of(cls, task: Task, plan: Plan, model: RobotModel) -> _Scene:
        world = task.environment
        boxes = tuple(
            (
                np.array([xy[0], xy[1], world.table_height + size[2] / 2]),
                np.array(size) / 2,
            )
            for xy, size in ((world.stand_xy, world.stand_size), (world.block_xy, world.block_size))
        )
        return cls(plan, model, _standing_peg(task), world.table_height, boxes)

    def static_clearance(self, point: Vector) -> float:
        """[m] how much farther than the pad's radius the point is from the static scene."""
        nearest = float(point[2]) - self.table_height
        for centre, half in self.boxes:
            outside = np.maximum(np.abs(point - centre) - half, 0.0)
            nearest = min(nearest, float(np.linalg.norm(outside)))
        return nearest - HUMAN_PAD_RADIUS - _SHIFT_MARGIN


def _standing_peg(task: Task) -> tuple[float, Vector, Vector]:
    world = task.environment
    base = np.array(world.peg_base)
    grasp = task.first_grasp()
    grasped = 0.0 if grasp is None else PhaseTimeline(task).ends_ns[grasp] * 1e-9
    return grasped, base, base + np.array([0.0, 0.0, world.peg_length])


def _appear_time(
    position: Vector, direction: Vector, speed: float, arrive: float, scene: _Scene
) -> tuple[float | None, float]:
    """The latest time (10 ms steps) the scene is clear of the part (ARM_CLEARANCE,
    HAND_CLEARANCE, PEG_CLEARANCE, the static scene), or None if it never is (the part would
    appear inside the arm or the peg, and the contact solver, not the robot's motion, would
    strike it; or inside the table, the stand or the block); and by how much it fell short at
    its best moment [m] (0 when clear)."""
    unit = direction / np.linalg.norm(direction)
    plan = scene.plan
    best = -np.inf
    resting = scene.static_clearance(position)  # where it stands once arrived
    t = arrive
    while t >= 0.0:
        where = position - unit * speed * (arrive - t)
        q = plan.q[min(round(t / plan.dt_s), plan.q.shape[0] - 1)]
        clearance = min(_clearance(scene.model, q, where), scene.static_clearance(where), resting)
        grasped, base, top = scene.peg
        if t < grasped:
            clearance = min(clearance, _polyline_distance([base, top], where) - PEG_CLEARANCE)
        if clearance >= 0.0:
            return t, 0.0
        best = max(best, clearance)
        t -= 0.01
    return None, -best


def _clearance(model: RobotModel, q: Vector, point: Vector) -> float:
    """[m] how much farther than its clearance the point is from the arm and the hand (< 0:
    too near)."""
    arm = [model.t_world_frame(q, frame)[:3, 3] for frame in _ARM]
    tcp = model.t_world_tcp(q)
    hand = [arm[-1], tcp[:3, 3], tcp[:3, 3] + _REACH_BELOW_TCP * tcp[:3, 2]]
    return min(
        _polyline_distance(arm, point) - ARM_CLEARANCE,
        _polyline_distance(hand, point) - HAND_CLEARANCE,
    )


def _polyline_distance(points: list[Vector], point: Vector) -> float:
    """[m] the distance from point to the nearest segment between consecutive points."""
    nearest = np.inf
    for a, b in itertools.pairwise(points):
        ab = b - a
        s = float(np.clip(np.dot(point - a, ab) / max(float(np.dot(ab, ab)), 1e-12), 0.0, 1.0))
        nearest = min(nearest, float(np.linalg.norm(point - (a + s * ab))))
    return nearest
