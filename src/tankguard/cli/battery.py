"""`tankguard experiment BATTERY`, `tankguard compare DIR`, `tankguard sweep DIR`, `tankguard
misses DIR`: run a battery, print its comparison or the tanks' misses (a table, or JSON)."""

from __future__ import annotations

import argparse
import contextlib
import json
from collections import Counter

from rich.table import Table

from tankguard.analysis.battery.comparison import load_battery_runs, report_battery, sweep_dir
from tankguard.analysis.battery.harder_runs import HarderRun, harder_runs
from tankguard.analysis.battery.index import FIGURES_DIR
from tankguard.analysis.battery.miss_analysis import LATE_MS, MissAnalysis, miss_analysis
from tankguard.analysis.battery.miss_figure import write_miss_figure
from tankguard.analysis.battery.results import BatteryReport
from tankguard.analysis.battery.statistics import percent_with_interval
from tankguard.cli.output import print_table
from tankguard.workflows.battery import KeepRecordings, run_battery
from tankguard.workflows.run_pool import dask_pool

__all__ = ["compare_dir", "experiment", "misses", "print_battery", "sweep"]


def _number(value: float | None) -> str:
    return "–" if value is None else f"{value:.1f}"


def print_battery(report: BatteryReport, as_json: bool) -> None:
    """The battery's comparison: one JSON object, or its table, its refusals and its page."""
    if as_json:
        print(json.dumps(report.to_json(), indent=1))
        return
    result = report.comparison
    view = Table()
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
    print_table(
        view,
        title=f"detectors on battery {result.battery}",
        note="rates with their 95 % Wilson interval in brackets; false alarms: the judged "
        "nominal runs' alarm episodes, and per hour of them; peak: the body's force (its "
        "spring's K x), before the probe",
    )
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
            adapted_budget=args.adapted_budget,
        )
    print_battery(result, args.json)
    return 0


def compare_dir(args: argparse.Namespace) -> int:
    print_battery(report_battery(args.dir), args.json)
    return 0


def sweep(args: argparse.Namespace) -> int:
    print(json.dumps(sweep_dir(args.dir).to_json(), indent=1))
    return 0


def _print_misses(analysis: MissAnalysis) -> None:
    view = Table()
    columns = ("collision", "region", "phase", "part", "tanks ms", "energy mJ", "speed mm/s")
    for column in (*columns, "excess mJ", "contact ms", "force N", "causes"):
        view.add_column(column)
    for row in analysis.flagged:
        view.add_row(
            row.name,
            row.region,
            row.phase or "–",
            "clamped" if row.constrained else "free",
            "early alarm"
            if row.early_alarm
            else "missed"
            if row.latency_ms is None
            else f"{row.latency_ms:.0f}",
            f"{row.energy_mj:.3g}",
            f"{row.tcp_speed_mm_s:.1f}",
            f"{row.tank_excess_mj:.3g}",
            f"{row.contact_ms:.0f}",
            f"{row.peak_force_n:.1f}",
            ", ".join(row.causes) or "the bound",
        )
    print_table(
        view,
        title=f"{analysis.detector}: misses and late detections (> {LATE_MS:.0f} ms) on battery "
        f"{analysis.battery}",
        note="energy: to the body over the detection window; speed: the TCP's before the "
        "contact; excess: the nearest tank past its bounds (negative: inside); force: K x",
    )
    print(
        f"{analysis.collisions} collisions touched: {analysis.in_time} detected within "
        f"{LATE_MS:.0f} ms, {analysis.late} late, {analysis.missed} missed; "
        f"{analysis.invisible} of the {analysis.late + analysis.missed} invisible to any energy "
        "detector (a still arm and a touch below the floor)"
    )


def _print_harder(harder: tuple[HarderRun, ...], guarded: int) -> None:
    view = Table()
    columns = ("collision", "part", "blind N", "guarded N", "peak ms", "detected ms")
    for column in (*columns, "compliant ms", "when"):
        view.add_column(column)
    for row in harder:
        view.add_row(
            row.name,
            "clamped" if row.constrained else "free",
            f"{row.blind_force_n:.1f}",
            f"{row.guarded_force_n:.1f}",
            f"{row.peak_ms:.0f}",
            _number(row.detected_ms),
            _number(row.compliant_ms),
            row.when,
        )
    print_table(
        view,
        title="guarded runs that pressed harder than their blind run",
        note="force: the body's peak (K x) before the probe; ms: after the contact's onset; "
        "when: the reaction's mode at the guarded peak",
    )
    counts = Counter(row.when for row in harder)
    print(
        f"{len(harder)} of {guarded} guarded runs with contact pressed harder than blind: "
        + (", ".join(f"{n} {when}" for when, n in counts.most_common()) or "none")
    )


def misses(args: argparse.Namespace) -> int:
    runs = load_battery_runs(args.dir)
    analysis = miss_analysis(runs, args.detector)
    harder = harder_runs(runs)
    figure = write_miss_figure(analysis, args.dir / FIGURES_DIR / "misses.png")
    if args.json:
        record = {**analysis.to_json(), "harder": [row.to_json() for row in harder]}
        print(json.dumps(record, indent=1))
        return 0
    _print_misses(analysis)
    _print_harder(harder, sum(run.onset_ns is not None for run, _, _ in runs.guarded))
    if figure is not None:
        print(f"figure: {figure}")
    return 0
