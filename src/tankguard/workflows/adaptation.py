"""`tankguard adapt` and `tankguard run --iterations`: the plan's feed-forward learned from
completed runs (control.feedforward_learning), run after run.

adapt_plan learns one iteration from recordings of a plan and writes the learned plan (its
lineage names its parent). iterate runs a plan law over the services, judges the run, learns
from it and runs the learned plan, N times: iteration k's recording and plan beside the output
(OUTPUT.iterKK.mcap, OUTPUT.iterKK.plan.npz), a progress line each, the figures of every
iteration (IterationFigures), and them drawn in OUTPUT.iterations.png. A guarded iteration
first calibrates its own plan (a monitor-only run on the next noise seed, as `tankguard run
--controller guarded` does), since a budget is made for one plan. A run that cannot teach (a
detection, a reflex, the task not completed) ends the iterations with its reason.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tankguard.analysis.guard_verdict import guard_verdict
from tankguard.analysis.iteration_figure import IterationSeries, iteration_figure
from tankguard.analysis.learning_runs import LearningRunError, mean_task_free_feedback
from tankguard.analysis.motion_figures import motion_figures
from tankguard.analysis.run_figures import save
from tankguard.analysis.task_verdict import task_verdict
from tankguard.control.feedforward_learning import LearningLaw, learned_plan
from tankguard.control.law_name import LawName
from tankguard.control.plan import Plan, load_plan, save_plan
from tankguard.control.task_loader import default_task, load_task
from tankguard.control.task_schema import Task
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.robot import Vector
from tankguard.workflows.errors import WorkflowConfigError
from tankguard.workflows.planner import plan_task
from tankguard.workflows.task_run import TaskRunConfig, run_guarded, run_task

__all__ = ["AdaptedPlan", "IterationFigures", "adapt_plan", "iterate"]

_LAWS = (LawName.PLAN, LawName.MONITOR, LawName.GUARDED)


@dataclass(frozen=True)
class AdaptedPlan(JsonRecord):
    """What adapt_plan wrote: the plan file, its iteration, the runs' task-free torque (RMS
    over the task and the joints [N m]) and the learned feed-forward's (RMS [N m])."""

    plan: str
    iteration: int
    parent: str
    runs: int
    feedback_rms_nm: float
    learned_rms_nm: float


def _rms(values: Vector) -> float:
    return round(float(np.sqrt(np.mean(np.square(values)))), 4)


def _learn(
    plan: Plan, feedback: Vector, runs: Sequence[Path], law: LearningLaw, output: Path
) -> AdaptedPlan:
    learned = learned_plan(plan, feedback, law, tuple(path.name for path in runs))
    save_plan(learned, output)
    assert learned.learned is not None  # made just above
    assert learned.lineage is not None
    return AdaptedPlan(
        plan=str(output),
        iteration=learned.lineage.iteration,
        parent=learned.lineage.parent,
        runs=len(runs),
        feedback_rms_nm=_rms(feedback),
        learned_rms_nm=_rms(learned.learned),
    )


def adapt_plan(
    runs: Sequence[Path], plan_path: Path, task: Task, law: LearningLaw, output: Path
) -> AdaptedPlan:
    """Learn one iteration of plan_path's feed-forward from completed runs of it into output
    (LearningRunError for a run that cannot teach)."""
    plan = load_plan(plan_path, task_hash=task.content_hash)
    return _learn(plan, mean_task_free_feedback(runs, plan, task), runs, law, output)


@dataclass(frozen=True)
class IterationFigures(JsonRecord):
    """One iteration's run: the plan it ran, phase ends' distances from their targets [mm],
    the spring's compression [mm], the metabolic cost [J], the tanks' smallest margin to
    either bound over the joints [J] (None without a budget), the safety layer's
    interventions, and the task-free torque the run needed (RMS [N m], what the next
    iteration learns from; None for a run that cannot teach)."""

    iteration: int
    recording: str
    plan: str
    task_completed: bool
    phase_end_errors_mm: tuple[float, ...]
    worst_phase_end_mm: float
    spring_compression_mm: float
    metabolic_cost_j: float
    min_tank_margin_j: float | None
    interventions: int
    feedback_rms_nm: float | None


def _tank_margin(recording: Path) -> tuple[float | None, int]:
    """The tanks' smallest margin to a bound [J] (None without bounds) and the interventions."""
    verdict = guard_verdict(recording)
    margins = [
        m for m in (*verdict.min_margin_lower_j, *verdict.min_margin_upper_j) if m is not None
    ]
    return (min(margins) if margins else None), verdict.interventions


def iterate(
    config: TaskRunConfig,
    iterations: int,
    law: LearningLaw,
    progress: Callable[[IterationFigures], None],
) -> list[IterationFigures]:
    """Run config's plan law, learn, and run again, iterations times (module docstring);
    LearningRunError, after its iteration's progress, when a run cannot teach the next."""
    if LawName(config.controller) not in _LAWS:
        raise WorkflowConfigError(
            f"--iterations learns a plan's feed-forward: --controller must be one of "
            f"{[name.value for name in _LAWS]}, not {config.controller!r}"
        )
    if iterations < 1:
        raise WorkflowConfigError(f"--iterations must be >= 1, got {iterations}")
    if config.budget is not None:
        raise WorkflowConfigError(
            "--iterations takes no --budget: a budget is made for one plan, and each learned "
            "plan is calibrated afresh (guarded) or monitored without one (monitor)"
        )
    task = default_task() if config.task is None else load_task(config.task)
    plan_path = config.plan if config.plan is not None else plan_task(task).path
    figures: list[IterationFigures] = []
    for k in range(iterations):
        recording = config.output.with_suffix(f".iter{k:02d}.mcap")
        run = dataclasses.replace(
            config, output=recording, plan=plan_path, seed=config.seed + 2 * k
        )
        if run.controller == LawName.GUARDED:
            run_guarded(dataclasses.replace(run, budget=None))  # its own plan's calibration
        else:
            run_task(run)
        plan = load_plan(plan_path, task_hash=task.content_hash)
        try:
            feedback: Vector | None = mean_task_free_feedback([recording], plan, task)
            failure: LearningRunError | None = None
        except LearningRunError as exc:
            feedback, failure = None, exc
        figures.append(_judged(k, recording, plan_path, task, feedback))
        progress(figures[-1])
        _draw(figures, config.output.with_suffix(".iterations.png"))
        if failure is not None:
            raise failure
        if k + 1 < iterations:
            assert feedback is not None  # no failure
            plan_path = config.output.with_suffix(f".iter{k + 1:02d}.plan.npz")
            _learn(plan, feedback, [recording], law, plan_path)
    return figures


def _draw(figures: Sequence[IterationFigures], path: Path) -> None:
    """The iterations so far in one figure (analysis.iteration_figure), at path."""
    series = IterationSeries(
        [f.phase_end_errors_mm for f in figures],
        [f.feedback_rms_nm for f in figures],
        [f.min_tank_margin_j for f in figures],
    )
    save(iteration_figure(series), path)


def _judged(
    k: int, recording: Path, plan_path: Path, task: Task, feedback: Vector | None
) -> IterationFigures:
    verdict = task_verdict(recording)
    motion = motion_figures(recording, task)
    margin, interventions = _tank_margin(recording)
    errors = motion.phase_end_errors_mm
    return IterationFigures(
        iteration=k,
        recording=str(recording),
        plan=str(plan_path),
        task_completed=verdict.task_completed,
        phase_end_errors_mm=errors,
        worst_phase_end_mm=max(errors),
        spring_compression_mm=verdict.spring_compression_mm,
        metabolic_cost_j=motion.metabolic_cost_j,
        min_tank_margin_j=margin,
        interventions=interventions,
        feedback_rms_nm=None if feedback is None else _rms(feedback),
    )
