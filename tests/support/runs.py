"""Runs recorded in one process: a short baseline run (what the report and replay tests read)
and the one-run budget of a plan."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from tankguard.analysis.calibration import calibrate
from tankguard.control.cartesian_impedance import BaselineController
from tankguard.control.energy_budget import EnergyBudget
from tankguard.control.guarded import GuardedController
from tankguard.control.plan import Plan, load_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.control.task_schema import Task
from tankguard.sim_robot.config import SimConfig
from tankguard.workflows.batch import run_in_process
from tankguard.workflows.scenario import Scenario, scenario_from_mapping

__all__ = [
    "CHEST",
    "CHEST_PART",
    "SHORT_TICKS",
    "ChestCollision",
    "chest_collision",
    "one_run_budget",
    "record_baseline_run",
]

SHORT_TICKS = 2000


def record_baseline_run(path: Path, ticks: int = SHORT_TICKS) -> Path:
    """The baseline law on the peg-in-hole task for ticks, recorded to path."""
    model = RobotModel()
    task = default_task(model=model)
    run_in_process(
        BaselineController(task, model),
        SimConfig(seed=0, world=task.environment),
        path,
        ticks=ticks,
    )
    return path


def one_run_budget(plan: Plan, task: Task, model: RobotModel, directory: Path) -> EnergyBudget:
    """The budget of one monitor-only run of plan on seed 0 (recorded in directory): one run has
    no spread, so its bounds are 5 mJ, a few times its noise, rather than the 0.1 J margin."""
    recording = directory / "calibration.mcap"
    monitor = GuardedController(plan, task, None, model, react=False)
    run_in_process(monitor, SimConfig(seed=0, world=task.environment), recording)
    return calibrate([recording], plan, initial_energy=task.controller.e_tf, margin=0.005)


CHEST_PART: dict[str, object] = {
    "region": "chest",
    "constrained": True,
    "phase": "approach",
    "at": 0.8,
}
"""A clamped chest late in the approach: a collision every detector can be judged on."""
CHEST = {"name": "chest", "seed": 4, "human": CHEST_PART}


@dataclass(frozen=True)
class ChestCollision:
    """The CHEST scenario on a plan: what a collision run needs, and its placed sim."""

    model: RobotModel
    task: Task
    plan: Plan
    budget: EnergyBudget
    scenario: Scenario
    config: SimConfig


def chest_collision(plan_path: Path, directory: Path) -> ChestCollision:
    """CHEST placed on the plan at plan_path, with one_run_budget's budget (run in directory)."""
    model = RobotModel()
    task = default_task(model=model)
    plan = load_plan(plan_path, task_hash=task.content_hash)
    budget = one_run_budget(plan, task, model, directory)
    scenario = scenario_from_mapping(CHEST, "chest")
    return ChestCollision(
        model, task, plan, budget, scenario, scenario.sim_config(task, plan, model)
    )
