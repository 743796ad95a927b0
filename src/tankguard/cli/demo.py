"""`tankguard demo` (what `make demo` runs): the thesis's system end to end, four steps.

1. The task-based optimisation of the peg-in-hole task (cached after the first run).
2. The detectors' calibration on three monitor-only runs over the plant's variations (cached).
3. The guarded plan over the services (robot-server, controller, recorder on loopback zenoh):
   the task is done and the tanks never intervene.
4. A clamped chest in the path: the detectors side by side on the blind run, the guarded
   run's outcome, and its HTML report.

Exit 0 when the task was completed without an intervention and the tanks detected the chest.
"""

from __future__ import annotations

from pathlib import Path

from rich.table import Table

from tankguard.analysis.battery.results import CollisionRow, GuardedOutcome
from tankguard.analysis.recording_summary import summarize
from tankguard.analysis.run_page import write_run_page
from tankguard.cli.output import print_figures, print_table
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.workflows import planner, task_run
from tankguard.workflows.demo_human import (
    CHEST,
    demo_calibration,
    demo_context,
    demo_human_collision,
)

__all__ = ["run_demo"]


def _step(text: str) -> None:
    print(text, flush=True)


def _detector_table(blind: CollisionRow, guarded: GuardedOutcome) -> None:
    view = Table()
    view.add_column("detector")
    view.add_column("alarm after contact", justify="right")
    for name, latency in blind.latency_ms.items():
        if latency is not None:
            alarm = f"{latency:.0f} ms"
        else:
            alarm = "before contact (false alarm)" if blind.early_alarm[name] else "missed"
        view.add_row(name, alarm)
    print_table(
        view,
        title=f"detectors on the {blind.name} collision (blind run: nothing reacts)",
        note=f"peak force on the {blind.region} (its spring, K x): "
        f"{blind.peak_force_n:.1f} N blind, {guarded.peak_force_n:.1f} N guarded "
        f"(ISO/TS 15066 limit {blind.force_limit_n:.0f} N); on the contact "
        f"{blind.contact_force_n:.1f} and {guarded.contact_force_n:.1f} N",
    )


def run_demo(output: Path) -> int:
    """The four steps, recordings beside output (the guarded nominal run)."""
    _step(
        "demo 1/4: the task-based optimisation of the thesis's peg-in-hole task (Fig. 7; "
        "cached after the first run)"
    )
    model = RobotModel()
    task = default_task(model=model)
    outcome = planner.plan_task(task)
    print_figures(planner.plan_figures(outcome))
    recordings = output.parent
    context = demo_context(task, outcome, model, recordings)
    _step(
        "demo 2/4: the detectors' calibration: three monitor-only runs in one process, the "
        "joints' friction at the model's value and 15 % below and above; the tanks' budget "
        "and the threshold detectors' thresholds (cached after the first run)"
    )
    calibration = demo_calibration(context, recordings / "demo-calibration")
    print_figures(
        {
            "budget": str(calibration.budget_path),
            "from_cache": calibration.from_cache,
            "tank_half_width_j": [
                round(float(x), 4)
                for x in 0.5 * (calibration.budget.upper - calibration.budget.lower).max(axis=0)
            ],
        }
    )
    _step(
        "demo 3/4: the guarded plan over the services (robot-server, controller, recorder; "
        "lock-step zenoh on loopback)"
    )
    config = task_run.TaskRunConfig(
        controller="guarded", output=output, plan=outcome.path, budget=calibration.budget_path
    )
    report, guard = task_run.run_guarded(config)
    print("\n".join(summarize(output).lines()))
    print_figures({**report.to_json(), **guard.to_json()})
    _step(
        f"demo 4/4: a clamped chest in the path late in the approach ({CHEST.name}), in one "
        "process: blind for the detectors, then guarded, then a growing push on the hand"
    )
    collision = demo_human_collision(context, calibration)
    _detector_table(collision.blind, collision.guarded)
    print_figures(collision.guarded.to_json())
    page = write_run_page(collision.guarded_mcap, recordings / "demo-report", plan=outcome.plan)
    print(f"report of the guarded collision run: {page.index}")
    detected = collision.blind.latency_ms["tank"] is not None
    calm = report.task_completed and guard.interventions == 0
    return 0 if calm and detected else 2
