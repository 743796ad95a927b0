"""The demo's detectors and its human collision, from the same pieces as `tankguard experiment`.

Calibration (once per plan, kept in the cache beside the plan): three monitor-only runs of the
plan in one process over the plant's variations (the joints' friction at the model's value and
15 % below and above it, each its own noise seed); the tanks' budget is calibrated on them and
the robot's estimate and the momentum observer are tuned on them, by the battery's rules.

The collision: a clamped chest (ISO/TS 15066: 140 N transient limit) stands in the path late in
the approach. It runs twice in one process, as a battery's collision does: blind (nothing
reacts but the robot's own reflex) for the detectors side by side, and guarded (the tanks
react), then a growing push on the hand for the force that moves the arm.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np

from tankguard.analysis.battery.comparison import collision_outcome, collision_row
from tankguard.analysis.battery.detector_study import read_signals
from tankguard.analysis.battery.detector_table import (
    TUNED_SOURCES,
    detector_rows,
    per_collision,
    tune,
)
from tankguard.analysis.battery.results import CollisionRow, GuardedOutcome
from tankguard.control.energy_budget import EnergyBudget, load_budget, plan_content_hash
from tankguard.control.plan_cache import cache_dir
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_schema import Task
from tankguard.protocol.json_record import JsonRecord, json_object
from tankguard.protocol.robot import Vector
from tankguard.workflows.battery import RunContext, run_job, training_budget
from tankguard.workflows.planner import PlanOutcome
from tankguard.workflows.scenario import Scenario, scenario_from_mapping

__all__ = [
    "DemoCalibration",
    "DemoCollision",
    "cached_thresholds",
    "demo_calibration",
    "demo_context",
    "demo_human_collision",
    "demo_human_sim_table",
]

_TRAINING: Final = tuple(
    scenario_from_mapping(
        {"name": f"calibration_{seed}", "seed": seed, "mismatch": {"friction_scale": friction}},
        f"calibration_{seed}",
    )
    for seed, friction in ((1, 1.0), (2, 0.85), (3, 1.15))
)
CHEST: Final = scenario_from_mapping(
    {
        "name": "chest_approach",
        "seed": 5,
        "human": {
            "region": "chest",
            "constrained": True,
            "speed": 0.0,
            "phase": "approach",
            "at": 0.8,
        },
    },
    "chest_approach",
)
_AFTER_ARRIVAL_S: Final = 2.5
_VERSION: Final = 2  # of what the cache holds: a new rule of calibration makes a new entry
# The plants the calibration ran on are part of its key: another profile, another entry.
_PLANTS: Final = hashlib.sha256(
    json.dumps([json_object(s.mismatch) for s in _TRAINING], sort_keys=True).encode()
).hexdigest()[:8]


def cached_thresholds(path: Path) -> dict[str, Vector] | None:
    """The cached tuned thresholds, None (to make them again) unless the file holds every
    tuned source as numbers: an entry an older tankguard wrote, or a damaged one."""
    try:
        tuned = json.loads(path.read_text(encoding="utf-8"))
        if not isinstance(tuned, dict) or set(tuned) != set(TUNED_SOURCES):
            return None
        return {source: np.asarray(tuned[source], dtype=np.float64) for source in TUNED_SOURCES}
    except (OSError, ValueError, TypeError):
        return None


@dataclass(frozen=True)
class DemoCalibration:
    """The tanks' budget (its file) and the threshold detectors' tuned thresholds."""

    budget_path: Path
    budget: EnergyBudget
    tuned: dict[str, Vector]
    from_cache: bool


def demo_context(task: Task, plan: PlanOutcome, model: RobotModel, recordings: Path) -> RunContext:
    """What the demo's runs share: in one process, recorded under recordings, collision runs
    ending 2.5 s after the part is due."""
    return RunContext(
        after_arrival_s=2.5,
        task=task,
        plan=plan.plan,
        plan_path=plan.path,
        model=model,
        out=recordings,
        services=False,
    )


def demo_human_sim_table(context: RunContext, scenario: Scenario = CHEST) -> dict[str, object]:
    """The robot-server's [robot_server.sim] table with the demo's chest placed for the plan
    (a service-run sim that meets the part as the demo's collision run does)."""
    return scenario.sim_config(context.task, context.plan, context.model).to_mapping()


def demo_calibration(context: RunContext, recordings: Path) -> DemoCalibration:
    """The demo's calibration: from the cache, else made (its runs recorded under recordings)."""
    key = f"{plan_content_hash(context.plan)[:16]}.{_PLANTS}.v{_VERSION}"
    entry = cache_dir() / "calibrations" / key
    budget_path, thresholds_path = entry / "budget.npz", entry / "thresholds.json"
    tuned = cached_thresholds(thresholds_path)
    if budget_path.is_file() and tuned is not None:
        return DemoCalibration(
            budget_path,
            load_budget(budget_path, plan_hash=plan_content_hash(context.plan)),
            tuned,
            from_cache=True,
        )
    recordings.mkdir(parents=True, exist_ok=True)
    training_context = dataclasses.replace(context, out=recordings)
    runs = [run_job(training_context, s, "training", None) for s in _TRAINING]
    entry.mkdir(parents=True, exist_ok=True)
    budget = training_budget(
        context.task, context.plan, [run.mcap_in(recordings) for run in runs], budget_path
    )
    tuned = tune([read_signals(run.mcap_in(recordings), context.model) for run in runs])
    thresholds_path.write_text(
        json.dumps({source: values.tolist() for source, values in tuned.items()}),
        encoding="utf-8",
    )
    return DemoCalibration(budget_path, budget, tuned, from_cache=False)


@dataclass(frozen=True)
class DemoCollision(JsonRecord):
    """The collision's blind row (each detector's latency), its guarded outcome, and the two
    recordings."""

    blind: CollisionRow
    guarded: GuardedOutcome
    blind_mcap: Path
    guarded_mcap: Path


def demo_human_collision(
    context: RunContext, calibration: DemoCalibration, scenario: Scenario = CHEST
) -> DemoCollision:
    """The collision blind and guarded; each detector's latency, the guarded outcome."""
    blind = run_job(context, scenario, "blind", calibration.budget)
    guarded = run_job(context, scenario, "guarded", calibration.budget)
    blind_mcap, guarded_mcap = blind.mcap_in(context.out), guarded.mcap_in(context.out)
    blind_run = read_signals(blind_mcap, context.model)
    (results,) = per_collision(detector_rows(calibration.tuned), [blind_run])
    return DemoCollision(
        blind=collision_row(blind_run, blind.part, results),
        guarded=collision_outcome(
            read_signals(guarded_mcap, context.model), guarded.part, guarded.probe
        ),
        blind_mcap=blind_mcap,
        guarded_mcap=guarded_mcap,
    )
