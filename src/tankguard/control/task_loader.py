"""Reading a task file: poses, phases with gripper actions, the world, the controller's parameters.

A task is TOML (the shipped default: ``tasks/peg_in_hole.toml`` beside this module)::

    name = "peg_in_hole"                       # optional
    description = "..."                        # optional

    [poses.above_peg]                          # the TCP in the robot's base frame
    position = [0.45, -0.15, 0.44]             # [m]
    quat_wxyz = [0.0, 1.0, 0.0, 0.0]           # or rpy = [roll, pitch, yaw] [rad]: exactly one

    [[phases]]                                 # in order; the first starts where the robot is
    name = "approach"
    pose = "above_peg"                         # a name from [poses]
    duration = 5.0                             # [s] > 0: reach the pose in this time
    gripper = { action = "move", width = 0.08, speed = 0.1 }   # optional, at the phase's END
    regions = ["hand", "lower_arm"]            # optional: who may be met (pre-impact limits)

    [environment]                              # protocol.environment.PegInHole's keys
    [controller]                               # Tables I and II, see ControllerParameters
    [controller.baseline]                      # the fixed-stiffness baseline, BaselineParameters
    [controller.planning]                      # the task-based optimisation, PlanningParameters

A phase may name a ``baseline_pose``: where the fixed-stiffness baseline aims its virtual frame
instead of ``pose`` (a pre-load: to push with a given force, a fixed spring must aim past the
target); the optimised plan always aims at ``pose``, the target itself, and chooses its
stiffness to get there.

A phase's ``regions`` (protocol.body_regions' names) are the body parts a person may put in the
arm's way during it: the plan keeps each point of interest's speed within those regions'
ISO/TS 15066 transient limits there (control.pre_impact), or is refused naming the one it
cannot.

Gripper actions: ``grasp`` (width, speed, force required; epsilon_inner, epsilon_outer default
0.005 m), ``move`` (width, speed), ``homing`` (no keys). rpy is roll about x, then pitch about
y, then yaw about z, all in the fixed frame: R = Rz(yaw) Ry(pitch) Rx(roll) (URDF's convention).
Orientations are stored as unit quaternions with w >= 0.

Every error is a TaskFileError naming the key path (``phases[2].duration``; phases count from
0) and what was expected; the records are control.task_schema's and control.task_parameters'.
"""

from __future__ import annotations

import importlib.resources
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Final

import numpy as np

from tankguard.control.errors import TaskFileError, UnreachablePoseError
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_checks import checked, require, within
from tankguard.control.task_parameters import ControllerParameters
from tankguard.control.task_schema import Phase, Pose, Task
from tankguard.protocol.environment import PegInHole
from tankguard.protocol.errors import ConfigError
from tankguard.protocol.robot import Q_START, Vector
from tankguard.protocol.validation import construct, reject_unknown, table

__all__ = [
    "DEFAULT_TASK_FILE",
    "default_task",
    "load_task",
    "parse_task",
    "phase_joint_positions",
    "task_from_mapping",
]

DEFAULT_TASK_FILE: Final = "peg_in_hole.toml"
_TASKS_DIR: Final = "tasks"
_TOP_LEVEL_KEYS: Final = ("name", "description", "poses", "phases", "environment", "controller")


@checked
def task_from_mapping(
    data: Mapping[str, object], *, model: RobotModel | None = None, check_reachable: bool = True
) -> Task:
    """A Task from a parsed TOML document; checks every pose's reachability unless told not to.

    model: the robot model for the reachability check (built if None).
    """
    reject_unknown(data, _TOP_LEVEL_KEYS, "a task file")
    poses_table = table("poses", require(data, "poses", "a task file"))
    poses: list[Pose] = []
    for name, pose_table in poses_table.items():
        with within(f"poses.{name}"):
            poses.append(Pose.from_mapping(name, table("", pose_table)))
    phase_list = require(data, "phases", "a task file")
    if not isinstance(phase_list, list):
        raise TaskFileError(f"expected an array of [[phases]] tables, got {phase_list!r}", "phases")
    phases: list[Phase] = []
    for i, phase_table in enumerate(phase_list):
        with within(f"phases[{i}]"):
            phases.append(Phase.from_mapping(table("", phase_table)))
    environment = _environment(table("environment", data.get("environment", {})))
    with within("controller"):
        controller = ControllerParameters.from_mapping(table("", data.get("controller", {})))
    values = {
        "name": data.get("name", "task"),
        "poses": tuple(poses),
        "phases": tuple(phases),
        "environment": environment,
        "controller": controller,
        "description": data.get("description", ""),
    }
    task = construct(Task, values)
    if check_reachable:
        model = model if model is not None else RobotModel()
        phase_joint_positions(task, model)
        referenced = {phase.pose for phase in task.phases}
        for pose in task.poses:
            if pose.name not in referenced:
                _solve(model, pose, np.array(Q_START), "from the start pose")
    return task


def _environment(mapping: Mapping[str, object]) -> PegInHole:
    # PegInHole checks values, not the lengths of its vectors: a 3-vector stand_xy would pass.
    defaults = PegInHole()
    for key, value in mapping.items():
        default = getattr(defaults, key, None)
        if isinstance(default, tuple) and (
            not isinstance(value, list) or len(value) != len(default)
        ):
            raise TaskFileError(
                f"expected a list of {len(default)} numbers, got {value!r}", f"environment.{key}"
            )
    try:
        return PegInHole.from_mapping(mapping)
    except ConfigError as exc:
        raise _environment_error(exc) from None


def _environment_error(exc: ConfigError) -> TaskFileError:
    """PegInHole's messages start with the key they are about; keep that key as the path."""
    message = str(exc)
    head, _, rest = message.partition(" ")
    if head.startswith("environment.") and rest:
        return TaskFileError(rest, head)
    if head == "environment:" and rest:
        return TaskFileError(rest, "environment")
    return TaskFileError(message.removeprefix("[environment] "), "environment")


def _solve(model: RobotModel, pose: Pose, seed: Vector, where: str) -> Vector:
    try:
        return model.solve_ik(pose.transform(), seed)
    except UnreachablePoseError as exc:
        raise TaskFileError(f"unreachable ({where}): {exc}", f"poses.{pose.name}") from None


def phase_joint_positions(
    task: Task, model: RobotModel, q_start: Vector = Q_START, *, baseline: bool = False
) -> tuple[Vector, ...]:
    """Joint positions [rad] reaching each phase's pose (with baseline, the pose the baseline
    aims at), each IK seeded with the previous one.

    Chaining the seeds keeps consecutive solutions on one branch of the redundant arm, as the
    motion will be. Raises TaskFileError (key ``poses.NAME``) for an unreachable pose.
    """
    solutions: list[Vector] = []
    seed = np.array(q_start, dtype=np.float64)
    for i, phase in enumerate(task.phases):
        pose = task.baseline_pose(i) if baseline else task.phase_pose(i)
        seed = _solve(model, pose, seed, f"phases[{i}] {phase.name!r}")
        solutions.append(seed)
    return tuple(solutions)


def parse_task(
    text: str,
    *,
    source: str = "<task>",
    model: RobotModel | None = None,
    check_reachable: bool = True,
) -> Task:
    """A Task from TOML text; source names it in error messages."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TaskFileError(f"{source}: invalid TOML: {exc}") from None
    try:
        return task_from_mapping(data, model=model, check_reachable=check_reachable)
    except TaskFileError as exc:
        raise TaskFileError(f"{exc.reason} (in {source})", exc.key_path) from None


def load_task(
    path: str | Path, *, model: RobotModel | None = None, check_reachable: bool = True
) -> Task:
    """A Task from a TOML file."""
    file = Path(path)
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as exc:
        raise TaskFileError(f"cannot read the task file {file}: {exc.strerror}") from None
    return parse_task(text, source=str(file), model=model, check_reachable=check_reachable)


def default_task(
    name: str = DEFAULT_TASK_FILE, *, model: RobotModel | None = None, check_reachable: bool = True
) -> Task:
    """A task shipped in tankguard/control/tasks/ (default: the thesis's peg-in-hole, Fig. 7)."""
    resource = importlib.resources.files("tankguard.control").joinpath(_TASKS_DIR, name)
    if not resource.is_file():
        shipped = sorted(
            entry.name
            for entry in importlib.resources.files("tankguard.control")
            .joinpath(_TASKS_DIR)
            .iterdir()
            if entry.name.endswith(".toml")
        )
        raise TaskFileError(f"no shipped task {name!r}; shipped: {', '.join(shipped)}")
    return parse_task(
        resource.read_text(encoding="utf-8"),
        source=f"tankguard.control/{_TASKS_DIR}/{name}",
        model=model,
        check_reachable=check_reachable,
    )
