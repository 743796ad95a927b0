"""The tool subcommands: recover, info, demo and bench."""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from tankguard.analysis.summary import summarize
from tankguard.bench import loop, recorder
from tankguard.recording import recover
from tankguard.services import task_run

__all__ = ["add_parsers"]

DEMO_RECORDING = Path("recordings/demo.mcap")


def _print_figures(figures: Mapping[str, object], as_json: bool) -> None:
    """One JSON object, or one aligned `name: value` line each."""
    if as_json:
        print(json.dumps(figures))
        return
    width = max(map(len, figures), default=0)
    for key, value in figures.items():
        print(f"  {key:>{width}}: {value}")


def _recover(args: argparse.Namespace) -> int:
    output: Path = args.output or args.file.with_name(args.file.stem + ".recovered.mcap")
    report = recover(args.file, output)
    print(report)
    return 0


def _info(args: argparse.Namespace) -> int:
    print("\n".join(summarize(args.file).lines()))
    return 0


def _demo(args: argparse.Namespace) -> int:
    print(
        "demo: the peg-in-hole task of the thesis (Fig. 7) with the fixed-stiffness baseline: "
        "robot-server, controller and recorder as processes, lock-step over zenoh on loopback, "
        "30 s of robot time",
        flush=True,
    )
    report = task_run.run_task(task_run.TaskRunConfig(output=args.output))
    print("\n".join(summarize(args.output).lines()))
    print("task:")
    _print_figures(report.as_dict(), as_json=False)
    return 0 if report.task_completed else 2


def _run(args: argparse.Namespace) -> int:
    config = task_run.TaskRunConfig(
        controller=args.controller, task=args.task, output=args.output, seed=args.seed
    )
    report = task_run.run_task(config)
    _print_figures(report.as_dict(), args.json)
    return 0 if report.task_completed else 2


def _bench(args: argparse.Namespace) -> int:
    figures: dict[str, Any] = (
        loop.run(realtime_seconds=args.realtime_seconds)
        if args.which == "loop"
        else recorder.run()
    )
    _print_figures(figures, args.json)
    return 0


def add_parsers(sub: Any) -> None:
    """Add the tool subcommands to the CLI's subparsers."""
    p = sub.add_parser("recover", help="rebuild a valid MCAP from a truncated one")
    p.add_argument("file", type=Path)
    p.add_argument("--output", "-o", type=Path, help="default: FILE.recovered.mcap")
    p.set_defaults(run=_recover)

    p = sub.add_parser("info", help="what a recording holds")
    p.add_argument("file", type=Path)
    p.set_defaults(run=_info)

    p = sub.add_parser("demo", help="the peg-in-hole task end to end, then what was recorded")
    p.add_argument("--output", "-o", type=Path, default=DEMO_RECORDING)
    p.set_defaults(run=_demo)

    p = sub.add_parser("run", help="run a task end to end over the services and judge it")
    p.add_argument("--controller", default="baseline", help="the task law (default: baseline)")
    p.add_argument("--task", type=Path, help="task file (default: the shipped peg-in-hole)")
    p.add_argument("--output", "-o", type=Path, default=Path("recordings/task.mcap"))
    p.add_argument("--seed", type=int, default=0, help="the sim's noise seed")
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(run=_run)

    p = sub.add_parser("bench", help="benchmarks that print their figures")
    p.add_argument("which", choices=["loop", "recorder"])
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.add_argument("--realtime-seconds", type=float, default=60.0, help="loop: real-time run")
    p.set_defaults(run=_bench)
