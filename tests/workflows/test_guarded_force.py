"""The reaction never presses a body part harder while it can act: the generated battery's free
lower leg in the descend, whose guarded run pressed the leg harder than its blind run (61.9
against 54.7 N, K x) at a peak while the drain's damper held the arm against the leg."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from tankguard.analysis.battery.harder_runs import harder_run
from tankguard.analysis.battery.signals_file import load_signals
from tankguard.control.plan import load_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.workflows.battery import RunContext, run_job
from tankguard.workflows.scenario import scenario_from_mapping
from tests.support.plans import OptimisedPlan
from tests.support.runs import one_run_budget

pytestmark = pytest.mark.slow

TOWARDS_THE_ROBOT = (0.0, -1.0, 0.0)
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
        "direction": list(TOWARDS_THE_ROBOT),
    },
}


def test_a_free_lower_leg_is_never_pressed_harder_while_the_reaction_can_act(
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
    blind_run = load_signals(tmp_path / blind.signals)
    guarded_run = load_signals(tmp_path / guarded.signals)
    assert guarded_run.onset_ns is not None
    assert guarded_run.detected_ns is not None
    assert guarded_run.compliant_ns is not None
    harder = harder_run(blind_run, guarded_run, blind.part, guarded.probe)
    if harder is None:
        return
    # Harder only once compliant, the arm carried away by the leg: a 75 kg free mass that keeps
    # its speed presses whatever yields to it with its own momentum, which no reaction of the arm
    # can take from it; never while draining, where the damper used to hold the arm against it.
    assert harder.when.startswith("compliant"), harder
    at = int(np.searchsorted(guarded_run.time_ns, guarded_run.onset_ns + harder.peak_ms * 1e6))
    start = int(np.searchsorted(guarded_run.time_ns, guarded_run.onset_ns))
    carried = guarded_run.tcp_position[at] - guarded_run.tcp_position[start]
    assert float(carried @ np.array(TOWARDS_THE_ROBOT)) > 0.01
