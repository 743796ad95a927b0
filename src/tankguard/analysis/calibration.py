"""`tankguard calibrate`: the energy budget of a plan from completed runs of it (eq. 31).

A calibration run is a run of the plan under the monitor-only law (or a guarded run the safety
layer never stopped) whose task was completed: its TankState messages hold the power the
tank-routed command drew, tick by tick, and its first SafetyEvent names the plan and task it
ran. A run of another plan, an incomplete run, a run in which the tanks saw a collision (or
reacted to one) and a run with a reflex are refused, so that a collision can never widen a
budget. adapt_budget adds completed runs to a budget one by one (control.energy_budget's
adapted_budget), as the guarded runs of a plan come in.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from tankguard.analysis.guard_verdict import read_guard_trace
from tankguard.analysis.nominal_run import why_not_nominal
from tankguard.analysis.task_verdict import task_verdict
from tankguard.control.energy_budget import (
    DEFAULT_MARGIN_J,
    DEFAULT_SPREAD_WINDOW_S,
    CalibrationError,
    CalibrationRun,
    EnergyBudget,
    adapted_budget,
    build_budget,
    plan_content_hash,
)
from tankguard.control.plan import Plan
from tankguard.protocol.messages import SafetyEventKind

__all__ = ["adapt_budget", "calibrate", "calibration_run"]


def calibration_run(path: str | os.PathLike[str], plan: Plan) -> CalibrationRun:
    """The drawn power of one recorded run of plan; CalibrationError naming why it cannot be."""
    trace = read_guard_trace(path)
    if not len(trace.task_time_ns):
        raise CalibrationError(
            f"{path} has no TankState: record a run with the 'monitor' or 'guarded' law"
        )
    started = next((e for e in trace.events if e.kind == SafetyEventKind.STARTED), None)
    if started is None:
        raise CalibrationError(f"{path} has no STARTED SafetyEvent: which plan ran is unknown")
    expected = plan_content_hash(plan)
    if started.plan_hash != expected or started.task_hash != plan.task_hash:
        raise CalibrationError(
            f"{path} ran plan {started.plan_hash!r} of task {started.task_hash!r}, not this plan "
            f"({expected!r} of task {plan.task_hash!r})"
        )
    reason = why_not_nominal(trace.events, task_verdict(path))
    if reason is not None:
        raise CalibrationError(f"{path}: {reason}; it cannot calibrate")
    return CalibrationRun(trace.task_time_ns, trace.drawn_power)


def adapt_budget(budget: EnergyBudget, runs: Sequence[Path], plan: Plan) -> EnergyBudget:
    """budget with the completed runs of plan added one by one (each refused by name as
    calibration_run refuses it, and a run of another plan than the budget's)."""
    for path in runs:
        budget = adapted_budget(budget, calibration_run(path, plan), plan, path.name)
    return budget


def calibrate(
    runs: Sequence[Path],
    plan: Plan,
    *,
    initial_energy: float,
    margin: float = DEFAULT_MARGIN_J,
    spread_factor: float = 1.0,
    spread_window_s: float | None = DEFAULT_SPREAD_WINDOW_S,
) -> EnergyBudget:
    """The budget of plan from recorded runs of it (control.energy_budget: how it is made)."""
    return build_budget(
        [calibration_run(path, plan) for path in runs],
        plan,
        initial_energy=initial_energy,
        margin=margin,
        spread_factor=spread_factor,
        spread_window_s=spread_window_s,
        metadata={"recordings": [path.name for path in runs]},
    )
