"""The task's records: named poses, phases with their gripper actions, and the task itself.

Everything is validated on construction; every error is a TaskFileError naming the key path
(``phases[2].duration``; phases count from 0) and what was expected. Orientations are stored as
unit quaternions with w >= 0. A task's content_hash is the sha256 of its canonical content: the
validated task, defaults filled in, as sorted-key JSON, so comments, layout, key order and
omitted defaults do not change it, and any value that changes the task does (an orientation
counts as its stored unit quaternion).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Final

import numpy as np

from tankguard.control.errors import TaskFileError
from tankguard.control.rotations import quaternion_from_rpy, rotation_matrix
from tankguard.control.task_checks import checked, require, within
from tankguard.control.task_parameters import ControllerParameters
from tankguard.protocol.body_regions import BodyRegion
from tankguard.protocol.environment import PegInHole
from tankguard.protocol.robot import (
    GRIPPER_DEFAULT_EPSILON,
    GRIPPER_MAX_FORCE,
    GRIPPER_MAX_SPEED,
    HAND_MAX_WIDTH,
    Vector,
)
from tankguard.protocol.validation import (
    choice,
    construct,
    number,
    numbers,
    reject_unknown,
    string,
    table,
)

__all__ = ["GripperAction", "GripperActionKind", "Phase", "Pose", "Task"]

_QUATERNION_NORM_TOLERANCE: Final = 1e-3
_HASH_VERSION: Final = "tankguard-task-1"


def _canonical_quaternion(
    key: str, quaternion: tuple[float, ...]
) -> tuple[float, float, float, float]:
    norm = math.sqrt(sum(x * x for x in quaternion))
    if abs(norm - 1.0) > _QUATERNION_NORM_TOLERANCE:
        raise TaskFileError(
            f"expected a unit quaternion [w, x, y, z] (norm 1 +- {_QUATERNION_NORM_TOLERANCE}), "
            f"got norm {norm:.6g}",
            key,
        )
    # q and -q are one rotation: w >= 0 makes the stored (and hashed) value unique.
    sign = -1.0 if quaternion[0] < 0 else 1.0
    w, x, y, z = (sign * v / norm for v in quaternion)
    return (w, x, y, z)


@dataclass(frozen=True, slots=True)
class Pose:
    """A named TCP pose in the base frame: position [m], orientation as a unit quaternion."""

    name: str
    position: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 0.0)

    @checked
    def __post_init__(self) -> None:
        string("name", self.name)
        object.__setattr__(self, "position", numbers("position", self.position, 3))
        quaternion = numbers("quat_wxyz", self.quat_wxyz, 4)
        object.__setattr__(self, "quat_wxyz", _canonical_quaternion("quat_wxyz", quaternion))

    @classmethod
    @checked
    def from_mapping(cls, name: str, mapping: Mapping[str, object]) -> Pose:
        """From a [poses.NAME] table: position and exactly one of quat_wxyz, rpy."""
        reject_unknown(mapping, ("position", "quat_wxyz", "rpy"), "a pose")
        position = require(mapping, "position", "a pose", " ([x, y, z] [m])")
        has_quaternion, has_rpy = "quat_wxyz" in mapping, "rpy" in mapping
        if has_quaternion == has_rpy:
            raise TaskFileError(
                "expected exactly one orientation, quat_wxyz = [w, x, y, z] or "
                f"rpy = [roll, pitch, yaw] [rad], got {'both' if has_rpy else 'neither'}"
            )
        if has_rpy:
            roll, pitch, yaw = numbers("rpy", mapping["rpy"], 3)
            quaternion: tuple[float, ...] = quaternion_from_rpy(roll, pitch, yaw)
        else:
            quaternion = numbers("quat_wxyz", mapping["quat_wxyz"], 4)
        return construct(cls, {"name": name, "position": position, "quat_wxyz": quaternion})

    def rotation(self) -> Vector:
        """R_world_tcp, 3x3."""
        return rotation_matrix(self.quat_wxyz)

    def transform(self) -> Vector:
        """T_world_tcp, 4x4 [m]."""
        transform = np.eye(4)
        transform[:3, :3] = self.rotation()
        transform[:3, 3] = self.position
        return transform


class GripperActionKind(StrEnum):
    """What the gripper does at the end of a phase (franka_gripper's actions)."""

    GRASP = "grasp"
    MOVE = "move"
    HOMING = "homing"


_ACTION_KEYS: Final[Mapping[GripperActionKind, tuple[tuple[str, ...], tuple[str, ...]]]] = {
    # kind: (required keys, optional keys), besides "action"
    GripperActionKind.GRASP: (("width", "speed", "force"), ("epsilon_inner", "epsilon_outer")),
    GripperActionKind.MOVE: (("width", "speed"), ()),
    GripperActionKind.HOMING: ((), ()),
}
# The hand's limits, checked where the file is read rather than when the robot refuses.
_ACTION_LIMITS: Final = {
    "width": HAND_MAX_WIDTH,
    "speed": GRIPPER_MAX_SPEED,
    "force": GRIPPER_MAX_FORCE,
}


@dataclass(frozen=True, slots=True)
class GripperAction:
    """A gripper request: width [m] in [0, 0.08], speed [m/s] > 0, force [N] > 0, epsilons [m].

    Only the keys of the action are set (grasp: all; move: width, speed; homing: none); the
    others are None.
    """

    action: GripperActionKind
    width: float | None = None
    speed: float | None = None
    force: float | None = None
    epsilon_inner: float | None = None
    epsilon_outer: float | None = None

    @checked
    def __post_init__(self) -> None:
        kind = choice("action", self.action, GripperActionKind)
        object.__setattr__(self, "action", kind)
        required, optional = _ACTION_KEYS[kind]
        if kind is GripperActionKind.GRASP:
            for name in ("epsilon_inner", "epsilon_outer"):
                if getattr(self, name) is None:
                    object.__setattr__(self, name, GRIPPER_DEFAULT_EPSILON)
        for name in ("width", "speed", "force", "epsilon_inner", "epsilon_outer"):
            value = getattr(self, name)
            if name not in required and name not in optional:
                if value is not None:
                    raise TaskFileError(f"a {kind.value} action takes no {name}", name)
                continue
            if value is None:
                raise TaskFileError(f"missing: a {kind.value} action needs {name}", name)
            checked = number(name, value, minimum=0.0, strict_minimum=name in {"speed", "force"})
            limit = _ACTION_LIMITS.get(name)
            if limit is not None and checked > limit:
                raise TaskFileError(f"expected a {name} in [0, {limit}], got {value}", name)
            object.__setattr__(self, name, checked)

    @classmethod
    @checked
    def from_mapping(cls, mapping: Mapping[str, object]) -> GripperAction:
        """From an inline table ``{ action = "grasp", width = ..., ... }``."""
        action = string("action", require(mapping, "action", "a gripper action"))
        kind = choice("action", action, GripperActionKind)
        required, optional = _ACTION_KEYS[kind]
        reject_unknown(mapping, ("action", *required, *optional), f"a {kind.value} action")
        for name in required:
            require(mapping, name, f"a {kind.value} action")
        values = {k: v for k, v in mapping.items() if k != "action"}
        return construct(cls, {**values, "action": kind})

    def to_mapping(self) -> dict[str, object]:
        """The inline table from_mapping reads back: the action and its keys that are set."""
        keys = ("width", "speed", "force", "epsilon_inner", "epsilon_outer")
        set_keys = {k: getattr(self, k) for k in keys if getattr(self, k) is not None}
        return {"action": self.action.value, **set_keys}


@dataclass(frozen=True, slots=True)
class Phase:
    """Move the TCP to ``pose`` within ``duration`` [s] > 0, then run ``gripper`` (if any).

    regions: the body regions (ISO/TS 15066's) a person may put in the arm's way during the
    phase; the plan keeps every point of interest within their transient limits there.
    """

    name: str
    pose: str
    duration: float
    gripper: GripperAction | None = None
    baseline_pose: str | None = None
    regions: tuple[BodyRegion, ...] = ()

    @checked
    def __post_init__(self) -> None:
        string("name", self.name)
        string("pose", self.pose)
        if self.baseline_pose is not None:
            string("baseline_pose", self.baseline_pose)
        object.__setattr__(
            self, "duration", number("duration", self.duration, minimum=0.0, strict_minimum=True)
        )
        if self.gripper is not None and not isinstance(self.gripper, GripperAction):
            raise TaskFileError(f"expected a gripper action, got {self.gripper!r}", "gripper")
        if not isinstance(self.regions, tuple | list):
            raise TaskFileError(f"expected a list of body regions, got {self.regions!r}", "regions")
        regions = tuple(
            choice(f"regions[{i}]", region, BodyRegion) for i, region in enumerate(self.regions)
        )
        if len(set(regions)) != len(regions):
            raise TaskFileError(f"a region is named twice: {list(regions)}", "regions")
        object.__setattr__(self, "regions", regions)

    @classmethod
    @checked
    def from_mapping(cls, mapping: Mapping[str, object]) -> Phase:
        """From one [[phases]] table."""
        reject_unknown(
            mapping, ("name", "pose", "duration", "gripper", "baseline_pose", "regions"), "a phase"
        )
        require(mapping, "name", "a phase", " (a string)")
        require(mapping, "pose", "a phase", " (a name from [poses])")
        require(mapping, "duration", "a phase", " (a number > 0 [s])")
        gripper = None
        if "gripper" in mapping:
            with within("gripper"):
                gripper = GripperAction.from_mapping(table("", mapping["gripper"]))
        keys = ("name", "pose", "duration", "baseline_pose", "regions")
        return construct(cls, {**{k: mapping[k] for k in keys if k in mapping}, "gripper": gripper})

    @property
    def duration_ns(self) -> int:
        """The duration in integer nanoseconds."""
        return round(self.duration * 1e9)


@dataclass(frozen=True, slots=True)
class Task:
    """A validated task. poses keep the file's order; phases run in order from index 0.

    content_hash: sha256 (hex) of the canonical content (see the module's docstring).
    """

    name: str
    poses: tuple[Pose, ...]
    phases: tuple[Phase, ...]
    environment: PegInHole = field(default_factory=PegInHole)
    controller: ControllerParameters = field(default_factory=ControllerParameters)
    description: str = ""
    content_hash: str = field(init=False, repr=False, compare=False)

    @checked
    def __post_init__(self) -> None:
        string("name", self.name)
        if not isinstance(self.description, str):
            raise TaskFileError(f"expected a string, got {self.description!r}", "description")
        if not self.poses:
            raise TaskFileError("expected at least one [poses.NAME] table", "poses")
        if not self.phases:
            raise TaskFileError("expected at least one [[phases]] table", "phases")
        names = [pose.name for pose in self.poses]
        for name in names:
            if names.count(name) > 1:
                raise TaskFileError("the pose name is used twice", f"poses.{name}")
        phase_names: list[str] = []
        for i, phase in enumerate(self.phases):
            if phase.name in phase_names:
                raise TaskFileError(
                    f"expected a unique phase name, {phase.name!r} is also phases"
                    f"[{phase_names.index(phase.name)}]'s",
                    f"phases[{i}].name",
                )
            phase_names.append(phase.name)
            for key in ("pose", "baseline_pose"):
                pose_name = getattr(phase, key)
                if pose_name is not None and pose_name not in names:
                    raise TaskFileError(
                        f"no pose named {pose_name!r}; the poses are: {', '.join(names)}",
                        f"phases[{i}].{key}",
                    )
        object.__setattr__(self, "content_hash", _content_hash(self))

    def pose(self, name: str) -> Pose:
        """The pose called name."""
        for pose in self.poses:
            if pose.name == name:
                return pose
        names = ", ".join(p.name for p in self.poses)
        raise TaskFileError(f"no pose named {name!r}; the poses are: {names}", "poses")

    def phase_pose(self, index: int) -> Pose:
        """The target pose of phase index."""
        return self.pose(self.phases[index].pose)

    def baseline_pose(self, index: int) -> Pose:
        """Where the baseline aims phase index's virtual frame: its baseline_pose, or its pose."""
        phase = self.phases[index]
        return self.pose(phase.pose if phase.baseline_pose is None else phase.baseline_pose)

    def first_grasp(self) -> int | None:
        """The index of the phase whose gripper action is the first grasp (the peg stands on
        its stand until that phase ends), None if none grasps."""
        return next(
            (
                i
                for i, phase in enumerate(self.phases)
                if phase.gripper is not None and phase.gripper.action is GripperActionKind.GRASP
            ),
            None,
        )

    @property
    def duration(self) -> float:
        """All phases together [s]."""
        return math.fsum(phase.duration for phase in self.phases)

    def canonical_json(self) -> str:
        """The canonical content the hash is taken of (sorted keys, defaults filled in)."""
        content = {
            f.name: _plain(getattr(self, f.name))
            for f in dataclasses.fields(self)
            if f.name != "content_hash"
        }
        return json.dumps(
            {"format": _HASH_VERSION, "task": content},
            sort_keys=True,
            separators=(",", ":"),
            allow_nan=False,
        )


def _plain(value: object) -> object:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, StrEnum):
        return value.value
    if isinstance(value, float):
        return value + 0.0  # -0.0 -> 0.0: one number, one spelling
    return value


def _content_hash(task: Task) -> str:
    return hashlib.sha256(task.canonical_json().encode("utf-8")).hexdigest()
