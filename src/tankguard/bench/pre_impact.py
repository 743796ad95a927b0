"""`tankguard bench pre-impact`: plans with and without their pre-impact constraints, side by side.

Four cases, each solved twice in one run (never from the cache): free (no phase names a body
region, so no constraint) and constrained (the regions in place), the free plan's margins taken
afterwards against the same regions:

- peg_in_hole: the shipped task, its phases' regions as shipped;
- peg_in_hole_transfer_2s: the transfer shortened to 2 s with a face among its regions (an
  operator leaning over the table), which no plan can do within the face's limit: the
  constrained side is refused, and its error says the duration the phase would need;
- peg_in_hole_transfer_as_asked: the same with the transfer as long as the refusal asked
  (rounded up to 0.1 s), which plans within the limit;
- double_pendulum_face: the thesis's case study with a face beside both phases, where the
  optimiser reshapes the swing to keep to the limit (the Panda's stiff, short transfer cannot:
  its phase must end on target, so it cannot lag the virtual frame far).

Per side: solve time, iterations, status, the cost terms, the phases' durations (kept: the
optimiser never changes them) and worst end error, the worst margin (phase, POI, region, speed
against its limit, energy against its limit) and how many margins are above their limit.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, replace

from tankguard.control.plan import Plan
from tankguard.control.planning.double_pendulum import double_pendulum_problem
from tankguard.control.planning.optimiser import optimise, trajectory_margins
from tankguard.control.planning.peg_in_hole import problem_from_task
from tankguard.control.planning.problem import PlanningProblem
from tankguard.control.pre_impact import PoiMargin, PreImpactError
from tankguard.control.task_loader import default_task
from tankguard.control.task_schema import Task
from tankguard.protocol.body_regions import BodyRegion
from tankguard.protocol.json_record import JsonObject, JsonRecord
from tankguard.workflows.planner import margin_figures

__all__ = ["CaseFigures", "PlanSide", "PreImpactBenchFigures", "run"]


@dataclass(frozen=True)
class PlanSide(JsonRecord):
    """One plan: how it was solved, what it costs, where it comes closest to a limit."""

    solve_s: float
    iterations: int
    status: str
    total_cost: float
    costs: dict[str, float]
    phase_durations_s: tuple[float, ...]
    worst_phase_end_mm: float
    worst_margin: JsonObject | None
    margins_above_limit: int


@dataclass(frozen=True)
class CaseFigures(JsonRecord):
    """A case's free plan and its constrained plan (None when refused, with the refusal)."""

    name: str
    free: PlanSide
    constrained: PlanSide | None
    refused: str | None


@dataclass(frozen=True)
class PreImpactBenchFigures(JsonRecord):
    """The cases in the order of the module's docstring."""

    cases: tuple[CaseFigures, ...]


def _side(plan: Plan, problem: PlanningProblem, margins: tuple[PoiMargin, ...]) -> PlanSide:
    facts = plan.solved
    ends = (0, *problem.phase_end_steps)
    worst = max(margins, key=lambda m: m.ratio, default=None)
    return PlanSide(
        solve_s=round(facts.solve_s, 2),
        iterations=facts.iterations,
        status=facts.status,
        total_cost=round(facts.total_cost, 6),
        costs={k: round(v, 6) for k, v in facts.costs.items()},
        phase_durations_s=tuple(
            round((b - a) * problem.dt, 3) for a, b in itertools.pairwise(ends)
        ),
        worst_phase_end_mm=round(max(facts.phase_end_errors_mm), 4),
        worst_margin=None if worst is None else margin_figures(worst),
        margins_above_limit=sum(m.ratio > 1.0 for m in margins),
    )


def _case(
    name: str, free: PlanningProblem, constrained: PlanningProblem
) -> tuple[CaseFigures, PreImpactError | None]:
    """The case's figures, and the constrained side's refusal if it was refused."""
    free_plan = optimise(free, None)
    free_side = _side(free_plan, free, trajectory_margins(constrained, free_plan.q, free_plan.dq))
    started = time.perf_counter()
    try:
        plan = optimise(constrained, None)
    except PreImpactError as refusal:
        told = f"{refusal} (after {time.perf_counter() - started:.1f} s)"
        return CaseFigures(name, free_side, None, told), refusal
    side = _side(plan, constrained, plan.solved.pre_impact)
    return CaseFigures(name, free_side, side, None), None


def _task_case(name: str, task: Task) -> tuple[CaseFigures, PreImpactError | None]:
    return _case(name, problem_from_task(_without_regions(task)), problem_from_task(task))


def _without_regions(task: Task) -> Task:
    return replace(task, phases=tuple(replace(p, regions=()) for p in task.phases))


def _fast_transfer(task: Task, duration: float) -> Task:
    phases = tuple(
        replace(p, duration=duration, regions=(*p.regions, BodyRegion.FACE))
        if p.name == "transfer"
        else p
        for p in task.phases
    )
    return replace(task, phases=phases)


def run() -> PreImpactBenchFigures:
    """Every case, free then constrained, one after the other."""
    task = default_task()
    shipped, _ = _task_case("peg_in_hole", task)
    fast, refusal = _task_case("peg_in_hole_transfer_2s", _fast_transfer(task, 2.0))
    cases = [shipped, fast]
    if refusal is not None:
        asked = math.ceil(refusal.margin.duration_needed_s * 10.0) / 10.0
        slower, _ = _task_case("peg_in_hole_transfer_as_asked", _fast_transfer(task, asked))
        cases.append(slower)
    pendulum, _ = _case(
        "double_pendulum_face",
        double_pendulum_problem(),
        double_pendulum_problem(regions=(BodyRegion.FACE,)),
    )
    return PreImpactBenchFigures((*cases, pendulum))
