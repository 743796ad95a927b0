"""The reaction leaves the body no more force than no reaction: the generated battery's free
lower leg in the descend, whose guarded run once reported 525 N against 390 N blind (the pad's
contact force over the whole run, the probe's push included)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tankguard.analysis.battery.comparison import collision_outcome, collision_row
from tankguard.analysis.battery.signals_file import load_signals
from tankguard.control.plan import load_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.workflows.battery import RunContext, run_job
from tankguard.workflows.scenario import scenario_from_mapping
from tests.support.plans import OptimisedPlan
from tests.support.runs import one_run_budget

pytestmark = pytest.mark.slow

# batteries/generated.toml's draw 69 (its [[generate]] table, seed 2026), as drawn.
LOWER_LEG = {
    "name": "gen2026_0069_lower_leg_descend",
    "seed": 21260069,
    "human": {
        "region": "lower_leg",
        "constrained": False,
        "speed": 0.182,
        "phase": "descend",
        "at": 0.321,
        "direction": [0.0, -1.0, 0.0],
    },
}


def test_a_free_lower_leg_feels_no_more_force_guarded_than_blind(
    optimised_plan: OptimisedPlan, tmp_path: Path
) -> None:
    model = RobotModel()
    task = default_task(model=model)
    plan = load_plan(optimised_plan.path, task_hash=task.content_hash)
    budget = one_run_budget(plan, task, model, tmp_path)
    context = RunContext(2.5, task, plan, optimised_plan.path, model, tmp_path, services=False)
    scenario = scenario_from_mapping(LOWER_LEG, "lower_leg")
    blind, guarded = (run_job(context, scenario, kind, budget) for kind in ("blind", "guarded"))
    assert blind.signals is not None
    assert guarded.signals is not None
    assert blind.part is not None
    row = collision_row(load_signals(tmp_path / blind.signals), blind.part, {})
    outcome = collision_outcome(load_signals(tmp_path / guarded.signals), blind.part, guarded.probe)
    assert outcome.tank_detected_live
    assert outcome.time_to_compliance_ms is not None
    assert 0.0 < outcome.peak_force_n <= row.peak_force_n
    # The probe's own contact is reported apart from the collision's.
    assert outcome.probe_contact_force_n is not None
