"""`tankguard profile`: the robot's estimate at rest and along the task, per mismatch profile."""

from __future__ import annotations

import argparse
import dataclasses

from tankguard.cli.output import print_figures
from tankguard.control.plan import load_plan
from tankguard.control.task_loader import default_task
from tankguard.protocol.json_record import JsonObject
from tankguard.sim_robot.config import profile_named
from tankguard.workflows.model_error import REST_POSES, rest_wrench, task_estimate_error
from tankguard.workflows.planner import plan_task

__all__ = ["profile"]


def profile(args: argparse.Namespace) -> int:
    """Each named profile's rest wrenches in REST_POSES, then (unless --rest-only) its
    estimate's error along the nominal task, recorded under --output."""
    task = plan = None
    if not args.rest_only:
        task = default_task()
        plan = load_plan(plan_task(task).path, task_hash=task.content_hash)
        args.output.mkdir(parents=True, exist_ok=True)
    figures: JsonObject = {}
    for name in args.profiles:
        mismatch = dataclasses.replace(profile_named(name), robot_seed=args.robot_seed)
        rest = [rest_wrench(mismatch, pose, seed=args.seed) for pose in REST_POSES]
        entry: JsonObject = {"rest": [r.to_json() for r in rest]}
        if not args.json:
            print(f"{name} (robot seed {args.robot_seed}), at rest:")
            for r in rest:
                force = ", ".join(f"{f:+.2f}" for f in r.force)
                print(
                    f"  {r.pose:>12}: |F| {r.force_norm:5.2f} N ({force})"
                    f"  |M| {r.torque_norm:4.2f} N m"
                )
        if task is not None and plan is not None:
            error = task_estimate_error(
                mismatch, task, plan, args.output / f"{name}.mcap", seed=args.seed
            )
            entry["task"] = error.to_json()
            if not args.json:
                print(f"{name}, along the nominal task:")
                print_figures(error.to_json())
        figures[name] = entry
    if args.json:
        print_figures(figures, as_json=True)
    return 0
