"""`tankguard plan`: the task-based optimisation of a task file, with live progress, cached.

Plans are cached by the task's content hash (control.plan_cache), so a task that has not
changed is never planned twice. `--force` plans again.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from tankguard.control.plan import Plan, load_plan, save_plan
from tankguard.control.plan_cache import cached_plan_path
from tankguard.control.planning.optimiser import Progress, optimise
from tankguard.control.planning.peg_in_hole import problem_from_task
from tankguard.control.pre_impact import PoiMargin
from tankguard.control.task_schema import Task
from tankguard.protocol.json_record import JsonObject

__all__ = [
    "PlanOutcome",
    "margin_figures",
    "plan_figures",
    "plan_task",
    "pre_impact_figures",
    "pre_impact_lines",
    "print_progress",
]


@dataclass(frozen=True)
class PlanOutcome:
    """A plan, where it is, and whether it came from the cache."""

    plan: Plan
    path: Path
    cached: bool


def print_progress(progress: Progress) -> None:
    """One line per tenth iteration (and the first) on stderr: the solver's live progress."""
    if progress.iteration % 10:
        return
    print(
        f"  iteration {progress.iteration:4d}  cost {progress.cost:12.6g}  "
        f"violation {progress.violation * 1e3:7.3f} mm  {progress.elapsed_s:7.1f} s",
        file=sys.stderr,
        flush=True,
    )


def plan_task(
    task: Task,
    *,
    output: Path | None = None,
    force: bool = False,
    progress: Callable[[Progress], None] | None = print_progress,
) -> PlanOutcome:
    """The task's plan: from the cache when it is there (and not force), else optimised, saved
    to the cache and, when given, to output."""
    cached = cached_plan_path(task)
    if cached.exists() and not force:
        plan = load_plan(cached, task_hash=task.content_hash)
        from_cache = True
    else:
        plan = optimise(problem_from_task(task), progress)
        save_plan(plan, cached)
        from_cache = False
    if output is not None and output.resolve() != cached.resolve():
        save_plan(plan, output)
    return PlanOutcome(plan, output or cached, from_cache)


def plan_figures(outcome: PlanOutcome) -> JsonObject:
    """What `tankguard plan` reports of a plan."""
    facts = outcome.plan.solved
    return {
        "plan": str(outcome.path),
        "from_cache": outcome.cached,
        "status": facts.status,
        "iterations": facts.iterations,
        "solve_s": round(facts.solve_s, 2),
        "evaluation": facts.evaluation,
        "total_cost": round(facts.total_cost, 6),
        **{f"cost_{k}": round(v, 6) for k, v in facts.costs.items()},
        "phase_end_errors_mm": [round(e, 3) for e in facts.phase_end_errors_mm],
        "peak_stiffness": {k: round(v, 1) for k, v in facts.peak_stiffness.items()},
        "peak_torque_rate": round(facts.peak_torque_rate, 1),
        "energy_tb_j": [round(float(e), 4) for e in outcome.plan.energy[-1]],
        "pre_impact_closest": _closest(outcome.plan.solved.pre_impact),
    }


def _closest(margins: tuple[PoiMargin, ...]) -> str:
    """The margin closest to its limit, in a line."""
    if not margins:
        return "no phase names a body region"
    m = max(margins, key=lambda m: m.ratio)
    return (
        f"{m.phase}: the {m.poi} against a {m.region}, {m.speed:.3f} of {m.speed_limit:.3f} m/s "
        f"({m.ratio:.1%} of its energy limit)"
    )


def pre_impact_figures(plan: Plan) -> list[JsonObject]:
    """Each point of interest's least margin per phase that names body regions, as JSON."""
    return [margin_figures(margin) for margin in plan.solved.pre_impact]


def margin_figures(margin: PoiMargin) -> JsonObject:
    """One margin as `tankguard plan --json` and `tankguard bench pre-impact` print it."""
    return {
        "phase": margin.phase,
        "poi": margin.poi,
        "region": margin.region,
        "speed": round(margin.speed, 4),
        "speed_limit": round(margin.speed_limit, 4),
        "reflected_mass": round(margin.reflected_mass, 3),
        "energy_j": round(margin.energy_j, 5),
        "energy_limit_j": round(margin.energy_limit_j, 5),
        "energy_of_limit": round(margin.ratio, 4),
        "t_s": round(margin.t_s, 2),
    }


def pre_impact_lines(plan: Plan) -> list[str]:
    """The margins as an aligned table, one line a point of interest and phase."""
    margins = plan.solved.pre_impact
    if not margins:
        return []
    lines = [
        "  pre-impact (ISO/TS 15066 transient limits; speed, reflected mass at the POI's "
        "closest approach to its limit):",
        f"  {'phase':<10} {'poi':<11} {'region':<10} {'m/s':>6} {'limit':>6} {'kg':>6} "
        f"{'of E_max':>8}",
    ]
    lines += [
        f"  {m.phase:<10} {m.poi:<11} {m.region:<10} {m.speed:6.3f} {m.speed_limit:6.3f} "
        f"{m.reflected_mass:6.2f} {m.ratio:8.1%}"
        for m in margins
    ]
    return lines
