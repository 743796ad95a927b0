"""The tool subcommands: recover, info, report, plan, calibrate, run, demo and bench.

Each run function imports what it needs when it runs: `info` reads a recording without loading
MuJoCo, pinocchio or CasADi, and adding the parsers loads none of them.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, TypeVar

from tankguard.cli.output import print_figures

if TYPE_CHECKING:
    from tankguard.control.feedforward_learning import LearningLaw
    from tankguard.control.plan import Plan
    from tankguard.control.task_schema import Task
    from tankguard.protocol.json_record import JsonRecord
    from tankguard.workflows.adaptation import IterationFigures
    from tankguard.workflows.battery import RunContext

__all__ = ["add_parsers"]

DEMO_RECORDING = Path("recordings/demo.mcap")
_Parser = TypeVar("_Parser", bound=argparse.ArgumentParser)


def _recover(args: argparse.Namespace) -> int:
    from tankguard.recording import recover

    output: Path = args.output or args.file.with_name(args.file.stem + ".recovered.mcap")
    report = recover(args.file, output)
    print(report)
    return 0


def _info(args: argparse.Namespace) -> int:
    from tankguard.analysis.recording_summary import summarize

    print("\n".join(summarize(args.file).lines()))
    if args.verdict:
        from tankguard.analysis.guard_verdict import guard_trace, summarise_guard
        from tankguard.analysis.run_data import read_run
        from tankguard.analysis.task_verdict import judge_task

        run = read_run(args.file)
        figures = judge_task(run).to_json() if len(run.world) else {"task": "no sim world truth"}
        if run.has_guard:
            figures |= {
                f"tanks_{k}": v for k, v in summarise_guard(guard_trace(run)).to_json().items()
            }
        print_figures(figures)
    return 0


def _task_of(args: argparse.Namespace) -> Task:
    """--task's task, or the shipped one (reachability left to the planner)."""
    from tankguard.control.task_loader import default_task, load_task

    if args.task is None:
        return default_task(check_reachable=False)
    return load_task(args.task, check_reachable=False)


def _cached_plans(task: Task) -> list[Plan]:
    """The task's cached plan, if there is one: where a guarded run's plan is looked for."""
    from tankguard.control.plan import load_plan
    from tankguard.control.plan_cache import cached_plan_path

    cached = cached_plan_path(task)
    return [load_plan(cached)] if cached.is_file() else []


def _report(args: argparse.Namespace) -> int:
    if args.video:
        # MuJoCo takes its OpenGL from MUJOCO_GL when first imported: offscreen, before that.
        os.environ.setdefault("MUJOCO_GL", "egl")
    from tankguard.analysis.run_page import write_run_page
    from tankguard.control.plan import load_plan

    task = _task_of(args)
    plan = None if args.plan is None else load_plan(args.plan)
    candidates = [] if plan is not None else _cached_plans(task)
    media = []
    if args.video:
        from tankguard.workflows.run_video import render_video

        video = render_video(args.file, args.output / "run.gif", task)
        print(
            f"report: rendered {video.path} ({video.frames} frames, {video.width}x{video.height},"
            f" {video.size_bytes / 1e6:.2f} MB in {video.render_s:.1f} s)"
        )
        media.append(video.path)
    report = write_run_page(
        args.file, args.output, plan=plan, candidates=candidates, task=task, media=media
    )
    for note in report.notes:
        print(f"report: {note}")
    print(f"report: wrote {report.index} ({len(report.figures)} figures)")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from tankguard.cli.demo import run_demo

    return run_demo(args.output)


def _add_learning_flags(p: argparse.ArgumentParser) -> None:
    """The learning law's settings (control.feedforward_learning; defaults there)."""
    p.add_argument("--gain", type=float, help="the share of a run's task-free torque learned (0.5)")
    p.add_argument("--cutoff", type=float, help="[Hz] the Q-filter's -3 dB point (2)")
    p.add_argument("--lead", type=float, help="[s] the feedback's lead (0.02)")


def _learning_law(args: argparse.Namespace) -> LearningLaw:
    from tankguard.control.feedforward_learning import LearningLaw

    defaults = LearningLaw()
    return LearningLaw(
        gain=defaults.gain if args.gain is None else args.gain,
        cutoff_hz=defaults.cutoff_hz if args.cutoff is None else args.cutoff,
        lead_s=defaults.lead_s if args.lead is None else args.lead,
    )


def _iteration_line(figures: IterationFigures) -> None:
    margin = figures.min_tank_margin_j
    print(
        f"iteration {figures.iteration}: phase ends within {figures.worst_phase_end_mm:.3f} mm, "
        f"spring {figures.spring_compression_mm:.2f} mm, metabolic {figures.metabolic_cost_j:.1f}"
        f" J, tanks' margin {'-' if margin is None else f'{margin:.4f} J'}, interventions "
        f"{figures.interventions}, task-free torque "
        f"{'-' if figures.feedback_rms_nm is None else f'{figures.feedback_rms_nm:.4f}'} N m RMS",
        file=sys.stderr,
        flush=True,
    )


def _run(args: argparse.Namespace) -> int:
    from tankguard.analysis.guard_verdict import guard_verdict
    from tankguard.workflows import task_run

    config = task_run.TaskRunConfig(
        controller=args.controller,
        task=args.task,
        output=args.output,
        seed=args.seed,
        plan=args.plan,
        budget=args.budget,
    )
    if args.iterations is not None:
        from tankguard.workflows.adaptation import iterate

        runs = iterate(config, args.iterations, _learning_law(args), _iteration_line)
        print_figures({"iterations": [r.to_json() for r in runs]}, args.json)
        return 0 if runs[-1].task_completed else 2
    if config.controller == "guarded":
        report, guard = task_run.run_guarded(config)
        figures = {**report.to_json(), **guard.to_json()}
    else:
        report = task_run.run_task(config)
        figures = report.to_json()
        if config.controller == "monitor":
            figures.update(guard_verdict(config.output).to_json())
    print_figures(figures, args.json)
    return 0 if report.task_completed else 2


def _plan(args: argparse.Namespace) -> int:
    from tankguard.control.task_loader import default_task, load_task
    from tankguard.workflows import planner

    task = default_task() if args.task is None else load_task(args.task)
    outcome = planner.plan_task(task, output=args.output, force=args.force)
    figures = planner.plan_figures(outcome)
    if args.budget is not None or args.human_config is not None:
        from tankguard.control.robot_model import RobotModel
        from tankguard.workflows.demo_human import demo_context

        # The demo's runs on this plan, one context for both (it records beside what it writes).
        beside = args.budget if args.budget is not None else args.human_config
        context = demo_context(task, outcome, RobotModel(), beside.parent / "calibration")
        if args.budget is not None:
            figures["budget"] = str(_calibrated_budget(context, args.budget))
        if args.human_config is not None:
            figures["human_config"] = str(_human_config(context, args.human_config))
    if args.json:
        print_figures({**figures, "pre_impact": planner.pre_impact_figures(outcome.plan)}, True)
    else:
        print_figures(figures)
        print("\n".join(planner.pre_impact_lines(outcome.plan)))
    return 0


def _calibrated_budget(context: RunContext, budget: Path) -> Path:
    """The demo's calibration of the context's plan (three monitor-only runs in one process,
    cached, recorded under context.out), its budget copied to budget."""
    import shutil

    from tankguard.workflows.demo_human import demo_calibration

    calibration = demo_calibration(context, context.out)
    budget.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(calibration.budget_path, budget)
    return budget


def _human_config(context: RunContext, path: Path) -> Path:
    """A robot-server TOML whose sim has the demo's chest in the arm's path, placed for the
    plan: the services then meet it as `tankguard demo`'s collision run does."""
    from tankguard.protocol.toml_config import dump_toml
    from tankguard.workflows.demo_human import demo_human_sim_table

    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dump_toml({"robot_server.sim": demo_human_sim_table(context)}))
    return path


def _adapt(args: argparse.Namespace) -> int:
    from tankguard.control.plan_cache import cached_plan_path
    from tankguard.control.task_loader import default_task, load_task
    from tankguard.workflows.adaptation import adapt_plan

    task = default_task() if args.task is None else load_task(args.task)
    plan_path = args.plan if args.plan is not None else cached_plan_path(task)
    figures: dict[str, object] = {}
    if args.budget is not None:  # first: a run that cannot teach is refused before any file
        from tankguard.analysis.calibration import adapt_budget
        from tankguard.control.energy_budget import load_budget, save_budget
        from tankguard.control.plan import load_plan

        plan = load_plan(plan_path, task_hash=task.content_hash)
        budget = adapt_budget(load_budget(args.budget), args.runs, plan)
        save_budget(budget, args.output / "budget.npz")
        figures["budget"] = str(args.output / "budget.npz")
        figures["budget_runs"] = budget.metadata["runs"]
        figures["budget_max_spread_j"] = budget.metadata["max_spread_j"]
    adapted = adapt_plan(args.runs, plan_path, task, _learning_law(args), args.output / "plan.npz")
    print_figures({**adapted.to_json(), **figures}, args.json)
    return 0


def _calibrate(args: argparse.Namespace) -> int:
    from tankguard.analysis.calibration import calibrate
    from tankguard.control.energy_budget import (
        DEFAULT_MARGIN_J,
        DEFAULT_SPREAD_WINDOW_S,
        save_budget,
    )
    from tankguard.control.plan import load_plan
    from tankguard.control.plan_cache import cached_plan_path
    from tankguard.control.task_loader import default_task, load_task

    task = default_task() if args.task is None else load_task(args.task)
    plan_path = args.plan if args.plan is not None else cached_plan_path(task)
    plan = load_plan(plan_path, task_hash=task.content_hash)
    window = DEFAULT_SPREAD_WINDOW_S if args.spread_window is None else args.spread_window
    budget = calibrate(
        args.runs,
        plan,
        initial_energy=task.controller.e_tf,
        margin=DEFAULT_MARGIN_J if args.margin is None else args.margin,
        spread_factor=1.0 if args.spread_factor is None else args.spread_factor,
        spread_window_s=None if window == 0 else window,
    )
    save_budget(budget, args.output)
    print(f"calibrate: wrote {args.output} from {len(args.runs)} run(s): {budget.metadata}")
    return 0


def _certs(args: argparse.Namespace) -> int:
    from tankguard.protocol.certificates import create_certificates

    for file in create_certificates(args.directory, renew=args.renew):
        print(file)
    return 0


def _bench(args: argparse.Namespace) -> int:
    from tankguard.bench import (
        controller,
        controller_kill,
        fci_wire,
        loop,
        recorder,
        service_start,
        tick_cost,
    )
    from tankguard.bench import plan as plan_bench
    from tankguard.bench import pre_impact as pre_impact_bench
    from tankguard.bench import report as report_bench

    benches: dict[str, Callable[[], JsonRecord]] = {
        "loop": lambda: loop.run(realtime_seconds=args.realtime_seconds),
        "recorder": recorder.run,
        "controller": controller.run,
        "plan": lambda: plan_bench.run(with_runs=not args.solve_only),
        "pre-impact": pre_impact_bench.run,
        "report": report_bench.run,
        "start": service_start.run,
        "kill": controller_kill.run,
        "tick": lambda: tick_cost.run(mode=args.mode),
        "fci-wire": fci_wire.run,
    }
    print_figures(benches[args.which]().to_json(), args.json)
    return 0


def add_parsers(sub: argparse._SubParsersAction[_Parser]) -> None:
    """Add the tool subcommands to the CLI's subparsers."""
    p = sub.add_parser("recover", help="rebuild a valid MCAP from a truncated one")
    p.add_argument("file", type=Path)
    p.add_argument("--output", "-o", type=Path, help="default: FILE.recovered.mcap")
    p.set_defaults(run=_recover)

    p = sub.add_parser("info", help="what a recording holds")
    p.add_argument("file", type=Path)
    p.add_argument("--verdict", action="store_true", help="also the task's and the tanks' verdicts")
    p.set_defaults(run=_info)

    p = sub.add_parser(
        "report", help="a run's figures (thesis Figs. 9-13, pre-impact) and an HTML page"
    )
    p.add_argument("file", type=Path, help="a recording (MCAP)")
    p.add_argument("--output", "-o", type=Path, required=True, help="the report's directory")
    p.add_argument("--plan", type=Path, help="the plan the run played (default: the cached one)")
    p.add_argument(
        "--task",
        type=Path,
        help="the run's task file: its cached plan, its phases' body regions (default: shipped)",
    )
    p.add_argument(
        "--video", action="store_true", help="also the run rendered by MuJoCo offscreen (GIF)"
    )
    p.set_defaults(run=_report)

    p = sub.add_parser("demo", help="the peg-in-hole task end to end, then what was recorded")
    p.add_argument("--output", "-o", type=Path, default=DEMO_RECORDING)
    p.set_defaults(run=_demo)

    p = sub.add_parser("plan", help="the task-based optimisation of a task (cached)")
    p.add_argument("task", type=Path, nargs="?", help="task file (default: the shipped one)")
    p.add_argument("--output", "-o", type=Path, help="also write the plan here (.npz)")
    p.add_argument("--force", action="store_true", help="plan again even if cached")
    p.add_argument(
        "--budget",
        type=Path,
        metavar="FILE",
        help="also calibrate the tanks as the demo does and write their budget here",
    )
    p.add_argument(
        "--human-config",
        type=Path,
        metavar="FILE",
        help="also write a robot-server TOML with the demo's chest placed for the plan",
    )
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_plan)

    p = sub.add_parser("run", help="run a task end to end over the services and judge it")
    p.add_argument("--controller", default="baseline", help="the task law (default: baseline)")
    p.add_argument("--task", type=Path, help="task file (default: the shipped peg-in-hole)")
    p.add_argument("--output", "-o", type=Path, default=Path("recordings/task.mcap"))
    p.add_argument("--seed", type=int, default=0, help="the sim's noise seed")
    p.add_argument("--plan", type=Path, help="guarded, monitor: the plan file")
    p.add_argument("--budget", type=Path, help="guarded, monitor: the energy budget file")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument(
        "--iterations",
        type=int,
        help="plan, monitor, guarded: run, learn the feed-forward from the run, run again, N times",
    )
    _add_learning_flags(p)
    p.set_defaults(run=_run)

    p = sub.add_parser("adapt", help="the plan's feed-forward learned from completed runs of it")
    p.add_argument("runs", type=Path, nargs="+", help="recordings of completed runs of the plan")
    p.add_argument("--plan", type=Path, help="the plan the runs ran (default: the cached one)")
    p.add_argument("--task", type=Path, help="task file (default: the shipped peg-in-hole)")
    p.add_argument(
        "--budget", type=Path, help="also this budget of the plan, with the runs added to it"
    )
    p.add_argument(
        "--output", "-o", type=Path, required=True, help="the directory: plan.npz (budget.npz)"
    )
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    _add_learning_flags(p)
    p.set_defaults(run=_adapt)

    p = sub.add_parser("calibrate", help="the energy budget of a plan from completed runs of it")
    p.add_argument("runs", type=Path, nargs="+", help="recordings of monitor (or guarded) runs")
    p.add_argument("--plan", type=Path, help="the plan the runs ran (default: the cached one)")
    p.add_argument("--task", type=Path, help="task file (default: the shipped peg-in-hole)")
    p.add_argument("--output", "-o", type=Path, required=True, help="the budget file to write")
    # defaults: control.energy_budget's (importing it here would load pinocchio)
    p.add_argument("--margin", type=float, help="bounds beyond the runs' spread [J] (0.1)")
    p.add_argument(
        "--spread-factor", type=float, help="the runs' spread counts this many times (1)"
    )
    p.add_argument(
        "--spread-window",
        type=float,
        help="[s] the spread at t is the largest within this window (0.5); 0: over the task",
    )
    p.set_defaults(run=_calibrate)

    p = sub.add_parser("certs", help="a development CA and one certificate per service (mTLS)")
    p.add_argument("directory", type=Path, help="where the PEM files go (created)")
    p.add_argument(
        "--renew", action="store_true", help="issue new service certificates from the same CA"
    )
    p.set_defaults(run=_certs)

    p = sub.add_parser("bench", help="benchmarks that print their figures")
    p.add_argument(
        "which",
        choices=[
            "loop",
            "recorder",
            "controller",
            "plan",
            "pre-impact",
            "report",
            "start",
            "kill",
            "tick",
            "fci-wire",
        ],
    )
    p.add_argument(
        "--mode", choices=["lockstep", "realtime"], default="lockstep", help="tick: the mode"
    )
    p.add_argument("--solve-only", action="store_true", help="plan: no task runs")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--realtime-seconds", type=float, default=60.0, help="loop: real-time run")
    p.set_defaults(run=_bench)
