"""`tankguard experiment BATTERY`, `tankguard compare DIR`, `tankguard sweep DIR`: run a battery,
print its comparison (a table, or JSON)."""

from __future__ import annotations

import argparse
import contextlib
import json

from rich.console import Console
from rich.table import Table

from tankguard.analysis.battery.comparison import report_battery, sweep_dir
from tankguard.analysis.battery.results import BatteryReport
from tankguard.analysis.battery.statistics import percent_with_interval
from tankguard.workflows.battery import KeepRecordings, run_battery
from tankguard.workflows.run_pool import dask_pool

__all__ = ["compare_dir", "experiment", "print_battery", "sweep"]


def _number(value: float | None) -> str:
    return "–" if value is None else f"{value:.1f}"


def print_battery(report: BatteryReport, as_json: bool) -> None:
    """The battery's comparison: one JSON object, or its table, its refusals and its page."""
    if as_json:
        print(json.dumps(report.to_json(), indent=1))
        return
    result = report.comparison
    view = Table(
        title=f"detectors on battery {result.battery}",
        caption="rates with their 95 % Wilson interval in brackets; false alarms: the judged "
        "nominal runs' alarm episodes, and per hour of them",
    )
    columns = ("detector", "detected", "median ms", "p90 ms", "max ms", "false pos.")
    for column in (*columns, "false alarms", "median peak N"):
        view.add_column(column)
    for name, row in result.detectors.items():
        delay = row.detection_delay_ms
        view.add_row(
            name,
            percent_with_interval(row.detection_rate, row.detection_rate_ci),
            _number(row.median_latency_ms),
            _number(None if delay is None else delay.p90),
            _number(row.max_latency_ms),
            f"{row.false_positives}/{row.nominal_runs}, "
            + percent_with_interval(row.false_positive_rate, row.false_positive_rate_ci),
            f"{row.false_alarms}, {_number(row.false_alarms_per_hour)}/h",
            _number(row.median_peak_force_n),
        )
    Console().print(view)
    for refusal in result.refused_scenarios:
        print(f"refused: {refusal.name}: {refusal.reason}")
    for failure in result.failed_runs:
        print(f"failed: {failure.name}: {failure.reason}")
    print(f"figures and table: {report.page}")


def experiment(args: argparse.Namespace) -> int:
    generate = (
        () if args.generate is None else ({"count": args.generate, "seed": args.generate_seed},)
    )
    with contextlib.ExitStack() as stack:
        pool = None
        if args.workers is not None or args.scheduler is not None:
            pool = stack.enter_context(dask_pool(args.scheduler, args.workers or 2))
        result = run_battery(
            args.battery,
            args.output,
            progress=not args.json,
            services=args.services,
            generate=generate,
            pool=pool,
            profile=args.profile,
            keep=KeepRecordings(args.keep_recordings),
        )
    print_battery(result, args.json)
    return 0


def compare_dir(args: argparse.Namespace) -> int:
    print_battery(report_battery(args.dir), args.json)
    return 0


def sweep(args: argparse.Namespace) -> int:
    print(json.dumps(sweep_dir(args.dir).to_json(), indent=1))
    return 0
