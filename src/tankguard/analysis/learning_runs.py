"""What a completed run of a plan teaches its feed-forward: the task-free torque tau_TF =
K_TF (q* - q) + B_TF (dq* - dq) the run's joint impedance pushed, tick by tick, as the task
laws compute it from the recorded states (the task's time from the first state of the motion),
averaged onto the plan's grid (control.feedforward_learning learns from it).

Only a nominal run teaches: a run of another plan, a run whose task was not completed, a run
with a reflex, and a run in which the tanks detected a collision or reacted are refused by name,
so that a collision (or a human) is never learned as the plant.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Final

import numpy as np

from tankguard.analysis.errors import AnalysisError
from tankguard.analysis.nominal_run import why_not_nominal
from tankguard.analysis.run_data import RunData, read_run
from tankguard.analysis.task_verdict import judge_task
from tankguard.control.energy_budget import plan_content_hash
from tankguard.control.joint_impedance import joint_impedance
from tankguard.control.plan import Plan
from tankguard.control.task_based import task_free_gains
from tankguard.control.task_schema import Task
from tankguard.protocol.messages import SafetyEventKind
from tankguard.protocol.robot import Vector

__all__ = ["LearningRunError", "mean_task_free_feedback", "task_free_feedback"]

# A run of the plan law commands tau_TB + tau_TF exactly: its commands tell its plan apart.
_SAME_PLAN_NM: Final = 1e-3  # [N m] the largest median deviation of a run of this plan


class LearningRunError(AnalysisError):
    """A recording cannot teach the plan's feed-forward; the message says why."""


def _check_plan(run: RunData, plan: Plan, seqs: Vector, commanded: Vector) -> None:
    """LearningRunError unless the run ran plan: its STARTED SafetyEvent names the plan (the
    tank laws), or its commands are the plan law's (commanded: tau_TB + tau_TF at seqs)."""
    started = next((e for e in run.events if e.kind == SafetyEventKind.STARTED), None)
    if started is not None:
        if started.plan_hash != plan_content_hash(plan):
            raise LearningRunError(
                f"{run.path} ran plan {started.plan_hash!r}, not this one "
                f"({plan_content_hash(plan)!r})"
            )
        return
    commands = run.commands
    order = np.argsort(commands["seq"], kind="stable")
    rows = np.searchsorted(commands["seq"][order], seqs)
    found = rows < len(order)
    found[found] = commands["seq"][order][rows[found]] == seqs[found]
    if not found.any():
        raise LearningRunError(f"{run.path} holds no commands: which plan ran is unknown")
    sent = commands["tau_d"][order][rows[found]]
    deviation = float(np.median(np.abs(sent - commanded[found])))
    if deviation > _SAME_PLAN_NM:
        raise LearningRunError(
            f"{run.path} did not run this plan: its commands differ from the plan's law by "
            f"{deviation:.3g} N m (median)"
        )


def _check_undisturbed(run: RunData) -> None:
    """LearningRunError unless the run was nominal (analysis.nominal_run)."""
    reason = why_not_nominal(run.events, judge_task(run))
    if reason is not None:
        raise LearningRunError(f"{run.path}: {reason}")


def task_free_feedback(path: str | os.PathLike[str], plan: Plan, task: Task) -> Vector:
    """The task-free torque a completed, undisturbed run of plan pushed, on plan's grid
    [N m] (samples x joints); LearningRunError for a run that cannot teach (module docstring)."""
    run = read_run(path)
    states = run.states
    t = run.task_time_s()
    inside = (t >= 0.0) & (t <= plan.duration_s)
    samples = [plan.sample(float(ti)) for ti in t[inside]]
    q_star = np.array([s.q for s in samples])
    dq_star = np.array([s.dq for s in samples])
    stiffness, damping = task_free_gains(task.controller)
    q, dq = states["q"][inside], states["dq"][inside]
    feedback = joint_impedance(q_star, dq_star, q, dq, stiffness, damping)
    tau_tb = np.array([s.tau_command for s in samples])
    _check_plan(run, plan, states["seq"][inside], tau_tb + feedback)
    _check_undisturbed(run)
    return _on_grid(t[inside], feedback, plan)


def _on_grid(t: Vector, values: Vector, plan: Plan) -> Vector:
    """The mean of the ticks nearest each grid sample; a sample no tick fell on is
    interpolated between its neighbours."""
    n = plan.q.shape[0]
    index = np.clip(np.rint(t / plan.dt_s).astype(np.intp), 0, n - 1)
    sums = np.zeros((n, values.shape[1]))
    np.add.at(sums, index, values)
    counts = np.bincount(index, minlength=n)
    held = counts > 0
    grid = np.arange(n, dtype=np.float64)
    mean = sums[held] / counts[held, None]
    gridded: Vector = np.stack(
        [np.interp(grid, grid[held], mean[:, j]) for j in range(values.shape[1])], axis=1
    )
    return gridded


def mean_task_free_feedback(paths: Sequence[Path], plan: Plan, task: Task) -> Vector:
    """The mean task-free torque of completed runs of plan on its grid (their noise averages
    out; their repeatable part stays)."""
    if not paths:
        raise LearningRunError("learning needs at least one completed run")
    feedback: Vector = np.mean([task_free_feedback(p, plan, task) for p in paths], axis=0)
    return feedback
