"""The demo's unplanned collision: the guarded plan in one process, pushed off its path.

A sim-only push of 15 N on the hand against its motion (along about (0.7, -0.7, -0.25) 2 s
into the approach) for 0.3 s, then, once the arm is compliant, a 5 N nudge for 0.2 s: the
safety layer detects the push, drains and becomes compliant, and the nudge moves the arm. The
robot's own detector, at the task's thresholds, is reported beside it.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Final

from tankguard.analysis.guard_report import guard_report
from tankguard.analysis.task_report import task_report
from tankguard.control.energy_budget import load_budget
from tankguard.control.guarded import GuardedController
from tankguard.control.plan import Plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task import Task
from tankguard.services.in_process import Push, run_in_process
from tankguard.sim_robot import SimConfig

__all__ = ["COLLISION", "NUDGE", "demo_collision"]

COLLISION: Final = Push(
    "panda_hand", (-10.4, 10.4, 3.5, 0.0, 0.0, 0.0), start_s=2.0, duration_s=0.3
)
NUDGE: Final = Push("panda_hand", (0.0, 5.0, 0.0, 0.0, 0.0, 0.0), start_s=5.0, duration_s=0.2)
_TICKS: Final = 6000  # [ms] of task time: past the nudge


def demo_collision(task: Task, plan: Plan, budget_path: Path, output: Path) -> dict[str, Any]:
    """Run the collision with the plan and budget; what the tanks and the robot saw."""
    model = RobotModel()
    law = GuardedController(plan, task, load_budget(budget_path), model)
    config = SimConfig(seed=3, world=task.environment)
    run_in_process(law, config, output, ticks=_TICKS, pushes=(COLLISION, NUDGE))
    guard, robot = guard_report(output), task_report(output)
    return {
        "recording": str(output),
        "push_starts_s": COLLISION.start_s,
        "collision_detected": guard.detections > 0,
        "detected_at_s": guard.first_detection_s,
        "detected_joints": guard.detected_joints,
        "compliant_at_s": guard.compliant_s,
        "builtin_collision": robot.builtin_collision,
        "builtin_contact_ticks": robot.builtin_joint_contact_ticks
        + robot.builtin_cartesian_contact_ticks,
        "max_abs_f_ext": robot.max_abs_f_ext,
    }
