"""The task file: the shipped peg-in-hole task, the canonical hash and every validation error."""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tankguard.control.errors import TaskFileError
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import (
    default_task,
    load_task,
    parse_task,
    phase_joint_positions,
    task_from_mapping,
)
from tankguard.control.task_parameters import BaselineParameters, ControllerParameters
from tankguard.control.task_schema import GripperAction, GripperActionKind, Phase, Pose, Task
from tankguard.protocol.body_regions import BodyRegion
from tankguard.protocol.environment import PegInHole

MINIMAL = """
[poses.a]
position = [0.45, 0.0, 0.4]
quat_wxyz = [0.0, 1.0, 0.0, 0.0]

[poses.b]
position = [0.45, 0.1, 0.4]
rpy = [3.141592653589793, 0.0, 0.0]

[[phases]]
name = "one"
pose = "a"
duration = 1.0

[[phases]]
name = "two"
pose = "b"
duration = 2.0
gripper = { action = "grasp", width = 0.02, speed = 0.05, force = 20.0 }

[[phases]]
name = "three"
pose = "a"
duration = 1.5
"""

TCP_DOWN = np.diag([1.0, -1.0, -1.0])


def world_spring_force(task: Task) -> float:
    """[N] the spring's force at 10 mm of compression."""
    return task.environment.spring_stiffness * 0.010


def _minimal() -> dict[str, Any]:
    return tomllib.loads(MINIMAL)


# -- the shipped task ------------------------------------------------------------------------


def test_the_default_task_is_the_thesis_peg_in_hole(task: Task) -> None:
    assert task.name == "peg_in_hole"
    assert [p.name for p in task.phases] == [
        "approach",
        "descend",
        "grasp",
        "lift",
        "transfer",
        "insert",
        "compress",
        "hold",
    ]
    assert 15.0 <= task.duration <= 30.0
    assert task.duration <= task.controller.t_final
    assert task.environment == PegInHole()
    defaults = ControllerParameters()
    assert task.controller.baseline == defaults.baseline
    # The planned 52 N push must not be a collision: the task raises the thresholds there.
    behavior = task.controller.collision_behavior
    assert behavior.upper_force[2] > world_spring_force(task)
    assert behavior.lower_force == defaults.collision_behavior.lower_force
    for pose in task.poses:
        np.testing.assert_allclose(pose.rotation(), TCP_DOWN, atol=1e-12)


def test_every_phase_of_the_default_task_names_the_regions_it_may_meet(task: Task) -> None:
    # an operator beside the table: hands and forearms anywhere, upper arm and chest where
    # the arm sweeps across (approach, transfer)
    for phase in task.phases:
        assert {BodyRegion.HAND, BodyRegion.LOWER_ARM} <= set(phase.regions), phase.name
    sweeping = {p.name for p in task.phases if BodyRegion.CHEST in p.regions}
    assert sweeping == {"approach", "transfer"}


def test_the_default_poses_follow_from_the_environment(task: Task) -> None:
    world = task.environment
    peg_top = world.peg_base[2] + world.peg_length
    grasp_depth = 0.015  # TCP below the peg's top
    peg_below_tcp = world.peg_length - grasp_depth
    at_peg = task.pose(task.phases[1].pose)
    np.testing.assert_allclose(at_peg.position, (*world.stand_xy, peg_top - grasp_depth))
    contact = task.pose(task.phases[5].pose)
    np.testing.assert_allclose(
        contact.position, (*world.block_xy, world.plate_rest[2] + peg_below_tcp)
    )
    # The compress pose is the spring 10 mm down; the baseline aims its virtual frame at a
    # pre-load pose, where its stiffness balances the spring 10 mm down (force balance
    # k_t (z - z_v) = k_s (z_contact - z)).
    compressed = task.phase_pose(6)
    assert contact.position[2] - compressed.position[2] == pytest.approx(0.010, abs=1e-12)
    k_t = task.controller.baseline.translational_stiffness
    k_s = world.spring_stiffness
    z_v = task.baseline_pose(6).position[2]
    z_eq = (k_t * z_v + k_s * contact.position[2]) / (k_t + k_s)
    assert contact.position[2] - z_eq == pytest.approx(0.010, abs=2e-4)
    np.testing.assert_allclose(compressed.position[:2], contact.position[:2])
    assert task.baseline_pose(7) == task.baseline_pose(6)
    above_hole = task.pose(task.phases[4].pose)
    assert above_hole.position[2] - peg_below_tcp > world.hole_top[2]  # peg clears the block


def test_the_default_gripper_actions(task: Task) -> None:
    assert task.phases[0].gripper == GripperAction(GripperActionKind.MOVE, width=0.08, speed=0.1)
    grasp = task.phases[1].gripper
    assert grasp is not None
    assert grasp.action is GripperActionKind.GRASP
    assert grasp.width == pytest.approx(2 * task.environment.peg_radius)
    assert (grasp.epsilon_inner, grasp.epsilon_outer) == (0.005, 0.005)
    # Two fingers' friction (mu = peg_friction) must carry the spring's 52.4 N without slip.
    assert grasp.force is not None
    assert 2 * grasp.force * task.environment.peg_friction > world_spring_force(task)
    assert [p.gripper for p in task.phases[2:]] == [None] * 6


def test_the_default_task_is_reachable_along_its_phases(model: RobotModel, task: Task) -> None:
    solutions = phase_joint_positions(task, model)
    for phase, q in zip(task.phases, solutions, strict=True):
        np.testing.assert_allclose(
            model.t_world_tcp(q), task.pose(phase.pose).transform(), atol=1e-5
        )


def test_an_unknown_shipped_task_names_the_shipped_ones() -> None:
    with pytest.raises(TaskFileError, match=r"peg_in_hole\.toml"):
        default_task("nope.toml", check_reachable=False)


# -- the hash --------------------------------------------------------------------------------


def test_the_hash_ignores_layout_comments_and_spelled_out_defaults(model: RobotModel) -> None:
    plain = parse_task(MINIMAL, model=model)
    assert len(plain.content_hash) == 64
    reformatted = "# a comment\n" + MINIMAL.replace("duration = 1.0", "duration   =  1  # s")
    spelled_out = (
        MINIMAL + "\n[controller]\nw1 = 1e6\n[controller.baseline]\nmax_torque_step = 0.5\n"
    )
    assert parse_task(reformatted, model=model).content_hash == plain.content_hash
    assert parse_task(spelled_out, model=model).content_hash == plain.content_hash
    assert default_task(model=model).content_hash == default_task(model=model).content_hash


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("duration = 1.0", "duration = 1.1"),
        ("0.45, 0.0, 0.4", "0.45, 0.0, 0.41"),
        ("force = 20.0", "force = 21.0"),
        ('name = "three"', 'name = "drei"'),
    ],
)
def test_the_hash_changes_with_any_value(model: RobotModel, old: str, new: str) -> None:
    plain = parse_task(MINIMAL, model=model)
    assert parse_task(MINIMAL.replace(old, new), model=model).content_hash != plain.content_hash


def test_the_hash_changes_with_a_controller_parameter(model: RobotModel) -> None:
    plain = parse_task(MINIMAL, model=model)
    changed = parse_task(MINIMAL + "\n[controller]\nk_tf = 120\n", model=model)
    assert changed.controller.k_tf == 120.0
    assert changed.content_hash != plain.content_hash
    assert dataclasses.replace(plain, name="other").content_hash != plain.content_hash


# -- records ---------------------------------------------------------------------------------


def test_rpy_and_quaternion_give_the_same_rotation() -> None:
    from_rpy = Pose.from_mapping("p", {"position": [0, 0, 0], "rpy": [0.3, -0.2, 1.1]})
    c, s = math.cos, math.sin
    Rx = np.array([[1, 0, 0], [0, c(0.3), -s(0.3)], [0, s(0.3), c(0.3)]])
    Ry = np.array([[c(-0.2), 0, s(-0.2)], [0, 1, 0], [-s(-0.2), 0, c(-0.2)]])
    Rz = np.array([[c(1.1), -s(1.1), 0], [s(1.1), c(1.1), 0], [0, 0, 1]])
    np.testing.assert_allclose(from_rpy.rotation(), Rz @ Ry @ Rx, atol=1e-12)
    from_quaternion = Pose("q", (0, 0, 0), tuple(-x for x in from_rpy.quat_wxyz))  # type: ignore[arg-type]
    assert from_quaternion.quat_wxyz == pytest.approx(from_rpy.quat_wxyz)  # w >= 0 stored
    np.testing.assert_allclose(from_quaternion.rotation(), from_rpy.rotation(), atol=1e-12)


def test_the_minimal_task_and_load_task_from_a_file(tmp_path: Path, model: RobotModel) -> None:
    path = tmp_path / "t.toml"
    path.write_text(MINIMAL, encoding="utf-8")
    task = load_task(path, model=model)
    assert task == parse_task(MINIMAL, model=model)
    assert task.name == "task"
    assert task.duration == pytest.approx(4.5)
    assert task.phases[1].gripper == GripperAction(
        GripperActionKind.GRASP, 0.02, 0.05, 20.0, 0.005, 0.005
    )
    assert task.phases[1].duration_ns == 2_000_000_000
    np.testing.assert_allclose(task.pose("b").rotation(), TCP_DOWN, atol=1e-12)


def test_a_missing_file_is_a_task_file_error(tmp_path: Path) -> None:
    with pytest.raises(TaskFileError, match="cannot read"):
        load_task(tmp_path / "missing.toml")


def test_records_validate_on_construction() -> None:
    with pytest.raises(TaskFileError, match=r"^duration: expected a number > 0"):
        Phase("p", "a", 0.0)
    with pytest.raises(TaskFileError, match=r"^max_torque_step"):
        BaselineParameters(max_torque_step=1.0)
    with pytest.raises(TaskFileError, match=r"^k_min: expected k_min < k_max"):
        ControllerParameters(k_min=1e6)
    with pytest.raises(TaskFileError, match=r"^force: a move action takes no force"):
        GripperAction(GripperActionKind.MOVE, width=0.01, speed=0.1, force=1.0)


# -- errors name the key path ----------------------------------------------------------------


def _set(path: tuple[Any, ...], value: Any) -> Callable[[dict[str, Any]], None]:
    def mutate(data: dict[str, Any]) -> None:
        node: Any = data
        for key in path[:-1]:
            node = node.setdefault(key, {}) if isinstance(key, str) else node[key]
        node[path[-1]] = value

    return mutate


def _delete(path: tuple[Any, ...]) -> Callable[[dict[str, Any]], None]:
    def mutate(data: dict[str, Any]) -> None:
        node: Any = data
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return mutate


CASES: list[tuple[str, Callable[[dict[str, Any]], None], str, str]] = [
    ("missing pose", _set(("phases", 1, "pose"), "nowhere"), "phases[1].pose", "nowhere.*a, b"),
    (
        "unreachable pose",
        _set(("poses", "b", "position"), [2.5, 0.0, 0.4]),
        "poses.b",
        "unreachable",
    ),
    ("no duration", _delete(("phases", 2, "duration")), "phases[2].duration", "missing.*> 0"),
    ("zero duration", _set(("phases", 0, "duration"), 0), "phases[0].duration", "> 0"),
    ("duration as text", _set(("phases", 0, "duration"), "1 s"), "phases[0].duration", "number"),
    ("no pose name", _delete(("phases", 0, "pose")), "phases[0].pose", "missing"),
    ("top-level key", _set(("speed",), 1), "speed", "valid keys: name, description, poses"),
    ("pose key", _set(("poses", "a", "colour"), "red"), "poses.a.colour", "valid keys: position"),
    ("phase key", _set(("phases", 2, "durration"), 1), "phases[2].durration", "valid keys"),
    (
        "gripper key",
        _set(("phases", 1, "gripper", "epsilon"), 0.1),
        "phases[1].gripper.epsilon",
        "valid keys: action, width, speed, force, epsilon_inner, epsilon_outer",
    ),
    ("controller key", _set(("controller", "k_TF"), 1), "controller.k_TF", "valid keys"),
    (
        "baseline key",
        _set(("controller", "baseline", "stiffness"), 1),
        "controller.baseline.stiffness",
        "translational_stiffness",
    ),
    (
        "environment size",
        _set(("environment", "stand_xy"), [0.45, -0.15, 0.0]),
        "environment.stand_xy",
        "2 numbers",
    ),
    ("environment key", _set(("environment", "hole"), 1), "environment", "unknown key"),
    (
        "environment value",
        _set(("environment", "peg_radius"), -0.01),
        "environment.peg_radius",
        "> 0",
    ),
    (
        "position size",
        _set(("poses", "a", "position"), [0.4, 0.0]),
        "poses.a.position",
        "3 numbers",
    ),
    ("position type", _set(("poses", "a", "position", 2), True), "poses.a.position[2]", "number"),
    ("two orientations", _set(("poses", "a", "rpy"), [0, 0, 0]), "poses.a", "exactly one.*both"),
    ("no orientation", _delete(("poses", "a", "quat_wxyz")), "poses.a", "exactly one.*neither"),
    ("not unit", _set(("poses", "a", "quat_wxyz"), [0, 2, 0, 0]), "poses.a.quat_wxyz", "unit"),
    (
        "action",
        _set(("phases", 1, "gripper", "action"), "throw"),
        "phases[1].gripper.action",
        "grasp, move, homing",
    ),
    (
        "grasp force",
        _delete(("phases", 1, "gripper", "force")),
        "phases[1].gripper.force",
        "missing",
    ),
    (
        "width",
        _set(("phases", 1, "gripper", "width"), 0.1),
        "phases[1].gripper.width",
        r"\[0, 0.08\]",
    ),
    (
        "speed type",
        _set(("phases", 1, "gripper", "speed"), True),
        "phases[1].gripper.speed",
        "number",
    ),
    ("gripper type", _set(("phases", 1, "gripper"), "grasp"), "phases[1].gripper", "table"),
    ("n_coefs", _set(("controller", "n_coefs"), 3.5), "controller.n_coefs", "integer"),
    (
        "stiffness",
        _set(("controller", "baseline", "translational_stiffness"), 0),
        "controller.baseline.translational_stiffness",
        "> 0",
    ),
    (
        "same phase name",
        _set(("phases", 2, "name"), "one"),
        "phases[2].name",
        "unique.*phases\\[0\\]",
    ),
    ("no phases", _set(("phases",), []), "phases", "at least one"),
    ("phases table", _set(("phases",), {"a": 1}), "phases", "array"),
    ("no poses", _delete(("poses",)), "poses", "missing"),
    (
        "baseline pose",
        _set(("phases", 1, "baseline_pose"), "nowhere"),
        "phases[1].baseline_pose",
        "nowhere.*a, b",
    ),
    (
        "planning key",
        _set(("controller", "planning", "dT"), 0.01),
        "controller.planning.dT",
        "valid keys: dt",
    ),
    (
        "planning step",
        _set(("controller", "planning", "dt"), 0.1),
        "controller.planning.dt",
        r"\(0, 0.05\]",
    ),
    (
        "jerk derivative",
        _set(("controller", "planning", "jerk_derivative"), 4),
        "controller.planning.jerk_derivative",
        "2 \\(acceleration\\) or 3 \\(jerk\\)",
    ),
    (
        "metabolic cost",
        _set(("controller", "planning", "metabolic_cost"), "total"),
        "controller.planning.metabolic_cost",
        "per_joint.*summed",
    ),
    (
        "rotational bounds",
        _set(("controller", "planning", "rotational_k_min"), 500.0),
        "controller.planning.rotational_k_min",
        "rotational_k_max",
    ),
    ("name type", _set(("name",), 3), "name", "string"),
    (
        "unknown region",
        _set(("phases", 0, "regions"), ["hand", "elbow"]),
        "phases[0].regions[1]",
        "one of skull, face, neck",
    ),
    ("regions as text", _set(("phases", 0, "regions"), "hand"), "phases[0].regions", "a list"),
    (
        "region twice",
        _set(("phases", 1, "regions"), ["chest", "chest"]),
        "phases[1].regions",
        "named twice",
    ),
]


@pytest.mark.parametrize(("case", "mutate", "key_path", "reason"), CASES, ids=[c[0] for c in CASES])
def test_errors_name_the_key_path_and_what_was_expected(
    model: RobotModel,
    case: str,
    mutate: Callable[[dict[str, Any]], None],
    key_path: str,
    reason: str,
) -> None:
    data = copy.deepcopy(_minimal())
    mutate(data)
    with pytest.raises(TaskFileError, match=reason) as error:
        task_from_mapping(data, model=model)
    assert error.value.key_path == key_path, case
    assert str(error.value).startswith(f"{key_path}: "), str(error.value)


def test_parse_task_names_the_source(model: RobotModel) -> None:
    with pytest.raises(TaskFileError, match=r"^phases\[0\]\.duration: .*\(in my\.toml\)$"):
        parse_task(
            MINIMAL.replace("duration = 1.0", "duration = -1.0"), source="my.toml", model=model
        )


def test_a_toml_syntax_error_names_the_line() -> None:
    broken = MINIMAL.replace('pose = "b"', 'pose = "b')
    line = broken.splitlines().index('pose = "b') + 1
    with pytest.raises(TaskFileError, match=rf"my\.toml: invalid TOML: .*line {line}\b"):
        parse_task(broken, source="my.toml")


def test_reachability_can_be_skipped() -> None:
    data = _minimal()
    data["poses"]["b"]["position"] = [2.5, 0.0, 0.4]
    assert task_from_mapping(data, check_reachable=False).pose("b").position == (2.5, 0.0, 0.4)


def test_an_unreferenced_unreachable_pose_is_found_too(model: RobotModel) -> None:
    data = _minimal()
    data["poses"]["far"] = {"position": [0.0, 0.0, 2.0], "quat_wxyz": [1.0, 0.0, 0.0, 0.0]}
    with pytest.raises(TaskFileError, match="unreachable") as error:
        task_from_mapping(data, model=model)
    assert error.value.key_path == "poses.far"


def test_crossed_collision_thresholds_are_named() -> None:
    data = _minimal()
    data["controller"] = {"collision_behavior": {"lower_force": [50.0] * 6}}
    with pytest.raises(TaskFileError, match=r"controller\.collision_behavior\.lower_force"):
        task_from_mapping(data, check_reachable=False)


def test_a_gripper_action_beyond_the_hands_limits_is_named() -> None:
    data = _minimal()
    data["phases"][1]["gripper"]["force"] = 500.0
    with pytest.raises(TaskFileError, match=r"phases\[1\]\.gripper\.force.*\[0, 70"):
        task_from_mapping(data, check_reachable=False)
