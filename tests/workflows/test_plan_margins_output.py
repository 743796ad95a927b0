"""What `tankguard plan` says of a plan's pre-impact margins (the double pendulum: seconds)."""

from __future__ import annotations

import json
from pathlib import Path

from tankguard.control.planning.double_pendulum import double_pendulum_problem
from tankguard.control.planning.optimiser import optimise
from tankguard.protocol.body_regions import BodyRegion
from tankguard.workflows.planner import (
    PlanOutcome,
    plan_figures,
    pre_impact_figures,
    pre_impact_lines,
)


def test_the_margins_are_told_per_point_and_phase_and_the_closest_in_a_line() -> None:
    plan = optimise(double_pendulum_problem(regions=(BodyRegion.FACE,)))
    figures = plan_figures(PlanOutcome(plan, Path("plan.npz"), cached=False))
    closest = max(plan.solved.pre_impact, key=lambda m: m.ratio)
    assert figures["pre_impact_closest"] == (
        f"{closest.phase}: the tip against a face, {closest.speed:.3f} of "
        f"{closest.speed_limit:.3f} m/s ({closest.ratio:.1%} of its energy limit)"
    )
    rows = pre_impact_figures(plan)
    assert [(r["phase"], r["poi"], r["region"]) for r in rows] == [
        ("phase0", "tip", "face"),
        ("phase1", "tip", "face"),
    ]
    json.dumps(rows)  # JSON as it is printed
    lines = pre_impact_lines(plan)
    assert len(lines) == 2 + len(rows)
    assert lines[2].split()[:3] == ["phase0", "tip", "face"]


def test_a_plan_whose_phases_name_no_region_says_so() -> None:
    plan = optimise(double_pendulum_problem())
    figures = plan_figures(PlanOutcome(plan, Path("plan.npz"), cached=False))
    assert figures["pre_impact_closest"] == "no phase names a body region"
    assert pre_impact_figures(plan) == []
    assert pre_impact_lines(plan) == []
