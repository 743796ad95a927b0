"""`tankguard experiment BATTERY`, `tankguard compare DIR`, `tankguard sweep DIR`.

A battery file (TOML)::

    name = "iso_battery"
    after_arrival_s = 2.5          # collision runs end this long after the part is due
    [nominal]
    seeds = [100, 101, ...]        # one guarded run over the whole task per seed
    mismatch = ["default", "ideal"]  # cycled over the seeds
    training = 10                  # the first runs tune the thresholds; the rest are judged
    [[scenarios]]                  # collision scenarios: scenario tables (services.scenario)
    name = "chest_transfer"
    ...

The runs are in one process (services.in_process), or with --services each over the services
(services.battery_services); the plan is the task's (cached). Every
detector is tuned on the same nominal training runs: they run monitor-only (the tanks log the
power drawn, nothing reacts), the tanks' budget is calibrated on them (bounds: TANK_FLOOR_J +
TUNING_MARGIN x their spread, analysis.detector_table), the other detectors' thresholds are
tuned on their signals. Then the judged nominal runs and each collision scenario run blind (the
tanks monitor with the budget, nothing reacts but the robot's own reflex), so that each
detector's alarms are its own and not another's reaction; each collision runs again guarded
(the tanks react) for the physical outcome, with a growing push after it (analysis.probe) for
the force that moves the robot then. One MCAP per run in DIR, the budget and DIR/index.json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
from rich.console import Console
from rich.progress import Progress
from rich.table import Table

from tankguard.analysis.battery_figures import write_battery_figures, write_battery_page
from tankguard.analysis.calibration import calibrate
from tankguard.analysis.detector_study import RunSignals, read_signals
from tankguard.analysis.detector_table import (
    TANK_FLOOR_J,
    TUNING_MARGIN,
    CollisionResult,
    detector_rows,
    per_collision,
    sweep,
    table,
    tune,
)
from tankguard.analysis.probe import ProbeRamp, force_to_move
from tankguard.analysis.run_data import read_run
from tankguard.control.energy_budget import EnergyBudget, load_budget, save_budget
from tankguard.control.guarded import GuardedController
from tankguard.control.plan import Plan, load_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task import Task, default_task
from tankguard.protocol.body_regions import region_model
from tankguard.protocol.messages import SafetyEventKind
from tankguard.services.battery_services import run_over_services
from tankguard.services.errors import ScenarioFileError
from tankguard.services.in_process import Push, run_in_process
from tankguard.services.planning import plan_task
from tankguard.services.scenario import Scenario, scenario_from_mapping
from tankguard.sim_robot import SimConfig

__all__ = [
    "Battery",
    "RunContext",
    "collision_outcome",
    "collision_row",
    "compare",
    "load_battery",
    "report_battery",
    "run_battery",
    "run_job",
    "sweep_dir",
    "training_budget",
]

INDEX_FILE: Final = "index.json"
BUDGET_FILE: Final = "budget.npz"
FIGURES_DIR: Final = "figures"
PROBE_AFTER_ARRIVAL_S: Final = 1.0
"""[s] the probe begins this long after the part is due: past the reaction of a detection
within the goal's latency and the drain's settling."""


@dataclass(frozen=True)
class Battery:
    """Nominal scenarios (the first `training` tune), collision scenarios, run lengths."""

    name: str
    nominal: tuple[Scenario, ...]
    training: int
    collisions: tuple[Scenario, ...]
    after_arrival_s: float


def load_battery(path: Path) -> Battery:
    """A battery file; ScenarioFileError naming the key path if it is invalid."""
    try:
        mapping = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioFileError(f"{path}: not TOML: {exc}") from None
    for key in mapping:
        if key not in ("name", "after_arrival_s", "nominal", "scenarios"):
            raise ScenarioFileError(
                "unknown key; valid: name, after_arrival_s, nominal, scenarios", key
            )
    nominal = mapping.get("nominal")
    if not isinstance(nominal, Mapping) or not isinstance(nominal.get("seeds"), list):
        raise ScenarioFileError("expected [nominal] with a list of seeds", "nominal.seeds")
    profiles = nominal.get("mismatch", ["default"])
    if not isinstance(profiles, list) or not profiles:
        raise ScenarioFileError("expected a non-empty list of profile names", "nominal.mismatch")
    runs = []
    for i, seed in enumerate(nominal["seeds"]):
        table_ = {"name": f"nominal_{seed}", "seed": seed, "mismatch": profiles[i % len(profiles)]}
        try:
            runs.append(scenario_from_mapping(table_, f"nominal_{seed}"))
        except ScenarioFileError as exc:
            raise exc.within(f"nominal.seeds[{i}]") from None
    training = nominal.get("training", len(runs) // 2)
    if not isinstance(training, int) or not 0 < training < len(runs):
        raise ScenarioFileError(
            f"expected an integer in [1, {len(runs) - 1}], got {training!r}", "nominal.training"
        )
    collisions = []
    for i, item in enumerate(mapping.get("scenarios", [])):
        try:
            scenario = scenario_from_mapping(item, f"scenario_{i}")
        except ScenarioFileError as exc:
            raise exc.within(f"scenarios[{i}]") from None
        if scenario.human is None:
            raise ScenarioFileError("a collision scenario needs a [human]", f"scenarios[{i}]")
        collisions.append(scenario)
    after = mapping.get("after_arrival_s", 2.5)
    if isinstance(after, bool) or not isinstance(after, int | float) or after <= 0:
        raise ScenarioFileError(f"expected a number > 0, got {after!r}", "after_arrival_s")
    return Battery(
        name=str(mapping.get("name", path.stem)),
        nominal=tuple(runs),
        training=training,
        collisions=tuple(collisions),
        after_arrival_s=float(after),
    )


def training_budget(task: Task, plan: Plan, runs: list[Path], path: Path) -> EnergyBudget:
    """The tanks' budget from the monitor-only training runs, tuned as the other detectors,
    saved to path."""
    budget = calibrate(
        runs,
        plan,
        initial_energy=task.controller.e_tf,
        margin=TANK_FLOOR_J,
        spread_factor=TUNING_MARGIN,
    )
    save_budget(budget, path)
    return budget


def _probe(scenario: Scenario, config: SimConfig, arrive: float) -> ProbeRamp:
    """The growing push after a collision: on the hand, away from the body part."""
    assert config.human is not None, scenario.name
    return ProbeRamp(start_s=arrive + PROBE_AFTER_ARRIVAL_S, direction=config.human.direction)


def _pushes(probe: ProbeRamp) -> tuple[Push, ...]:
    unit = np.array(probe.direction)
    return tuple(
        Push(probe.body, (*(force * unit).tolist(), 0.0, 0.0, 0.0), start, probe.step_s)
        for start, force in probe.schedule()
    )


def _force_limit(scenario: Scenario) -> float:
    """[N] ISO/TS 15066's transient force limit of the scenario's body part."""
    assert scenario.human is not None, scenario.name
    region = region_model(scenario.human["region"])
    return region.force_limit(constrained=bool(scenario.human["constrained"]))


def _peak_force(run: RunSignals) -> float:
    """[N] the largest contact force on the body part (0 without contact), to 0.01 N."""
    return round(float(run.contact_force.max()), 2) if run.contact_force.size else 0.0


def collision_outcome(
    run: RunSignals, scenario: Scenario, probe: ProbeRamp | None
) -> dict[str, Any]:
    """The physical outcome of a guarded collision run (sim truth, evaluation only)."""
    limit, peak = _force_limit(scenario), _peak_force(run)
    energy = None
    if run.energy_transferred.size:
        times, values = run.energy_transferred[:, 0], run.energy_transferred[:, 1]
        until = run.compliant_ns if run.compliant_ns is not None else times[-1]
        energy = float(values[times <= until][-1]) if (times <= until).any() else 0.0
    onset = run.onset_ns
    probe_ns = np.inf if probe is None else probe.start_s * 1e9
    return {
        "onset_s": None if onset is None else onset * 1e-9,
        "peak_force_n": peak,
        "force_limit_n": limit,
        "within_limit": peak <= limit,
        "energy_before_compliant_j": None if energy is None else round(energy, 4),
        "time_to_compliance_ms": None
        if onset is None or run.compliant_ns is None
        else round((run.compliant_ns - onset) * 1e-6, 1),
        "force_to_move_n": None if probe is None else force_to_move(run, probe),
        "probe_max_n": None if probe is None else probe.max_force_n,
        "tank_detected_live": run.detected_ns is not None,
        # Before the probe: pushing the arm hard enough trips the robot's reflex by design.
        "fci_reflex": bool(run.fci_collision[run.time_ns - run.time_ns[0] < probe_ns].any()),
    }


@dataclass(frozen=True)
class RunContext:
    """What every run of a battery shares; collision runs end after_arrival_s after the part
    is due."""

    after_arrival_s: float
    task: Task
    plan: Plan
    plan_path: Path
    model: RobotModel
    out: Path
    services: bool


def run_battery(
    path: Path, out: Path, *, progress: bool = True, services: bool = False
) -> dict[str, Any]:
    """Run a battery into out (one MCAP a run, the budget, index.json); its report_battery.
    services: each run over the services (robot-server, controller, recorder on zenoh) rather
    than in one process; the probe after a collision is sim-only and in-process only."""
    battery = load_battery(path)
    out.mkdir(parents=True, exist_ok=True)
    model = RobotModel()
    task = default_task(model=model)
    plan_path = plan_task(task).path
    plan = load_plan(plan_path, task_hash=task.content_hash)
    context = RunContext(battery.after_arrival_s, task, plan, plan_path, model, out, services)
    # Every placement before any run: one that cannot be placed is refused by name, and the
    # battery goes on without it rather than losing the others.
    placed, refused = [], []
    for i, scenario in enumerate(battery.collisions):
        try:
            scenario.sim_config(task, plan, model)
            placed.append(scenario)
        except ScenarioFileError as exc:
            refused.append({"name": scenario.name, "reason": str(exc.within(f"scenarios[{i}]"))})
    training = battery.nominal[: battery.training]
    jobs = [(s, "training") for s in training] + [
        (s, "nominal") for s in battery.nominal[battery.training :]
    ]
    jobs += [(s, kind) for s in placed for kind in ("blind", "guarded")]
    entries: list[dict[str, Any]] = []
    budget: EnergyBudget | None = None
    with Progress(disable=not progress) as bar:
        job = bar.add_task(f"battery {battery.name}", total=len(jobs))
        for scenario, kind in jobs:
            if kind != "training" and budget is None:
                runs = [out / e["mcap"] for e in entries]
                budget = training_budget(task, plan, runs, out / BUDGET_FILE)
            entries.append(run_job(context, scenario, kind, budget))
            bar.advance(job)
    index = {
        "battery": battery.name,
        "training": battery.training,
        "runs": entries,
        "refused": refused,
    }
    (out / INDEX_FILE).write_text(json.dumps(index, indent=1), encoding="utf-8")
    return report_battery(out)


def run_job(
    context: RunContext, scenario: Scenario, kind: str, budget: EnergyBudget | None
) -> dict[str, Any]:
    """One run of a battery ("training": monitor-only, no budget; "nominal", "blind": monitor
    with the budget; "guarded": reacting, then the probe), recorded; its index entry."""
    task, plan, model = context.task, context.plan, context.model
    config = scenario.sim_config(task, plan, model)
    arrive = scenario.arrive_s(task)
    ticks = (
        round(task.duration * 1000)
        if arrive is None
        else round((arrive + context.after_arrival_s) * 1000)
    )
    mcap = context.out / f"{scenario.name}.{kind}.mcap"
    probe = None
    if context.services:
        run_over_services(
            config,
            "guarded" if kind == "guarded" else "monitor",
            plan=context.plan_path,
            budget=None if budget is None else context.out / BUDGET_FILE,
            ticks=ticks,
            output=mcap,
        )
    else:
        if kind == "guarded" and arrive is not None:
            probe = _probe(scenario, config, arrive)
        law = GuardedController(plan, task, budget, model, react=kind == "guarded")
        pushes = () if probe is None else _pushes(probe)
        run_in_process(law, config, mcap, ticks=ticks, pushes=pushes)
    live = _live_alarms(mcap)
    return {
        "name": scenario.name,
        "kind": kind,
        "mcap": mcap.name,
        "seed": scenario.seed,
        "mismatch": dataclasses.asdict(config.mismatch),
        "human": None if scenario.human is None else dict(scenario.human),
        "probe": None if probe is None else probe.to_mapping(),
        "live_alarm_s": {k: None if v is None else v * 1e-9 for k, v in live.items()},
    }


def _live_alarms(path: Path) -> dict[str, int | None]:
    """[ns] what was raised live, as recorded: the controller's detection (its SafetyEvent) and
    the robot's own collision flags (its reflex, at the task's thresholds)."""
    run = read_run(path)
    detected = next(
        (e.time for e in run.events if e.kind == SafetyEventKind.COLLISION_DETECTED), None
    )
    states = run.states
    flagged = np.flatnonzero(
        states["joint_collision"].any(axis=1) | states["cartesian_collision"].any(axis=1)
    )
    return {
        "tank": detected,
        "robot_reflex": int(states["time"][flagged[0]]) if flagged.size else None,
    }


@dataclass(frozen=True)
class _BatteryRuns:
    """A battery directory's runs, read back: each collision's blind and guarded run with its
    scenario and probe, and the live tanks' budget."""

    name: str
    training: list[RunSignals]
    judged: list[RunSignals]
    blind: list[tuple[RunSignals, Scenario]]
    guarded: list[tuple[RunSignals, Scenario, ProbeRamp | None]]
    budget: EnergyBudget
    refused: list[dict[str, str]]


def _load(out: Path) -> _BatteryRuns:
    index_path = out / INDEX_FILE
    if not index_path.exists():
        raise ScenarioFileError(f"{out}: no {INDEX_FILE}: run `tankguard experiment` into it first")
    index = json.loads(index_path.read_text(encoding="utf-8"))
    budget = load_budget(out / BUDGET_FILE)
    model = RobotModel()
    runs: dict[str, list[Any]] = {"training": [], "nominal": [], "blind": [], "guarded": []}
    for e in index["runs"]:
        run = read_signals(out / e["mcap"], model)
        if e["kind"] in ("training", "nominal"):
            runs[e["kind"]].append(run)
            continue
        scenario = scenario_from_mapping({"name": e["name"], "human": e["human"]}, e["name"])
        if e["kind"] == "blind":
            runs["blind"].append((run, scenario))
        else:
            probe = None if e.get("probe") is None else ProbeRamp.from_mapping(e["probe"])
            runs["guarded"].append((run, scenario, probe))
    if not runs["training"]:
        raise ScenarioFileError(
            f"{index_path}: no training runs (an index of an older tankguard?): run "
            "`tankguard experiment` into it again"
        )
    return _BatteryRuns(
        name=index["battery"],
        training=runs["training"],
        judged=runs["nominal"],
        blind=runs["blind"],
        guarded=runs["guarded"],
        budget=budget,
        refused=list(index.get("refused", [])),
    )


def collision_row(
    run: RunSignals, scenario: Scenario, results: Mapping[str, CollisionResult]
) -> dict[str, Any]:
    assert scenario.human is not None
    human = scenario.human
    return {
        "name": scenario.name,
        "region": human["region"],
        "phase": human.get("phase"),
        "constrained": bool(human["constrained"]),
        "latency_ms": {name: r.latency_ms for name, r in results.items()},
        "early_alarm": {name: r.early for name, r in results.items()},
        "peak_force_n": _peak_force(run),
        "force_limit_n": _force_limit(scenario),
    }


def compare(out: Path) -> dict[str, Any]:
    """The detector table of a battery directory, recomputed offline from its MCAPs.

    median_peak_force_n: the tanks', from the guarded runs (they react); the others', from the
    blind runs, where only the robot's own reflex (at the task's thresholds) reacts."""
    return _comparison(_load(out))


def report_battery(out: Path) -> dict[str, Any]:
    """compare's table, and its figures and page in out/FIGURES_DIR ("page": the page's path)."""
    runs = _load(out)
    result = _comparison(runs)
    figures = out / FIGURES_DIR
    paths = write_battery_figures(result, _sweep_runs(runs), figures)
    return result | {"page": str(write_battery_page(result, paths, figures))}


def _comparison(runs: _BatteryRuns) -> dict[str, Any]:
    half_width = 0.5 * (runs.budget.upper - runs.budget.lower)
    blind = [run for run, _ in runs.blind]
    detectors = detector_rows(tune(runs.training))
    rows = table(detectors, runs.judged, blind)
    collision_runs = [
        collision_row(run, scenario, results)
        for (run, scenario), results in zip(
            runs.blind, per_collision(detectors, blind), strict=True
        )
    ]
    outcomes = [
        collision_outcome(run, scenario, probe) | {"name": scenario.name}
        for run, scenario, probe in runs.guarded
    ]
    peak_blind = (
        float(np.median([c["peak_force_n"] for c in collision_runs])) if collision_runs else None
    )
    peak_guarded = float(np.median([o["peak_force_n"] for o in outcomes])) if outcomes else None
    for name, row in rows.items():
        row["median_peak_force_n"] = peak_guarded if name == "tank" else peak_blind
    return {
        "battery": runs.name,
        "nominal_training": len(runs.training),
        "nominal_judged": len(runs.judged),
        "collisions": len(blind),
        "collisions_without_contact": sum(run.onset_ns is None for run in blind),
        "refused_scenarios": runs.refused,
        "tank_half_width_j": {
            "min": [round(float(x), 4) for x in half_width.min(axis=0)],
            "max": [round(float(x), 4) for x in half_width.max(axis=0)],
        },
        "detectors": rows,
        "collision_runs": collision_runs,
        "guarded_outcomes": outcomes,
    }


def sweep_dir(out: Path) -> dict[str, Any]:
    """Each detector's ROC over a battery directory."""
    return _sweep_runs(_load(out))


def _sweep_runs(runs: _BatteryRuns) -> dict[str, Any]:
    blind = [run for run, _ in runs.blind]
    return sweep(tune(runs.training), runs.judged, blind)


def _print(result: dict[str, Any], as_json: bool) -> None:
    if as_json:
        print(json.dumps(result, indent=1))
        return
    view = Table(title=f"detectors on battery {result['battery']}")
    for column in ("detector", "detected", "median ms", "max ms", "false pos.", "median peak N"):
        view.add_column(column)
    for name, row in result["detectors"].items():
        rate = row["detection_rate"]
        view.add_row(
            name,
            "-" if rate is None else f"{100 * rate:.0f} %",
            str(row["median_latency_ms"]),
            str(row["max_latency_ms"]),
            f"{row['false_positives']}/{row['nominal_runs']}",
            str(row["median_peak_force_n"]),
        )
    Console().print(view)
    for refusal in result["refused_scenarios"]:
        print(f"refused: {refusal['name']}: {refusal['reason']}")
    if "page" in result:
        print(f"figures and table: {result['page']}")


def _experiment(args: argparse.Namespace) -> int:
    result = run_battery(args.battery, args.output, progress=not args.json, services=args.services)
    _print(result, args.json)
    return 0


def _compare(args: argparse.Namespace) -> int:
    _print(report_battery(args.dir), args.json)
    return 0


def _sweep(args: argparse.Namespace) -> int:
    print(json.dumps(sweep_dir(args.dir), indent=1))
    return 0
