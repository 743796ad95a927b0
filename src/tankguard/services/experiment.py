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

The runs are in one process (services.in_process), the plan is the task's (cached), the budget
is calibrated from a monitor-only run (seed 0) first. A collision scenario runs twice: blind
(the tanks monitor, nothing reacts but the robot's own reflex) for the detectors, and guarded
(the tanks react) for the physical outcome. One MCAP per run in DIR, and DIR/index.json.
"""

from __future__ import annotations

import argparse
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

from tankguard.analysis.calibration import calibrate
from tankguard.analysis.detector_study import RunSignals, read_run
from tankguard.analysis.detector_table import sweep, table
from tankguard.control.detection import (
    FRANKA_ROS_THRESHOLDS,
    Detector,
    ExternalTorqueSignal,
    TankSignal,
)
from tankguard.control.energy_budget import EnergyBudget, load_budget, save_budget
from tankguard.control.guarded import GuardedController
from tankguard.control.plan import Plan, load_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task import Task, default_task
from tankguard.protocol.body_regions import region_model
from tankguard.services.errors import ScenarioFileError
from tankguard.services.in_process import run_in_process
from tankguard.services.planning import plan_task
from tankguard.services.scenario import Scenario, scenario_from_mapping
from tankguard.sim_robot import SimConfig

__all__ = ["Battery", "compare", "load_battery", "run_battery", "sweep_dir"]

INDEX_FILE: Final = "index.json"
_CALIBRATION_SEED: Final = 0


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


def _live_detectors() -> list[Detector]:
    """What runs live beside the controller: the tanks and the built-in at its defaults."""
    return [
        Detector("tank", TankSignal(), np.zeros(7)),
        Detector("builtin_franka_ros", ExternalTorqueSignal(), FRANKA_ROS_THRESHOLDS),
    ]


def _budget(task: Task, plan: Plan, model: RobotModel, out: Path) -> EnergyBudget:
    path = out / "budget.npz"
    if path.exists():
        return load_budget(path)
    calibration = out / "calibration.mcap"
    monitor = GuardedController(plan, task, None, model, react=False)
    run_in_process(monitor, SimConfig(seed=_CALIBRATION_SEED, world=task.environment), calibration)
    budget = calibrate([calibration], plan, initial_energy=task.controller.e_tf)
    save_budget(budget, path)
    return budget


def _outcome(run: RunSignals, scenario: Scenario) -> dict[str, Any]:
    """The physical outcome of a guarded collision run (sim truth, evaluation only)."""
    assert scenario.human is not None
    region = region_model(scenario.human["region"])
    limit = region.force_limit(constrained=bool(scenario.human["constrained"]))
    peak = float(run.contact_force.max()) if run.contact_force.size else 0.0
    energy = None
    if run.energy_transferred.size:
        times, values = run.energy_transferred[:, 0], run.energy_transferred[:, 1]
        until = run.compliant_ns if run.compliant_ns is not None else times[-1]
        energy = float(values[times <= until][-1]) if (times <= until).any() else 0.0
    onset = run.onset_ns
    return {
        "onset_s": None if onset is None else onset * 1e-9,
        "peak_force_n": round(peak, 2),
        "force_limit_n": limit,
        "within_limit": peak <= limit,
        "energy_before_compliant_j": None if energy is None else round(energy, 4),
        "time_to_compliance_ms": None
        if onset is None or run.compliant_ns is None
        else round((run.compliant_ns - onset) * 1e-6, 1),
        "tank_detected_live": run.detected_ns is not None,
        "fci_reflex": bool(run.fci_collision.any()),
    }


def run_battery(path: Path, out: Path, *, progress: bool = True) -> dict[str, Any]:
    """Run a battery into out (one MCAP a run, index.json) and return its comparison."""
    battery = load_battery(path)
    out.mkdir(parents=True, exist_ok=True)
    model = RobotModel()
    task = default_task(model=model)
    plan = load_plan(plan_task(task).path, task_hash=task.content_hash)
    budget = _budget(task, plan, model, out)
    entries: list[dict[str, Any]] = []
    jobs = [(s, "nominal") for s in battery.nominal] + [
        (s, kind) for s in battery.collisions for kind in ("blind", "guarded")
    ]
    with Progress(disable=not progress) as bar:
        job = bar.add_task(f"battery {battery.name}", total=len(jobs))
        for scenario, kind in jobs:
            config = scenario.sim_config(task, plan, model)
            arrive = scenario.arrive_s(task)
            ticks = None if arrive is None else round((arrive + battery.after_arrival_s) * 1000)
            law = GuardedController(plan, task, budget, model, react=kind != "blind")
            mcap = out / f"{scenario.name}.{kind}.mcap"
            live = run_in_process(law, config, mcap, ticks=ticks, detectors=_live_detectors())
            entries.append(
                {
                    "name": scenario.name,
                    "kind": kind,
                    "mcap": mcap.name,
                    "seed": scenario.seed,
                    "human": None if scenario.human is None else dict(scenario.human),
                    "live_alarm_s": {
                        k: None if v is None else v.time * 1e-9 for k, v in live.items()
                    },
                }
            )
            bar.advance(job)
    index = {"battery": battery.name, "training": battery.training, "runs": entries}
    (out / INDEX_FILE).write_text(json.dumps(index, indent=1), encoding="utf-8")
    return compare(out)


def _load(
    out: Path,
) -> tuple[
    dict[str, Any],
    list[RunSignals],
    list[RunSignals],
    list[RunSignals],
    list[tuple[RunSignals, Scenario]],
]:
    index_path = out / INDEX_FILE
    if not index_path.exists():
        raise ScenarioFileError(f"{out}: no {INDEX_FILE}: run `tankguard experiment` into it first")
    index = json.loads(index_path.read_text(encoding="utf-8"))
    model = RobotModel()
    nominal = [read_run(out / e["mcap"], model) for e in index["runs"] if e["kind"] == "nominal"]
    blind = [read_run(out / e["mcap"], model) for e in index["runs"] if e["kind"] == "blind"]
    guarded = []
    for e in index["runs"]:
        if e["kind"] == "guarded":
            scenario = scenario_from_mapping({"name": e["name"], "human": e["human"]}, e["name"])
            guarded.append((read_run(out / e["mcap"], model), scenario))
    training = int(index["training"])
    return index, nominal[:training], nominal[training:], blind, guarded


def compare(out: Path) -> dict[str, Any]:
    """The detector table of a battery directory, recomputed offline from its MCAPs."""
    index, training, judged, blind, guarded = _load(out)
    rows = table(training, judged, blind)
    outcomes = [_outcome(run, scenario) | {"name": scenario.name} for run, scenario in guarded]
    peak_blind = (
        float(np.median([r.contact_force.max() for r in blind if r.contact_force.size]))
        if blind
        else None
    )
    peak_guarded = float(np.median([o["peak_force_n"] for o in outcomes])) if outcomes else None
    for name, row in rows.items():
        row["median_peak_force_n"] = peak_guarded if name == "tank" else peak_blind
    return {
        "battery": index["battery"],
        "nominal_training": len(training),
        "nominal_judged": len(judged),
        "collisions": len(blind),
        "detectors": rows,
        "guarded_outcomes": outcomes,
    }


def sweep_dir(out: Path) -> dict[str, Any]:
    """Each detector's ROC over a battery directory."""
    _, training, judged, blind, _ = _load(out)
    return sweep(training, training + judged, blind)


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


def _experiment(args: argparse.Namespace) -> int:
    _print(run_battery(args.battery, args.output, progress=not args.json), args.json)
    return 0


def _compare(args: argparse.Namespace) -> int:
    _print(compare(args.dir), args.json)
    return 0


def _sweep(args: argparse.Namespace) -> int:
    print(json.dumps(sweep_dir(args.dir), indent=1))
    return 0
