"""`tankguard run --iterations`'s settings refused before any run, and its figure."""

from __future__ import annotations

from pathlib import Path

import pytest

from tankguard.analysis.iteration_figure import IterationSeries, iteration_figure
from tankguard.control.feedforward_learning import LearningLaw
from tankguard.workflows.adaptation import iterate
from tankguard.workflows.errors import WorkflowConfigError
from tankguard.workflows.task_run import TaskRunConfig


def _never(_: object) -> None:
    raise AssertionError("no iteration may run")


@pytest.mark.parametrize(
    ("controller", "iterations", "budget", "named"),
    [
        ("baseline", 3, None, "--controller must be one of"),
        ("plan", 0, None, "--iterations must be >= 1"),
        ("guarded", 3, "budget.npz", "takes no --budget"),
    ],
)
def test_iterations_of_a_law_without_a_plan_none_at_all_or_one_budget_are_refused(
    tmp_path: Path, controller: str, iterations: int, budget: str | None, named: str
) -> None:
    given = None if budget is None else tmp_path / budget
    config = TaskRunConfig(controller=controller, output=tmp_path / "task.mcap", budget=given)
    with pytest.raises(WorkflowConfigError, match=named):
        iterate(config, iterations, LearningLaw(), _never)
    assert not list(tmp_path.iterdir())


def test_the_figure_draws_the_tanks_only_for_runs_through_them() -> None:
    ends = [[2.0, 5.0], [1.0, 2.5], [0.5, 0.9]]
    through_tanks = iteration_figure(IterationSeries(ends, [0.2, 0.1, None], [0.09, 0.1, 0.1]))
    plan_law = iteration_figure(IterationSeries(ends, [0.2, 0.1, 0.05], [None, None, None]))
    assert len(through_tanks.axes) == 3
    assert len(plan_law.axes) == 2
    # the worst phase end per iteration, and the run that could not teach left out
    worst = through_tanks.axes[0].lines[2]
    assert list(worst.get_ydata()) == [5.0, 2.5, 0.9]
    assert list(through_tanks.axes[1].lines[0].get_xdata()) == [0, 1]
