"""The feed-forward learned run after run, on the sim's physics: it converges on a noise-free
plant, it stays stable on a plant far from the controller's model, a run that cannot teach is
refused by name (another plan's, one not completed, a collision), and `tankguard adapt`
writes the learned plan with its lineage."""

from __future__ import annotations

import dataclasses
import itertools
import json
import subprocess
from pathlib import Path
from typing import NamedTuple

import numpy as np
import pytest

from tankguard.analysis.calibration import adapt_budget, calibrate
from tankguard.analysis.learning_runs import LearningRunError, mean_task_free_feedback
from tankguard.analysis.motion_figures import motion_figures
from tankguard.analysis.task_verdict import task_verdict
from tankguard.control.energy_budget import (
    CalibrationError,
    load_budget,
    plan_content_hash,
    save_budget,
)
from tankguard.control.feedforward_learning import LearningLaw, learned_plan
from tankguard.control.guarded import GuardedController
from tankguard.control.plan import Plan, load_plan, save_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_based import TaskBasedController
from tankguard.control.task_loader import default_task
from tankguard.sim_robot.config import PANDA_PROFILE, MismatchProfile, SimConfig
from tankguard.workflows.batch import run_in_process
from tankguard.workflows.scenario import scenario_from_mapping
from tests.support.plans import OptimisedPlan
from tests.support.runs import CHEST
from tests.support.stack import tankguard_command

_ITERATIONS = 3  # three runs, two learning steps
_NOISE_FREE = dataclasses.replace(PANDA_PROFILE, q_noise=0.0, dq_noise=0.0, tau_j_noise=0.0)
# Twice an identified arm's model errors and half as much friction again as the robot
# compensates for: as far from the controller's model as this plan still completes the task.
_FAR_PLANT = dataclasses.replace(
    PANDA_PROFILE,
    link_mass_error=0.06,
    link_com_error=0.006,
    link_inertia_error=0.14,
    friction_scale=1.5,
    robot_seed=1,
)


class Iterations(NamedTuple):
    """Each run's recording, the plan it ran, and its figures."""

    recordings: list[Path]
    plans: list[Plan]
    feedback_rms: list[float]
    worst_phase_end_mm: list[float]


def _iterate(plant: MismatchProfile, plan: Plan, directory: Path, *, monitored: bool) -> Iterations:
    """Run, learn, run again; monitored: through the tanks without a budget (the monitor
    law: TankStates and a STARTED event naming the plan), else the plan law."""
    task = default_task()
    law = LearningLaw()
    result = Iterations([], [], [], [])
    for k in range(_ITERATIONS):
        recording = directory / f"run{k}.mcap"
        config = SimConfig(seed=k, mismatch=plant, world=task.environment)
        if monitored:
            runs = GuardedController(plan, task, None, RobotModel(), react=False)
            run_in_process(runs, config, recording)
        else:
            run_in_process(TaskBasedController(plan, task), config, recording)
        assert task_verdict(recording).task_completed, k
        feedback = mean_task_free_feedback([recording], plan, task)
        result.recordings.append(recording)
        result.plans.append(plan)
        result.feedback_rms.append(float((feedback**2).mean() ** 0.5))
        result.worst_phase_end_mm.append(max(motion_figures(recording, task).phase_end_errors_mm))
        plan = learned_plan(plan, feedback, law, (recording.name,))
    return result


@pytest.fixture(scope="module")
def noise_free(
    optimised_plan: OptimisedPlan, tmp_path_factory: pytest.TempPathFactory
) -> Iterations:
    plan = load_plan(optimised_plan.path, task_hash=default_task().content_hash)
    return _iterate(_NOISE_FREE, plan, tmp_path_factory.mktemp("noise_free"), monitored=True)


@pytest.mark.slow
def test_on_a_noise_free_plant_the_learning_converges(noise_free: Iterations) -> None:
    rms, worst = noise_free.feedback_rms, noise_free.worst_phase_end_mm
    # With half of each run's feedback learned, what is left halves each iteration or better.
    for before, after in itertools.pairwise(rms):
        assert after < 0.6 * before, rms
    assert worst[-1] < 0.4 * worst[0], worst


@pytest.mark.slow
def test_on_a_plant_far_from_the_model_the_learning_stays_stable(
    noise_free: Iterations, tmp_path: Path
) -> None:
    far = _iterate(_FAR_PLANT, noise_free.plans[0], tmp_path, monitored=False)
    rms, worst = far.feedback_rms, far.worst_phase_end_mm
    # More to learn than on the identified arm, and it still shrinks run after run.
    assert rms[0] > 1.2 * noise_free.feedback_rms[0], (rms, noise_free.feedback_rms)
    for before, after in itertools.pairwise(rms):
        assert after < 0.8 * before, rms
    assert worst[-1] < worst[0], worst


@pytest.mark.slow
def test_a_run_that_cannot_teach_is_refused_by_name(noise_free: Iterations, tmp_path: Path) -> None:
    task = default_task()
    model = RobotModel()
    root, learned = noise_free.plans[0], noise_free.plans[1]
    # A monitored run of the learned plan names it: it cannot teach the plan it came from.
    with pytest.raises(LearningRunError, match="not this one"):
        mean_task_free_feedback([noise_free.recordings[1]], root, task)
    # A run of the plan law stopped half way: its commands tell its plan, and it did not
    # complete the task.
    short = tmp_path / "short.mcap"
    config = SimConfig(world=task.environment)
    run_in_process(TaskBasedController(root, task), config, short, ticks=5000)
    with pytest.raises(LearningRunError, match="did not run this plan"):
        mean_task_free_feedback([short], learned, task)
    with pytest.raises(LearningRunError, match="not completed"):
        mean_task_free_feedback([short], root, task)
    # A collision: the tanks (the first monitored run as their calibration) saw the chest, and
    # the human is never learned as the plant.
    budget = calibrate(
        [noise_free.recordings[0]], root, initial_energy=task.controller.e_tf, margin=0.005
    )
    chest = scenario_from_mapping(CHEST, "chest").sim_config(task, root, model)
    collision = tmp_path / "collision.mcap"
    run_in_process(GuardedController(root, task, budget, model), chest, collision, ticks=6000)
    with pytest.raises(LearningRunError, match="collision"):
        mean_task_free_feedback([collision], root, task)
    # Nor can either widen the budget: both are refused by name.
    with pytest.raises(CalibrationError, match="saw a collision"):
        adapt_budget(budget, [collision], root)
    with pytest.raises(CalibrationError, match="not this plan"):
        adapt_budget(budget, [noise_free.recordings[1]], root)


@pytest.mark.slow
def test_a_budget_adapted_run_by_run_is_the_one_calibrated_on_all_its_runs(
    noise_free: Iterations, tmp_path: Path
) -> None:
    task = default_task()
    root = noise_free.plans[0]
    first = noise_free.recordings[0]
    second = tmp_path / "second.mcap"
    law = GuardedController(root, task, None, RobotModel(), react=False)
    run_in_process(law, SimConfig(seed=5, world=task.environment), second)
    e_tf = task.controller.e_tf
    one = calibrate([first], root, initial_energy=e_tf)
    adapted = adapt_budget(one, [second], root)
    both = calibrate([first, second], root, initial_energy=e_tf)
    assert adapted.metadata["runs"] == 2
    assert adapted.metadata["recordings"] == [first.name, second.name]
    np.testing.assert_allclose(adapted.power, both.power, rtol=0, atol=1e-12)
    # Two runs stray from their mean by the same amount: the tube is the two runs' own.
    np.testing.assert_allclose(adapted.lower, both.lower, rtol=0, atol=1e-12)
    np.testing.assert_allclose(adapted.upper, both.upper, rtol=0, atol=1e-12)
    assert np.all(adapted.upper >= one.upper)  # a nominal run may widen it, by its own scatter


@pytest.mark.slow
def test_tankguard_adapt_writes_the_learned_plan_with_its_lineage(
    noise_free: Iterations, tmp_path: Path
) -> None:
    root_path, budget_path = tmp_path / "root.npz", tmp_path / "calibrated.npz"
    save_plan(noise_free.plans[0], root_path)
    run = noise_free.recordings[0]
    e_tf = default_task().controller.e_tf
    save_budget(calibrate([run], noise_free.plans[0], initial_energy=e_tf), budget_path)
    command = tankguard_command(
        "adapt", str(run), "--plan", str(root_path), "--budget", str(budget_path),
        "-o", str(tmp_path), "--json",
    )  # fmt: skip
    result = subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)
    assert result.returncode == 0, result.stderr
    figures = json.loads(result.stdout)
    assert figures["iteration"] == 1
    assert figures["parent"] == plan_content_hash(noise_free.plans[0])
    learned = load_plan(tmp_path / "plan.npz")
    # the same plan as the one the iterations learned from that run
    assert plan_content_hash(learned) == plan_content_hash(noise_free.plans[1])
    assert learned.lineage is not None
    assert learned.lineage.runs == (run.name,)
    # the budget with the run behind it once more: the count in its file
    assert figures["budget_runs"] == 2
    assert load_budget(tmp_path / "budget.npz").metadata["runs"] == 2
    # and a run of another plan is one line naming why, no traceback
    other = tankguard_command(
        "adapt", str(noise_free.recordings[1]), "--plan", str(root_path), "-o", str(tmp_path)
    )
    refused = subprocess.run(other, capture_output=True, text=True, timeout=120, check=False)
    assert refused.returncode == 1
    assert "LearningRunError" in refused.stderr
    assert "Traceback" not in refused.stderr
