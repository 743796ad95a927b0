"""The safety layer in the sim, in one process: calibration, a nominal guarded run, a collision
(a sim-only push on the hand) detected, drained, compliant, and a small push that then moves it.

The plan is the optimiser's for the shipped task (the session's `tankguard plan`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from tankguard.analysis.calibration import calibrate
from tankguard.analysis.guard_verdict import guard_verdict, read_guard_trace
from tankguard.analysis.task_verdict import task_verdict
from tankguard.cli.parser import main as tankguard_main
from tankguard.control.cartesian_impedance import BaselineController
from tankguard.control.energy_budget import BudgetMismatchError, CalibrationError, EnergyBudget
from tankguard.control.guarded import GuardedController
from tankguard.control.plan import Plan, load_plan, save_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.control.task_schema import Task
from tankguard.protocol.codec import decode, typename_of
from tankguard.protocol.messages import RobotState, SafetyEventKind, TorqueCommand
from tankguard.recording import read_messages
from tankguard.sim_robot.config import SimConfig
from tankguard.workflows.batch import BodyPush, run_in_process
from tests.support.plans import OptimisedPlan

# Every test needs the optimised plan and the calibration runs (half a minute).
pytestmark = pytest.mark.slow

# A sim-only push of 15 N on the hand against its motion 2 s into the approach, for 0.3 s; then,
# once the arm is compliant, a 5 N nudge for 0.2 s.
COLLISION = BodyPush("panda_hand", (-10.4, 10.4, 3.5, 0.0, 0.0, 0.0), start_s=2.0, duration_s=0.3)
NUDGE = BodyPush("panda_hand", (0.0, 5.0, 0.0, 0.0, 0.0, 0.0), start_s=5.0, duration_s=0.2)


@pytest.fixture(scope="module")
def setup(
    tmp_path_factory: pytest.TempPathFactory, optimised_plan: OptimisedPlan
) -> tuple[Task, Plan, EnergyBudget, Path]:
    tmp = tmp_path_factory.mktemp("guarded")
    model = RobotModel()
    task = default_task(model=model)
    world = SimConfig(seed=0, world=task.environment)
    run_in_process(BaselineController(task, model), world, tmp / "baseline.mcap")
    plan = load_plan(optimised_plan.path, task_hash=task.content_hash)
    save_plan(plan, tmp / "plan.npz")
    monitor = GuardedController(plan, task, None, model, react=False)
    run_in_process(monitor, world, tmp / "monitor.mcap")
    code = tankguard_main(
        [
            "calibrate",
            str(tmp / "monitor.mcap"),
            "--plan",
            str(tmp / "plan.npz"),
            "-o",
            str(tmp / "budget.npz"),
        ]
    )
    assert code == 0
    budget = calibrate([tmp / "monitor.mcap"], plan, initial_energy=task.controller.e_tf)
    return task, plan, budget, tmp


def test_a_nominal_guarded_run_with_another_seed_completes_without_intervention(
    setup: tuple[Task, Plan, EnergyBudget, Path],
) -> None:
    task, plan, budget, tmp = setup
    law = GuardedController(plan, task, budget, RobotModel())
    output = tmp / "nominal.mcap"
    run_in_process(law, SimConfig(seed=7, world=task.environment), output)
    report, guard = task_verdict(output), guard_verdict(output)
    assert report.task_completed  # the spring's 0.262 J included
    assert guard.interventions == 0
    assert guard.detections == 0
    assert guard.guard_mode == "coupled"
    assert min(guard.min_margin_lower_j) > 0.05  # of 0.1 J
    assert min(guard.min_margin_upper_j) > 0.05


def _commands_and_states(path: Path) -> tuple[dict[int, TorqueCommand], dict[int, RobotState]]:
    commands, states = {}, {}
    for message in read_messages(path):
        if message.typename == typename_of(TorqueCommand):
            command = decode(message.payload, TorqueCommand)
            commands[command.seq] = command
        elif message.typename == typename_of(RobotState):
            state = decode(message.payload, RobotState)
            states[state.seq] = state
    return commands, states


def test_a_collision_is_detected_drained_then_compliant_and_a_small_push_moves_the_arm(
    setup: tuple[Task, Plan, EnergyBudget, Path],
) -> None:
    task, plan, budget, tmp = setup
    model = RobotModel()
    output = tmp / "collision.mcap"
    law = GuardedController(plan, task, budget, model)
    config = SimConfig(seed=3, world=task.environment)
    run_in_process(law, config, output, ticks=6000, pushes=(COLLISION, NUDGE))
    trace = read_guard_trace(output)
    kinds = [e.kind for e in trace.events]
    assert kinds == [
        SafetyEventKind.STARTED,
        SafetyEventKind.COLLISION_DETECTED,
        SafetyEventKind.DRAIN_STARTED,
        SafetyEventKind.COMPLIANT,
    ]
    detected, compliant = trace.events[1], trace.events[3]
    assert 2.0 < detected.task_time * 1e-9 < 2.6
    assert compliant.task_time - detected.task_time < 500_000_000
    # The robot's own detector saw a contact at most, never a collision (as in the thesis).
    report = task_verdict(output)
    assert not report.builtin_collision
    assert not report.reflex
    commands, states = _commands_and_states(output)
    for seq in range(compliant.seq, max(commands) + 1):
        np.testing.assert_allclose(commands[seq].tau_d, -task.controller.b_tf * states[seq].dq)
    for seq in range(detected.seq, compliant.seq):
        np.testing.assert_allclose(commands[seq].tau_d, -task.controller.b_drain * states[seq].dq)
    # Compliant, the arm goes where a 5 N push for 0.2 s sends it, against the task-free damping.
    before = model.t_world_tcp(states[4990].q)[:3, 3]
    after = model.t_world_tcp(states[5990].q)[:3, 3]
    assert after[1] - before[1] > 0.01


def test_calibration_refuses_a_stopped_run_and_a_run_without_tanks(
    setup: tuple[Task, Plan, EnergyBudget, Path],
) -> None:
    task, plan, _, tmp = setup
    e_tf = task.controller.e_tf
    collision = tmp / "collision.mcap"
    if not collision.exists():
        pytest.skip("needs the collision test's recording")
    with pytest.raises(CalibrationError, match=r"the tanks saw a collision \(COLLISION_DETECTED"):
        calibrate([collision], plan, initial_energy=e_tf)
    with pytest.raises(CalibrationError, match="no TankState"):
        calibrate([tmp / "baseline.mcap"], plan, initial_energy=e_tf)


def test_a_guarded_run_refuses_the_budget_of_another_plan_on_the_command_line(
    setup: tuple[Task, Plan, EnergyBudget, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    task, plan, budget, tmp = setup
    other = dataclasses.replace(plan, tau_tb=plan.tau_tb * 1.01)
    save_plan(other, tmp / "other.npz")
    code = tankguard_main(
        [
            "calibrate",
            str(tmp / "monitor.mcap"),
            "--plan",
            str(tmp / "other.npz"),
            "-o",
            str(tmp / "other_budget.npz"),
        ]
    )
    assert code == 1
    assert "not this plan" in capsys.readouterr().err
    with pytest.raises(BudgetMismatchError, match="calibrated for plan"):
        GuardedController(other, task, budget, RobotModel())


def test_a_compliant_arm_with_nobody_near_stays_where_it_let_go(
    setup: tuple[Task, Plan, EnergyBudget, Path],
) -> None:
    """Gravity compensation alone is not still when the robot's model of its links is off (the
    panda profile): made compliant halfway through the lift, holding the peg, with nobody near,
    the arm fell 0.38 m in 2 s and dropped the peg. The task-free damping holds it."""
    task, plan, budget, tmp = setup
    start = 0.0
    for phase in task.phases:
        if phase.name == "lift":
            break
        start += phase.duration
    react_at = start + 0.5 * phase.duration
    # Bounds closed from react_at on: the tanks are out at once, as after a collision.
    closed = budget.index(round(react_at * 1e9))
    lower, upper = budget.lower.copy(), budget.upper.copy()
    lower[closed:] = budget.initial_energy - 1e-9
    upper[closed:] = budget.initial_energy + 1e-9
    forced = dataclasses.replace(budget, lower=lower, upper=upper)
    model = RobotModel()
    output = tmp / "compliant.mcap"
    law = GuardedController(plan, task, forced, model)
    config = SimConfig(seed=3, world=task.environment)
    run_in_process(law, config, output, ticks=round((react_at + 2.2) * 1000))
    trace = read_guard_trace(output)
    compliant = next(e for e in trace.events if e.kind == SafetyEventKind.COMPLIANT)
    _, states = _commands_and_states(output)
    let_go = model.t_world_tcp(states[compliant.seq].q)[:3, 3]
    after = model.t_world_tcp(states[compliant.seq + 2000].q)[:3, 3]
    assert np.linalg.norm(after - let_go) < 0.05
    assert max(np.abs(states[s].dq).max() for s in range(compliant.seq, compliant.seq + 2000)) < 0.1
