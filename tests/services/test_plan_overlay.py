"""The live view's plan overlay against the law it shows: the same q*, the same task-based and
task-free torques at the same task time, the reaction while the tanks react, and the plan's
frames where the plan and the task put them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tankguard.control.reaction import GuardMode
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_based import TaskBasedController
from tankguard.control.task_loader import default_task
from tankguard.control.timeline import PhaseTimeline
from tankguard.protocol.messages import RobotState, TankState
from tankguard.protocol.robot import NUM_JOINTS, Q_START
from tankguard.services.live_view import LinkTransforms
from tankguard.services.plan_overlay import PlanOverlay
from tankguard.sim_robot.config import SimConfig
from tankguard.sim_robot.robot import SimRobot
from tests.support.plans import synthetic_plan

_ROBOT_T0_NS = 7_000_000_000  # the robot's clock when the task starts: not zero


def _tanks(state: RobotState, task_time_ns: int, mode: GuardMode) -> TankState:
    zeros = np.zeros(NUM_JOINTS)
    return TankState(
        seq=state.seq,
        time=state.time,
        task_time=task_time_ns,
        mode=int(mode),
        coupled=mode is GuardMode.COUPLED,
        energy=zeros,
        lower=zeros,
        upper=zeros,
        injected_power=zeros,
        drawn_power=zeros,
        kinetic_energy=0.0,
    )


def _state(time_ns: int, rng: np.random.Generator) -> RobotState:
    state = SimRobot(SimConfig()).state
    return dataclasses.replace(
        state,
        seq=time_ns // 1_000_000,
        time=time_ns,
        q=np.array(Q_START) + rng.normal(0.0, 0.01, NUM_JOINTS),
        dq=rng.normal(0.0, 0.05, NUM_JOINTS),
        tau_j_d=rng.normal(0.0, 2.0, NUM_JOINTS),
    )


@pytest.fixture
def overlay_and_law() -> tuple[PlanOverlay, TaskBasedController]:
    task = default_task()
    plan = synthetic_plan(
        task.duration, task_hash=task.content_hash, centre=np.array(Q_START), swing=0.05
    )
    return PlanOverlay(plan, task, LinkTransforms().tcp), TaskBasedController(plan, task)


def test_the_overlay_splits_the_command_as_the_law_computes_it(
    overlay_and_law: tuple[PlanOverlay, TaskBasedController],
) -> None:
    overlay, law = overlay_and_law
    rng = np.random.default_rng(3)
    first = _state(_ROBOT_T0_NS, rng)
    assert overlay.sample(first) is None  # no task clock before a TankState
    law.torques(first)  # the law's clock starts here
    overlay.tanks(_tanks(first, 0, GuardMode.MONITORING))
    for task_ms in (0, 1, 2_345, 17_777, 29_999):
        state = _state(_ROBOT_T0_NS + task_ms * 1_000_000, rng)
        task_based, task_free, sample = law.torques(state)
        shown = overlay.sample(state)
        assert shown is not None
        json, _ = shown
        assert json["task_time"] == pytest.approx(task_ms * 1e-3)
        np.testing.assert_allclose(json["q_star"], sample.q, rtol=0, atol=1e-12)
        np.testing.assert_allclose(json["tau_task_based"], task_based, rtol=0, atol=1e-12)
        np.testing.assert_allclose(json["tau_task_free"], task_free, rtol=0, atol=1e-12)
        np.testing.assert_allclose(json["q_error"], sample.q - state.q, rtol=0, atol=1e-12)
        assert json["tau_reaction"] == [0.0] * NUM_JOINTS


def test_while_the_tanks_react_the_command_is_the_reaction(
    overlay_and_law: tuple[PlanOverlay, TaskBasedController],
) -> None:
    overlay, _ = overlay_and_law
    rng = np.random.default_rng(4)
    state = _state(_ROBOT_T0_NS + 4_000_000_000, rng)
    for mode in (GuardMode.DRAINING, GuardMode.COMPLIANT):
        overlay.tanks(_tanks(state, 4_000_000_000, mode))
        shown = overlay.sample(state)
        assert shown is not None
        json, _ = shown
        assert json["tanks_mode"] == int(mode)
        assert json["tau_task_based"] == [0.0] * NUM_JOINTS
        assert json["tau_task_free"] == [0.0] * NUM_JOINTS
        np.testing.assert_array_equal(json["tau_reaction"], state.tau_j_d)


def test_the_plans_frames_are_where_the_plan_and_the_task_put_them(
    overlay_and_law: tuple[PlanOverlay, TaskBasedController],
) -> None:
    overlay, law = overlay_and_law
    task = law.task
    model = RobotModel().with_payload(0.0, (0.0, 0.0, 0.0))
    rng = np.random.default_rng(5)
    start = _state(_ROBOT_T0_NS, rng)
    overlay.tanks(_tanks(start, 0, GuardMode.MONITORING))
    shown = overlay.sample(start)
    assert shown is not None
    _, frames = shown
    # At the start the virtual frame is the plan's TCP: the controller's own model agrees.
    start_tcp = model.t_world_tcp(law.plan.q[0])
    np.testing.assert_allclose(frames.tcp_plan, start_tcp, atol=1e-9)
    np.testing.assert_allclose(frames.virtual, start_tcp, atol=1e-9)
    # At each phase's end the virtual frame is at that phase's target pose.
    for index, end in enumerate(PhaseTimeline(task).ends_ns):
        shown = overlay.sample(_state(_ROBOT_T0_NS + end, rng))
        assert shown is not None
        np.testing.assert_allclose(shown[1].virtual, task.phase_pose(index).transform(), atol=1e-9)
