"""Detectors live and offline agree on a real collision run; scenario and recording errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tankguard.analysis.battery.detector_study import IncompleteRunError, first_alarm, read_signals
from tankguard.analysis.guard_verdict import guard_verdict
from tankguard.control.detection import (
    FRANKA_ROS_THRESHOLDS,
    Detector,
    ExternalTorqueSignal,
    ObserverSignal,
    TankSignal,
)
from tankguard.control.guarded import GuardedController
from tankguard.control.plan import load_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.recording import McapWriter, WriterOptions
from tankguard.workflows.batch import run_in_process
from tankguard.workflows.errors import ScenarioFileError
from tankguard.workflows.scenario import HAND_CLEARANCE, load_scenario, scenario_from_mapping
from tests.support.plans import OptimisedPlan
from tests.support.runs import CHEST, CHEST_PART, chest_collision


@pytest.mark.slow
def test_live_and_offline_detection_of_a_human_collision_agree(
    tmp_path: Path, optimised_plan: OptimisedPlan
) -> None:
    chest = chest_collision(optimised_plan.path, tmp_path)
    model, task, plan, budget, config = (
        chest.model,
        chest.task,
        chest.plan,
        chest.budget,
        chest.config,
    )
    assert config.human is not None
    thresholds = {
        "tank": np.zeros(7),
        "builtin": FRANKA_ROS_THRESHOLDS * 0.25,
        "observer": np.full(7, 3.0),
    }
    live = run_in_process(
        GuardedController(plan, task, budget, model, react=False),
        config,
        tmp_path / "c.mcap",
        ticks=5000,
        detectors=[
            Detector("tank", TankSignal(), thresholds["tank"]),
            Detector("builtin", ExternalTorqueSignal(), thresholds["builtin"]),
            Detector("observer", ObserverSignal(model), thresholds["observer"]),
        ],
    )
    run = read_signals(tmp_path / "c.mcap", model)
    assert run.onset_ns is not None
    assert run.body.contact_force.max() > 10.0
    assert run.body.compression.max() > 0.0  # the chest's spring pressed
    for name, detection in live.items():
        offline = first_alarm(run, name, thresholds[name])
        assert (None if detection is None else detection.time) == offline, name
    observer = live["observer"]
    assert observer is not None
    assert observer.time >= run.onset_ns
    # The tanks' deviation at one half-width of their bounds is the tank detector itself.
    deviation = first_alarm(run, "tank_deviation", np.ones(7))
    assert deviation == first_alarm(run, "tank", thresholds["tank"])
    # Reacting, the controller's own detection is the tank detector's alarm, live and offline.
    guarded = run_in_process(
        GuardedController(plan, task, budget, model),
        config,
        tmp_path / "g.mcap",
        ticks=5000,
        detectors=[Detector("tank", TankSignal(), thresholds["tank"])],
    )
    report = guard_verdict(tmp_path / "g.mcap")
    assert report.first_detection_s is not None
    assert guarded["tank"] is not None
    assert guarded["tank"].time == first_alarm(
        read_signals(tmp_path / "g.mcap", model), "tank", thresholds["tank"]
    )


@pytest.mark.slow  # the optimised plan (a minute)
def test_a_part_is_placed_where_the_arm_is_clear_of_it_or_refused(
    optimised_plan: OptimisedPlan,
) -> None:
    model = RobotModel()
    task = default_task(model=model)
    plan = load_plan(optimised_plan.path, task_hash=task.content_hash)
    # Halfway through the approach, the arm has never been clear of a part standing on the
    # path there: it stands farther back along its axis, and the arm is clear of it then.
    early = scenario_from_mapping({**CHEST, "human": {**CHEST_PART, "at": 0.5}}, "early")
    part = early.sim_config(task, plan, model).human
    assert part is not None
    tcp = model.t_world_tcp(plan.q[round(part.arrive_s / plan.dt_s)])[:3, 3]
    offset = np.array(part.position) - tcp
    assert np.dot(offset, part.direction) < -0.01  # back along its axis, away from the arm
    np.testing.assert_allclose(np.cross(offset, part.direction), 0.0, atol=1e-9)
    q = plan.q[round(part.appear_s / plan.dt_s)]
    assert np.linalg.norm(model.t_world_tcp(q)[:3, 3] - part.position) >= HAND_CLEARANCE
    # An explicit place inside the arm all along is not moved: it is refused.
    inside = {**CHEST_PART, "position": [0.0, 0.0, 0.5], "direction": [1.0, 0.0, 0.0]}
    del inside["phase"], inside["at"]
    inside["arrive_s"] = 2.0
    with pytest.raises(ScenarioFileError, match="inside the arm") as info:
        scenario_from_mapping({"human": inside}, "inside").sim_config(task, plan, model)
    assert info.value.key_path == "human.position"
    # Given a speed, the part enters from afar and is clear when it appears.
    moving = {"region": "hand", "constrained": False, "speed": 0.25, "phase": "approach", "at": 0.5}
    config = scenario_from_mapping({"human": moving}, "moving").sim_config(task, plan, model)
    assert config.human is not None
    assert config.human.appear_s < config.human.arrive_s
    # On the path with a direction of its own: it comes along it, not head-on.
    side = {**moving, "phase": "insert", "at": 0.3, "direction": [-2.0, 0.0, 0.0]}
    config = scenario_from_mapping({"human": side}, "side").sim_config(task, plan, model)
    assert config.human is not None
    assert config.human.direction == (-1.0, 0.0, 0.0)


def test_bad_scenario_files_are_refused_with_their_key_path(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        '[human]\nregion = "chest"\nconstrained = true\nspeed = 0.3\nphase = "approach"\nat = 0.5\n'
    )
    with pytest.raises(ScenarioFileError, match="stands still") as info:
        load_scenario(bad)
    assert info.value.key_path == "human.speed"
    with pytest.raises(ScenarioFileError, match="unknown region 'elbow'"):
        scenario_from_mapping({"human": {"region": "elbow", "phase": "a", "at": 0.1}}, "x")
    with pytest.raises(ScenarioFileError, match="expected a fraction"):
        scenario_from_mapping({"human": {"region": "hand", "phase": "a", "at": 2}}, "x")
    with pytest.raises(ScenarioFileError) as info:
        scenario_from_mapping({"seed": -1}, "x")
    assert info.value.key_path == "seed"


def test_a_foreign_or_truncated_recording_is_named(tmp_path: Path) -> None:
    foreign = tmp_path / "foreign.mcap"
    with McapWriter(foreign, WriterOptions(overwrite=True)):
        pass
    with pytest.raises(IncompleteRunError, match="no tankguard_msgs/msg/RobotState"):
        read_signals(foreign, RobotModel())
    truncated = tmp_path / "truncated.mcap"
    truncated.write_bytes(b"\x89MCAP0\r\n" + b"\x00" * 10)
    with pytest.raises(Exception, match=r"(?i)mcap|damaged|truncated"):
        read_signals(truncated, RobotModel())
