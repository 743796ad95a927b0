"""`tankguard report`: a run's figures (after the thesis's Figs. 9-13) and an HTML page of them.

Torques (Fig. 9). The commanded torque is the recorded TorqueCommand (tau_J_d of the states
when there are no commands: a franka_ros bag). When the run played a plan, the task-based part
tau_TB(t) is the plan's commanded torque at each tick's task time (linear between samples, as
the controller reads it), and the task-free part is what the command holds beyond it, tau_d -
tau_TB, while the tanks were coupled (after a detection the command is the reaction's, neither).
A plan that is not the run's (its content hash differs from the run's STARTED SafetyEvent) is
refused. Joints (Fig. 10): q against the plan's q*. Tanks (Figs. 11-12): energies, bounds and the
safety layer's events. TCP (Fig. 13): o_t_ee's position. A run without a plan or tanks gets the
figures it can have, and notes saying what is missing and why. Pre-impact
(analysis.pre_impact_figure): each point of interest's speed and reflected mass against the
limits of the body regions the task's phases name, when the task is given and names some.
"""

from __future__ import annotations

import html
import json
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from tankguard.analysis import run_figures
from tankguard.analysis.guard_verdict import guard_trace, summarise_guard
from tankguard.analysis.pre_impact_figure import pre_impact_figure, task_names_regions
from tankguard.analysis.run_data import RunData, read_run, row_at
from tankguard.analysis.run_figures import Array, Series
from tankguard.analysis.task_verdict import judge_task
from tankguard.control.energy_budget import plan_content_hash
from tankguard.control.plan import Plan, PlanMismatchError
from tankguard.control.reaction import GuardMode
from tankguard.control.task_schema import Task
from tankguard.protocol.json_record import JsonObject
from tankguard.protocol.messages import SafetyEventKind

__all__ = ["RunPage", "run_plan_hash", "write_run_page"]


@dataclass
class RunPage:
    """What write_run_page wrote: the page, the figures, and the notes on what was left out."""

    index: Path
    figures: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)


def run_plan_hash(run: RunData) -> str | None:
    """The content hash of the plan the run played, from its STARTED event (None without)."""
    started = next((e for e in run.events if e.kind == SafetyEventKind.STARTED), None)
    return None if started is None else started.plan_hash


def _task_time(run: RunData) -> Array:
    """Each state's task time [s]: the controller's own where the tanks recorded it."""
    t = run.task_time_s()
    if run.has_guard:
        seqs = run.states["seq"]
        i = row_at(run.tanks["seq"], seqs)
        known = run.tanks["seq"][i] == seqs
        t = np.where(known, run.tanks["task_time"][i] * 1e-9, t)
    return t


def _commanded(run: RunData) -> Array:
    """The torque commanded at each state [N m] (tau_J_d where no command answered it)."""
    tau: Array = np.array(run.states["tau_j_d"], dtype=np.float64)
    if len(run.commands):
        seqs = run.commands["seq"]
        order = np.argsort(seqs, kind="stable")
        i = row_at(seqs[order], run.states["seq"])
        answered = seqs[order][i] == run.states["seq"]
        tau[answered] = run.commands["tau_d"][order][i][answered]
    return tau


def _coupled_ticks(run: RunData) -> int:
    """How many of the states came before the tanks decoupled (all of them if they never did)."""
    if not run.has_guard:
        return len(run.states)
    decoupled = ~np.isin(run.tanks["mode"], [GuardMode.MONITORING, GuardMode.COUPLED])
    if not decoupled.any():
        return len(run.states)
    first_seq = run.tanks["seq"][np.argmax(decoupled)]
    return int(np.searchsorted(run.states["seq"], first_seq))


def _torque_series(run: RunData, t: Array, plan: Plan | None) -> list[Series]:
    commanded = _commanded(run)
    series = [Series("commanded tau_d", t, commanded, "0.6", width=0.8)]
    if plan is not None:
        n = _coupled_ticks(run)
        joints = range(plan.q.shape[1])
        tb = np.stack([np.interp(t[:n], plan.t_s, plan.tau_command[:, j]) for j in joints], 1)
        series += [
            Series("task-based tau_TB", t[:n], tb, "tab:blue"),
            Series("task-free tau_TF", t[:n], commanded[:n] - tb, "tab:purple"),
        ]
    return series


def _tank_series(run: RunData) -> list[Series]:
    trace = guard_trace(run)
    t = np.asarray(trace.task_time_ns * 1e-9, dtype=np.float64)
    series = [Series("energy", t, trace.energy, "tab:blue")]
    # A monitor-only run without a budget has no bounds (infinite): nothing to draw.
    if np.all(np.isfinite(trace.lower)) and np.all(np.isfinite(trace.upper)):
        series += [
            Series("lower bound", t, trace.lower, "black", width=0.8),
            Series("upper bound", t, trace.upper, "black", width=0.8),
        ]
    return series


def _pre_impact(
    run: RunData, t: Array, plan: Plan | None, task: Task | None, out: Path, notes: list[str]
) -> list[Path]:
    if task is None or not task_names_regions(task):
        notes.append("pre-impact: no task naming body regions, so no limits to draw (--task)")
        return []
    if plan is not None and plan.task_hash != task.content_hash:
        notes.append("pre-impact: the run's plan is of another task than the one given (--task)")
        return []
    return [run_figures.save(pre_impact_figure(run, task, t), out / "pre_impact.png")]


def _figures(
    run: RunData, plan: Plan | None, task: Task | None, out: Path, notes: list[str]
) -> list[Path]:
    t = _task_time(run)
    events = run.events
    paths = []
    if plan is None:
        notes.append(
            "torques: no plan, so the command is not split into task-based and task-free parts"
            " (a plan-playing run: pass --plan)"
        )
    figure = run_figures.joint_figure(
        "Torques per joint (Fig. 9)", "N m", _torque_series(run, t, plan), events
    )
    paths.append(run_figures.save(figure, out / "torques.png"))
    joints = [Series("q measured", t, run.states["q"].astype(np.float64), "tab:blue")]
    if plan is not None:
        # over the run's own span: a run stopped at 6.5 s is not drawn over the plan's 30 s
        planned = Series("q* planned", plan.t_s, plan.q, "black", "--")
        joints.append(planned.until((t[-1] if len(t) else 0.0) + plan.dt_s))
    else:
        notes.append("joints: no plan, so no reference q* beside the measured q")
    figure = run_figures.joint_figure("Joint angles q* and q (Fig. 10)", "rad", joints, events)
    paths.append(run_figures.save(figure, out / "joints.png"))
    if run.has_guard:
        figure = run_figures.joint_figure(
            "Energy tanks (Figs. 11-12)", "J", _tank_series(run), events
        )
        paths.append(run_figures.save(figure, out / "tanks.png"))
    else:
        notes.append(
            "tanks: the run has no TankState (not a guarded or monitor-only run): no tank figure"
        )
    tcp = run.states["o_t_ee"][:, 12:15].astype(np.float64)  # column-major: the translation
    figure = run_figures.xyz_figure("End-effector position (Fig. 13)", t, tcp, events)
    paths.append(run_figures.save(figure, out / "tcp.png"))
    return paths + _pre_impact(run, t, plan, task, out, notes)


def _table(title: str, figures: JsonObject) -> str:
    rows = "".join(
        f"<tr><th>{html.escape(k)}</th><td>{html.escape(json.dumps(v))}</td></tr>"
        for k, v in figures.items()
    )
    return f"<h2>{html.escape(title)}</h2><table>{rows}</table>"


def _page(run: RunData, report: RunPage, tables: list[str]) -> str:
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in report.notes)
    images = "".join(
        f'<figure><img src="{html.escape(p.name)}" alt="{html.escape(p.stem)}"></figure>'
        for p in report.figures
    )
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>tankguard report: {html.escape(run.path.name)}</title>"
        "<style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "th{text-align:left;padding-right:1em}img{max-width:100%}</style></head><body>"
        f"<h1>{html.escape(run.path.name)}</h1>"
        f"<p>{len(run.states)} robot states, {len(run.commands)} commands, "
        f"{len(run.tanks)} tank states, {len(run.events)} safety events.</p>"
        + (f"<h2>Notes</h2><ul>{notes}</ul>" if notes else "")
        + "".join(tables)
        + images
        + "</body></html>"
    )


def _choose_plan(
    run: RunData, plan: Plan | None, candidates: Sequence[Plan], notes: list[str]
) -> Plan | None:
    ran = run_plan_hash(run)
    if plan is not None:
        if ran is not None and ran != plan_content_hash(plan):
            raise PlanMismatchError(
                f"{run.path} ran plan {ran!r}, not the plan given ({plan_content_hash(plan)!r})"
            )
        return plan
    if ran is None:
        return None
    found = next((c for c in candidates if plan_content_hash(c) == ran), None)
    if found is None:
        notes.append(f"the run played plan {ran}, which was not found: pass --plan")
    return found


def write_run_page(
    path: str | os.PathLike[str],
    out: Path,
    *,
    plan: Plan | None = None,
    candidates: Sequence[Plan] = (),
    task: Task | None = None,
    media: Sequence[Path] = (),
) -> RunPage:
    """Read the run at path once and write its figures and index.html into out.

    plan: the plan the run played (PlanMismatchError if the run names another); candidates:
    plans to look in for the one a guarded run names (a run that names none uses none of them);
    task: the run's task, for the pre-impact figure; media: images already made of the run
    (its video), shown first.
    """
    run = read_run(path)
    out.mkdir(parents=True, exist_ok=True)
    report = RunPage(index=out / "index.html")
    plan = _choose_plan(run, plan, candidates, report.notes)
    tables = []
    if len(run.world):
        tables.append(_table("Task", judge_task(run).to_json()))
    else:
        report.notes.append("task: no sim world truth in the run, so no task verdict")
    if run.has_guard:
        tables.append(_table("Safety layer", summarise_guard(guard_trace(run)).to_json()))
    report.figures = [*media, *_figures(run, plan, task, out, report.notes)]
    report.index.write_text(_page(run, report, tables), encoding="utf-8")
    return report
