"""A battery directory's comparison, from its index and its MCAPs: the detector table, each
collision's row and guarded outcome, each detector's ROC (`tankguard compare`, `sweep`)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tankguard.analysis.battery.detector_study import RunSignals, read_signals
from tankguard.analysis.battery.detector_table import (
    CollisionResult,
    SweepCurves,
    detector_rows,
    per_collision,
    sweep,
    table,
    tune,
)
from tankguard.analysis.battery.figures import write_battery_figures, write_battery_page
from tankguard.analysis.battery.index import (
    BUDGET_FILE,
    FIGURES_DIR,
    BatteryDirError,
    BodyPart,
    FailedRun,
    RefusedScenario,
    read_index,
)
from tankguard.analysis.battery.probe import ProbeRamp, force_to_move
from tankguard.analysis.battery.results import (
    BatteryReport,
    CollisionRow,
    Comparison,
    GuardedOutcome,
    TankHalfWidth,
)
from tankguard.analysis.battery.signals_file import load_signals
from tankguard.control.energy_budget import EnergyBudget, load_budget
from tankguard.control.robot_model import RobotModel

__all__ = [
    "BatteryRuns",
    "collision_outcome",
    "collision_row",
    "compare",
    "live_alarms",
    "load_battery_runs",
    "probe_start_ns",
    "report_battery",
    "sweep_dir",
]


def probe_start_ns(run: RunSignals, probe: ProbeRamp | None) -> float:
    """[ns] when the probe's push begins on the run's clock (inf without a probe)."""
    if probe is None or not run.time_ns.size:
        return math.inf
    return float(run.time_ns[0]) + probe.start_s * 1e9


def collision_outcome(run: RunSignals, part: BodyPart, probe: ProbeRamp | None) -> GuardedOutcome:
    """The physical outcome of a guarded collision run (sim truth, evaluation only).

    The collision's forces are those before the probe begins: the probe's push, by design,
    drives the compliant arm, back into the part too, and its contact is reported apart."""
    stiffness = part.stiffness
    probe_at = probe_start_ns(run, probe)
    collision = run.body.peaks(stiffness, end_ns=probe_at)
    energy = None
    if run.body.time_ns.size:
        until = run.compliant_ns if run.compliant_ns is not None else run.body.time_ns[-1]
        energy = run.body.energy_until(min(until, probe_at))
    onset = run.onset_ns
    return GuardedOutcome(
        onset_s=None if onset is None else onset * 1e-9,
        peak_force_n=collision.body_force_n,
        contact_force_n=collision.contact_force_n,
        force_limit_n=part.force_limit_n,
        within_limit=collision.body_force_n <= part.force_limit_n,
        energy_before_compliant_j=None if energy is None else round(energy, 4),
        time_to_compliance_ms=None
        if onset is None or run.compliant_ns is None
        else round((run.compliant_ns - onset) * 1e-6, 1),
        force_to_move_n=None if probe is None else force_to_move(run, probe),
        probe_max_n=None if probe is None else probe.max_force_n,
        probe_contact_force_n=None
        if probe is None
        else run.body.peaks(stiffness, start_ns=probe_at).contact_force_n,
        tank_detected_live=run.detected_ns is not None,
        # Before the probe: pushing the arm hard enough trips the robot's reflex by design.
        fci_reflex=bool(run.fci_collision[run.time_ns < probe_at].any()),
        name=part.name,
    )


def live_alarms(run: RunSignals) -> dict[str, int | None]:
    """[ns] what was raised live, as recorded: the controller's detection (its SafetyEvent) and
    the robot's own collision flags (its reflex, at the task's thresholds)."""
    flagged = np.flatnonzero(run.fci_collision)
    return {
        "tank": run.detected_ns,
        "robot_reflex": int(run.time_ns[flagged[0]]) if flagged.size else None,
    }


@dataclass(frozen=True)
class BatteryRuns:
    """A battery directory's runs, read back: each collision's blind and guarded run with its
    scenario and probe, and the live tanks' budget."""

    name: str
    training: list[RunSignals]
    judged: list[RunSignals]
    blind: list[tuple[RunSignals, BodyPart]]
    guarded: list[tuple[RunSignals, BodyPart, ProbeRamp | None]]
    budget: EnergyBudget
    refused: tuple[RefusedScenario, ...]
    failed: tuple[FailedRun, ...]


def load_battery_runs(out: Path) -> BatteryRuns:
    """A battery directory's runs (their signals files, or their MCAPs where an older index
    has no signals) and budget; BatteryDirError or SignalsFileError naming what is wrong."""
    index = read_index(out)
    budget = load_budget(out / BUDGET_FILE)
    model = RobotModel()
    training, judged = [], []
    blind: list[tuple[RunSignals, BodyPart]] = []
    guarded: list[tuple[RunSignals, BodyPart, ProbeRamp | None]] = []
    for entry in index.runs:
        if entry.signals is not None:
            run = load_signals(out / entry.signals)
        else:
            assert entry.mcap is not None  # the index holds one or the other
            run = read_signals(out / entry.mcap, model)
        if entry.kind == "training":
            training.append(run)
        elif entry.kind == "nominal":
            judged.append(run)
        elif entry.kind == "blind":
            blind.append((run, entry.part))
        else:
            guarded.append((run, entry.part, entry.probe))
    if not training:
        raise BatteryDirError(
            f"{out}: no training runs (an index of an older tankguard?): run "
            "`tankguard experiment` into it again"
        )
    return BatteryRuns(
        index.battery, training, judged, blind, guarded, budget, index.refused, index.failed
    )


def collision_row(
    run: RunSignals, part: BodyPart, results: Mapping[str, CollisionResult]
) -> CollisionRow:
    """A blind collision run's row: each detector's latency, the peak forces (the body's against
    its limit)."""
    peaks = run.body.peaks(part.stiffness)
    return CollisionRow(
        name=part.name,
        region=part.region,
        phase=part.phase,
        constrained=part.constrained,
        latency_ms={name: r.latency_ms for name, r in results.items()},
        early_alarm={name: r.early for name, r in results.items()},
        peak_force_n=peaks.body_force_n,
        contact_force_n=peaks.contact_force_n,
        force_limit_n=part.force_limit_n,
    )


def compare(out: Path) -> Comparison:
    """The detector table of a battery directory, recomputed offline from its MCAPs.

    median_peak_force_n: the tanks', from the guarded runs (they react); the others', from the
    blind runs, where only the robot's own reflex (at the task's thresholds) reacts."""
    return _comparison(load_battery_runs(out))


def report_battery(out: Path) -> BatteryReport:
    """compare's table, and its figures and page in out/FIGURES_DIR."""
    runs = load_battery_runs(out)
    result = _comparison(runs)
    figures = out / FIGURES_DIR
    paths = write_battery_figures(result, _sweep_runs(runs), figures)
    return BatteryReport(result, page=write_battery_page(result, paths, figures))


def _comparison(runs: BatteryRuns) -> Comparison:
    half_width = 0.5 * (runs.budget.upper - runs.budget.lower)
    blind = [run for run, _ in runs.blind]
    detectors = detector_rows(tune(runs.training))
    rows = table(detectors, runs.judged, blind)
    collision_runs = tuple(
        collision_row(run, part, results)
        for (run, part), results in zip(runs.blind, per_collision(detectors, blind), strict=True)
    )
    outcomes = tuple(collision_outcome(run, part, probe) for run, part, probe in runs.guarded)
    peak_blind = (
        float(np.median([c.peak_force_n for c in collision_runs])) if collision_runs else None
    )
    peak_guarded = float(np.median([o.peak_force_n for o in outcomes])) if outcomes else None
    return Comparison(
        battery=runs.name,
        nominal_training=len(runs.training),
        nominal_judged=len(runs.judged),
        collisions=len(blind),
        collisions_without_contact=sum(run.onset_ns is None for run in blind),
        refused_scenarios=runs.refused,
        tank_half_width_j=TankHalfWidth(
            min=tuple(round(float(x), 4) for x in half_width.min(axis=0)),
            max=tuple(round(float(x), 4) for x in half_width.max(axis=0)),
        ),
        detectors={
            name: dataclasses.replace(
                row, median_peak_force_n=peak_guarded if name == "tank" else peak_blind
            )
            for name, row in rows.items()
        },
        collision_runs=collision_runs,
        guarded_outcomes=outcomes,
        failed_runs=runs.failed,
    )


def sweep_dir(out: Path) -> SweepCurves:
    """Each detector's ROC over a battery directory."""
    return _sweep_runs(load_battery_runs(out))


def _sweep_runs(runs: BatteryRuns) -> SweepCurves:
    blind = [run for run, _ in runs.blind]
    return sweep(tune(runs.training), runs.judged, blind)
