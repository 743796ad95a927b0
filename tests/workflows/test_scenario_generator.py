"""Scenarios drawn from a seed: reproducible, within what the table allows, read by the
scenario files' rules, and a battery file's [[generate]] and counted [nominal]."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from tankguard.control.task_loader import default_task
from tankguard.control.task_schema import Task
from tankguard.protocol.body_regions import BodyRegion
from tankguard.protocol.validation import ValidationError
from tankguard.sim_robot.config import DEFAULT_PROFILE, IDEAL_PROFILE, PANDA_PROFILE
from tankguard.workflows.battery import load_battery
from tankguard.workflows.errors import ScenarioFileError
from tankguard.workflows.scenario import scenario_from_mapping
from tankguard.workflows.scenario_generator import ScenarioGenerator, moving_phases


@pytest.fixture(scope="module")
def task() -> Task:
    return default_task(check_reachable=False)


def test_the_phases_to_draw_from_are_those_the_tcp_moves_in(task: Task) -> None:
    # grasp and hold keep the pose before them; compress moves the TCP 1 cm only.
    assert moving_phases(task) == ("approach", "descend", "lift", "transfer", "insert")


def test_the_same_seed_draws_the_same_scenarios_and_another_seed_others(task: Task) -> None:
    draw = ScenarioGenerator.from_mapping({"count": 50, "seed": 3}, task).scenarios()
    again = ScenarioGenerator.from_mapping({"count": 50, "seed": 3}, task).scenarios()
    other = ScenarioGenerator.from_mapping({"count": 50, "seed": 4}, task).scenarios()
    assert draw == again
    assert [d["human"] for d in draw] != [d["human"] for d in other]
    assert len({d["name"] for d in draw}) == 50


def test_every_draw_is_within_the_table_and_a_valid_scenario(task: Task) -> None:
    table: dict[str, object] = {
        "count": 200,
        "seed": 11,
        "regions": ["hand", "chest", "lower_leg"],
        "phases": ["transfer", "insert"],
        "constrained": 0.5,
        "speed": [0.1, 0.2],
        "at": [0.3, 0.6],
        "mismatch": ["default", {"friction_scale": 0.85}],
    }
    draws = ScenarioGenerator.from_mapping(table, task).scenarios()
    assert len(draws) == 200
    scenarios = [scenario_from_mapping(d, "draw") for d in draws]
    humans = [s.human for s in scenarios if s.human is not None]
    assert len(humans) == 200
    assert {h["region"] for h in humans} == {"hand", "chest", "lower_leg"}
    assert {h["phase"] for h in humans} == {"transfer", "insert"}
    clamped = [h for h in humans if h["constrained"]]
    assert 60 < len(clamped) < 140  # about half of 200
    assert all(h["speed"] == 0.0 for h in clamped)
    free_speeds = [h["speed"] for h in humans if not h["constrained"]]
    assert all(isinstance(v, float) and 0.1 <= v <= 0.2 for v in free_speeds)
    assert all(isinstance(h["at"], float) and 0.3 <= h["at"] <= 0.6 for h in humans)
    assert {s.mismatch.friction_scale for s in scenarios} == {1.0, 0.85}
    assert any("direction" in h for h in humans)
    assert any("direction" not in h for h in humans)


@pytest.mark.parametrize(
    ("table", "key"),
    [
        ({"seed": 1}, "count"),
        ({"count": 0}, "count"),
        ({"count": 5, "regions": ["elbow"]}, "regions"),
        ({"count": 5, "phases": ["dance"]}, "phases"),
        ({"count": 5, "speed": [0.3, 0.1]}, "speed"),
        ({"count": 5, "constrained": 1.5}, "constrained"),
        ({"count": 5, "colour": "red"}, "colour"),
    ],
)
def test_a_wrong_generate_table_is_refused_naming_the_key(
    task: Task, table: dict[str, object], key: str
) -> None:
    with pytest.raises(ValidationError, match=key):
        ScenarioGenerator.from_mapping(table, task)


_BATTERY = """
name = "drawn"
[nominal]
count = 6
first_seed = 300
training = 3
[[scenarios]]
name = "written_chest"
human = { region = "chest", constrained = true, phase = "transfer", at = 0.5 }
[[generate]]
count = 40
seed = 5
"""


def test_a_battery_of_a_counted_nominal_and_a_generate_table(task: Task, tmp_path: Path) -> None:
    path = tmp_path / "drawn.toml"
    path.write_text(_BATTERY, encoding="utf-8")
    battery = load_battery(path, task)
    assert [s.seed for s in battery.nominal] == list(range(300, 306))
    assert len(battery.collisions) == 41
    assert battery.collisions[0].name == "written_chest"
    regions = {s.human["region"] for s in battery.collisions if s.human is not None}
    assert regions <= {r.value for r in BodyRegion}
    more = load_battery(path, task, ({"count": 10, "seed": 6},))
    assert len(more.collisions) == 51
    assert more.collisions[:41] == battery.collisions


def test_a_battery_whose_draws_repeat_a_name_is_refused(task: Task, tmp_path: Path) -> None:
    path = tmp_path / "twice.toml"
    path.write_text(_BATTERY + "[[generate]]\ncount = 40\nseed = 5\n", encoding="utf-8")
    with pytest.raises(ScenarioFileError, match="twice"):
        load_battery(path, task)


def test_a_wrong_generate_table_in_a_battery_names_its_place(task: Task, tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(_BATTERY.replace("count = 40", "count = -1"), encoding="utf-8")
    with pytest.raises(ScenarioFileError, match=r"generate\[0\]\.count"):
        load_battery(path, task)


def test_a_batterys_profile_is_its_runs_base_and_the_command_line_wins(
    task: Task, tmp_path: Path
) -> None:
    path = tmp_path / "b.toml"
    path.write_text(
        'profile = "default"\n[nominal]\ncount = 2\n'
        "mismatch = [{}, { friction_scale = 0.9 }]\n"
        "[[generate]]\ncount = 2\nseed = 1\n"
        '[[scenarios]]\nname = "named"\nmismatch = "ideal"\n'
        'human = { region = "hand", phase = "approach", at = 0.5 }\n',
        encoding="utf-8",
    )
    battery = load_battery(path, task)
    assert [s.mismatch for s in battery.nominal] == [
        DEFAULT_PROFILE,
        dataclasses.replace(DEFAULT_PROFILE, friction_scale=0.9),
    ]
    named, *drawn = battery.collisions
    assert named.mismatch == IDEAL_PROFILE  # a run's own profile stays its own
    assert [s.mismatch for s in drawn] == [DEFAULT_PROFILE] * 2
    panda = load_battery(path, task, profile="panda")
    assert panda.nominal[1].mismatch == dataclasses.replace(PANDA_PROFILE, friction_scale=0.9)
    assert [s.mismatch for s in panda.collisions] == [IDEAL_PROFILE, PANDA_PROFILE, PANDA_PROFILE]
    path.write_text('profile = "perfect"\n[nominal]\ncount = 2\n', encoding="utf-8")
    with pytest.raises(ScenarioFileError, match=r"profile.*panda, default, ideal"):
        load_battery(path, task)
