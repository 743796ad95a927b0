"""The guarded law on a synthetic plan: level tanks in a repeat of the calibration, detection and
reaction when the states leave it, the monitor-only mode, and the refusals."""

from __future__ import annotations

import numpy as np
import pytest

from tankguard.control.energy_budget import (
    BudgetMismatchError,
    CalibrationRun,
    EnergyBudget,
    build_budget,
)
from tankguard.control.errors import ControlError
from tankguard.control.guarded import KINETIC_ENERGY_THRESHOLD_J, GuardedController
from tankguard.control.payload import PayloadGravity
from tankguard.control.plan import Plan
from tankguard.control.reaction import GuardMode
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_based import TaskBasedController
from tankguard.control.task_schema import Task
from tankguard.protocol.messages import RobotState, SafetyEventKind, TankState
from tankguard.protocol.robot import Q_START
from tests.support.plans import PlanBuilder

_TICKS = 30_001


@pytest.fixture(scope="module")
def plan(synthetic_plan: PlanBuilder, task: Task) -> Plan:
    """The arm swinging at ~0.3 rad/s about Q_START over the task's length."""
    return synthetic_plan(task.duration, task_hash=task.content_hash, centre=Q_START, swing=0.3)


def _states(plan: Plan, *, push_from: int | None = None, rest_from: int | None = None):
    """Ticks that follow the plan 1 mrad off; from push_from joint 2 lags, from rest_from the
    arm stands still."""
    for k in range(_TICKS):
        sample = plan.sample(k * 1e-3)
        q = sample.q + 1e-3
        dq = sample.dq.copy()
        if push_from is not None and k >= push_from:
            q[1] -= 0.05 * min(1.0, (k - push_from) / 100)
        if rest_from is not None and k >= rest_from:
            dq[:] = 0.0
        yield RobotState(seq=k, time=5_000_000 + k * 1_000_000, q=q, dq=dq)


def _run(law: GuardedController, states) -> tuple[list[TankState], list, list[np.ndarray]]:
    tanks, events, commands = [], [], []
    for state in states:
        commands.append(law.tick(state))
        assert law.tank_state is not None
        tanks.append(law.tank_state)
        events.extend(law.take_events())
    return tanks, events, commands


@pytest.fixture(scope="module")
def budget(plan: Plan, task: Task, model: RobotModel) -> EnergyBudget:
    monitor = GuardedController(plan, task, None, model, react=False)
    tanks, events, _ = _run(monitor, _states(plan))
    assert [e.kind for e in events] == [SafetyEventKind.STARTED]
    assert events[0].mode == GuardMode.MONITORING
    run = CalibrationRun(
        np.array([t.task_time for t in tanks]), np.array([t.drawn_power for t in tanks])
    )
    return build_budget([run], plan, initial_energy=task.controller.e_tf)


@pytest.mark.slow
def test_a_repeat_of_the_calibration_keeps_the_tanks_level_and_sends_tau_c(
    plan: Plan, task: Task, model: RobotModel, budget: EnergyBudget
) -> None:
    law = GuardedController(plan, task, budget, model)
    reference = TaskBasedController(plan, task)
    tanks, events, commands = [], [], []
    for state in _states(plan):
        commands.append(law.tick(state) - reference.tick(state))
        tanks.append(law.tank_state)
        events.extend(law.take_events())
    assert [e.kind for e in events] == [SafetyEventKind.STARTED]
    assert events[0].plan_hash == budget.plan_hash
    assert events[0].task_hash == task.content_hash
    np.testing.assert_array_equal(np.array(commands), 0.0)
    energy = np.array([t.energy for t in tanks])
    # At the end of each 10 ms bin the tank has got back exactly what it gave; within a bin
    # the bin's mean power is injected against the tick's drawn power.
    ends = (np.array([t.task_time for t in tanks]) + 1_000_000) % budget.dt_ns == 0
    np.testing.assert_allclose(energy[ends], task.controller.e_tf, atol=1e-9)
    np.testing.assert_allclose(energy, task.controller.e_tf, atol=1e-3)
    assert all(t.mode == GuardMode.COUPLED and t.coupled for t in tanks)
    assert np.all(np.array([t.drawn_power for t in tanks]).any(axis=1)[1:])


@pytest.mark.slow
def test_leaving_the_calibration_is_detected_drained_then_compliant(
    plan: Plan, task: Task, model: RobotModel, budget: EnergyBudget
) -> None:
    law = GuardedController(plan, task, budget, model)
    tanks, events, commands = _run(law, _states(plan, push_from=10_000, rest_from=12_000))
    kinds = [e.kind for e in events]
    assert kinds == [
        SafetyEventKind.STARTED,
        SafetyEventKind.COLLISION_DETECTED,
        SafetyEventKind.DRAIN_STARTED,
        SafetyEventKind.COMPLIANT,
    ]
    detected, _, compliant = events[1:]
    assert 10_000 < detected.seq < 12_000
    assert detected.joints.any()
    k = detected.seq
    outside = (tanks[k].energy < tanks[k].lower) | (tanks[k].energy > tanks[k].upper)
    np.testing.assert_array_equal(detected.joints, outside)
    # These states move on whatever is commanded, as an arm a body part pushes does: the drain
    # gives way (reaction.PushWatch) before the arm comes to rest, with energy left in it.
    assert k < compliant.seq < 12_000
    assert compliant.kinetic_energy > KINETIC_ENERGY_THRESHOLD_J
    states = list(_states(plan, push_from=10_000, rest_from=12_000))
    # The peg is held from the grasp on: its gravity, which the robot does not add, is kept up.
    payload = PayloadGravity(task, model, round(task.controller.baseline.payload_ramp * 1e9))
    start = states[0].time
    for i in range(k, compliant.seq):
        hold = payload.torque(states[i].time - start, states[i].q)
        np.testing.assert_allclose(commands[i], hold - task.controller.b_drain * states[i].dq)
    assert np.abs(payload.torque(states[k].time - start, states[k].q)).max() > 0.01
    for i in range(compliant.seq, len(commands)):
        hold = payload.torque(states[i].time - start, states[i].q)
        np.testing.assert_allclose(commands[i], hold - task.controller.b_tf * states[i].dq)
    # Decoupled: the tanks hold what they had, nothing is injected or drawn.
    frozen = np.array([t.energy for t in tanks[k:]])
    np.testing.assert_array_equal(frozen, np.tile(frozen[0], (len(frozen), 1)))
    assert not any(t.coupled for t in tanks[k:])
    assert all(not t.injected_power.any() and not t.drawn_power.any() for t in tanks[k + 1 :])


@pytest.mark.slow
def test_monitor_only_reports_a_detection_and_keeps_sending_tau_c(
    plan: Plan, task: Task, model: RobotModel, budget: EnergyBudget
) -> None:
    law = GuardedController(plan, task, budget, model, react=False)
    reference = TaskBasedController(plan, task)
    events = []
    for state in _states(plan, push_from=10_000):
        np.testing.assert_array_equal(law.tick(state), reference.tick(state))
        events.extend(law.take_events())
    assert SafetyEventKind.COLLISION_DETECTED in [e.kind for e in events]
    assert all(e.mode == GuardMode.MONITORING for e in events)


@pytest.mark.slow  # the budget's calibration run (30,000 ticks)
def test_a_guarded_run_refuses_a_missing_or_foreign_budget(
    plan: Plan, task: Task, model: RobotModel, budget: EnergyBudget, synthetic_plan: PlanBuilder
) -> None:
    with pytest.raises(ControlError, match="needs an energy budget"):
        GuardedController(plan, task, None, model)
    other = synthetic_plan(task.duration, dt_s=0.005, task_hash=task.content_hash)
    with pytest.raises(BudgetMismatchError, match="calibrated for plan"):
        GuardedController(other, task, budget, model)
    with pytest.raises(ControlError, match="kinetic energy threshold"):
        GuardedController(plan, task, budget, model, kinetic_energy_threshold=0.0)
