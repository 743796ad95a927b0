"""A battery of runs (`tankguard experiment BATTERY`): its file, its runs, its index.

A battery file (TOML)::

    name = "iso_battery"
    after_arrival_s = 2.5          # collision runs end this long after the part is due
    profile = "panda"              # the mismatch profile where a run names none, and the base
                                   # of a mismatch table (default "panda"; --profile wins)
    [nominal]
    seeds = [100, 101, ...]        # one guarded run over the whole task per seed
    # or: count = 50, first_seed = 100 (seeds 100 to 149)
    mismatch = [{}, { friction_scale = 0.85 }, "ideal"]  # cycled over the seeds
    training = 10                  # the first runs tune the thresholds; the rest are judged
    [[scenarios]]                  # collision scenarios: scenario tables (workflows.scenario)
    name = "chest_transfer"
    ...
    [[generate]]                   # and/or drawn from a seed (workflows.scenario_generator)
    count = 200
    seed = 7

The runs are in one process (workflows.batch), or with --services each over the services
(workflows.battery_services); the plan is the task's (cached). Every
detector is tuned on the same nominal training runs: they run monitor-only (the tanks log the
power drawn, nothing reacts), the tanks' budget is calibrated on them (bounds: TANK_FLOOR_J +
TUNING_MARGIN x their spread, analysis.battery.detector_table), the other detectors' thresholds are
tuned on their signals. Then the judged nominal runs and each collision scenario run blind (the
tanks monitor with the budget, nothing reacts but the robot's own reflex), so that each
detector's alarms are its own and not another's reaction; each collision runs again guarded
(the tanks react) for the physical outcome, with a growing push after it
(analysis.battery.probe) for the force that moves the robot then, ending once it has. In DIR:
every run's detector signals (analysis.battery.signals_file, what the comparison reads), the
budget, DIR/index.json, and the MCAPs kept: with KeepRecordings.NOTABLE (the default) the
training runs' (the budget's evidence) and those of the runs that tell something (a nominal run
a detector set on the training runs alarms on, a collision one misses or alarms on early), with
ALL every run's.
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Final

from rich.progress import Progress

from tankguard.analysis.battery.comparison import live_alarms, report_battery
from tankguard.analysis.battery.detector_study import RunSignals, read_signals
from tankguard.analysis.battery.detector_table import (
    BUILTIN_SETTINGS,
    TANK_FLOOR_J,
    TUNING_MARGIN,
    DetectorRow,
    detector_rows,
    tells_something,
    tune,
)
from tankguard.analysis.battery.index import (
    BUDGET_FILE,
    INDEX_FILE,
    BatteryIndex,
    FailedRun,
    IndexEntry,
    RefusedScenario,
    RunKind,
)
from tankguard.analysis.battery.probe import ProbePush, ProbeRamp
from tankguard.analysis.battery.results import BatteryReport
from tankguard.analysis.battery.signals_file import SIGNALS_SUFFIX, load_signals, save_signals
from tankguard.analysis.calibration import adapt_budget, calibrate
from tankguard.control.energy_budget import EnergyBudget, load_budget, save_budget
from tankguard.control.guarded import GuardedController
from tankguard.control.plan import Plan, load_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import default_task
from tankguard.control.task_schema import Task
from tankguard.protocol.json_record import json_object
from tankguard.protocol.validation import ValidationError, integer, reraised
from tankguard.sim_robot.config import MISMATCH_PROFILES, SimConfig
from tankguard.workflows.batch import run_in_process
from tankguard.workflows.battery_services import run_over_services
from tankguard.workflows.errors import ScenarioFileError
from tankguard.workflows.planner import plan_task
from tankguard.workflows.run_pool import InProcessPool, RunFailure, RunPool
from tankguard.workflows.scenario import Scenario, scenario_from_mapping
from tankguard.workflows.scenario_generator import ScenarioGenerator

__all__ = [
    "Battery",
    "KeepRecordings",
    "RunContext",
    "load_battery",
    "run_battery",
    "run_job",
    "training_budget",
]

_BATTERY_KEYS: Final = (
    "name",
    "after_arrival_s",
    "profile",
    "nominal",
    "scenarios",
    "generate",
)
PROBE_AFTER_ARRIVAL_S: Final = 1.0
"""[s] the probe begins this long after the part is due: past the reaction of a detection
within the goal's latency and the drain's settling."""


class KeepRecordings(StrEnum):
    """Which runs keep their MCAP beside their signals (a 30 s run's is ~26 MB)."""

    ALL = "all"
    NOTABLE = "notable"


@dataclass(frozen=True)
class Battery:
    """Nominal scenarios (the first `training` tune), collision scenarios, run lengths."""

    name: str
    nominal: tuple[Scenario, ...]
    training: int
    collisions: tuple[Scenario, ...]
    after_arrival_s: float


def _nominal_seeds(nominal: Mapping[str, object]) -> list[object]:
    """[nominal]'s seeds: listed (seeds = [...]) or counted (count = N, first_seed = S)."""
    if "count" in nominal:
        if "seeds" in nominal:
            raise ScenarioFileError("give seeds or count, not both", "nominal")
        with reraised(ScenarioFileError.from_validation):
            count = integer("nominal.count", nominal["count"], minimum=2)
            first = integer("nominal.first_seed", nominal.get("first_seed", 100), minimum=0)
        return list(range(first, first + count))
    seeds = nominal.get("seeds")
    if not isinstance(seeds, list):
        raise ScenarioFileError(
            "expected [nominal] with a list of seeds (or a count)", "nominal.seeds"
        )
    return seeds


def _generated(
    mapping: Mapping[str, object], task: Task, extra: Sequence[Mapping[str, object]]
) -> list[dict[str, object]]:
    """The scenario tables of the battery's [[generate]] tables and extra ones, in order."""
    tables = mapping.get("generate", [])
    if not isinstance(tables, list):
        raise ScenarioFileError("expected a list of [[generate]] tables", "generate")
    drawn: list[dict[str, object]] = []
    for i, item in enumerate([*tables, *extra]):
        try:
            if not isinstance(item, Mapping):
                raise ScenarioFileError(f"expected a table, got {item!r}")
            drawn += ScenarioGenerator.from_mapping(item, task).scenarios()
        except ValidationError as exc:
            raise ScenarioFileError.from_validation(exc).within(f"generate[{i}]") from None
        except ScenarioFileError as exc:
            raise exc.within(f"generate[{i}]") from None
    return drawn


def load_battery(
    path: Path,
    task: Task,
    generate: Sequence[Mapping[str, object]] = (),
    profile: str | None = None,
) -> Battery:
    """A battery file, its [[generate]] tables (and generate's, after them) drawn for task's
    phases, its runs on profile (None: the file's, else "panda") where they name none;
    ScenarioFileError naming the key path if it is invalid."""
    try:
        mapping = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioFileError(f"{path}: not TOML: {exc}") from None
    for key in mapping:
        if key not in _BATTERY_KEYS:
            raise ScenarioFileError(f"unknown key; valid: {', '.join(_BATTERY_KEYS)}", key)
    base = mapping.get("profile", "panda") if profile is None else profile
    if not isinstance(base, str) or base not in MISMATCH_PROFILES:
        raise ScenarioFileError(f"expected one of {', '.join(MISMATCH_PROFILES)}", "profile")
    nominal = mapping.get("nominal")
    if not isinstance(nominal, Mapping):
        raise ScenarioFileError("expected [nominal] with a list of seeds", "nominal.seeds")
    profiles = nominal.get("mismatch", [{}])
    if not isinstance(profiles, list) or not profiles:
        raise ScenarioFileError("expected a non-empty list of profiles", "nominal.mismatch")
    runs = []
    for i, seed in enumerate(_nominal_seeds(nominal)):
        table_ = {"name": f"nominal_{seed}", "seed": seed, "mismatch": profiles[i % len(profiles)]}
        try:
            runs.append(scenario_from_mapping(table_, f"nominal_{seed}", base))
        except ScenarioFileError as exc:
            raise exc.within(f"nominal.seeds[{i}]") from None
    training = nominal.get("training", len(runs) // 2)
    if not isinstance(training, int) or not 0 < training < len(runs):
        raise ScenarioFileError(
            f"expected an integer in [1, {len(runs) - 1}], got {training!r}", "nominal.training"
        )
    collisions = []
    written = mapping.get("scenarios", [])
    if not isinstance(written, list):
        raise ScenarioFileError("expected a list of [[scenarios]] tables", "scenarios")
    drawn = _generated(mapping, task, generate)
    for i, item in enumerate([*written, *drawn]):
        where = f"scenarios[{i}]" if i < len(written) else f"generate ({item})"
        try:
            if not isinstance(item, Mapping):
                raise ScenarioFileError(f"expected a table, got {item!r}")
            scenario = scenario_from_mapping(item, f"scenario_{i}", base)
        except ScenarioFileError as exc:
            raise exc.within(where) from None
        if scenario.human is None:
            raise ScenarioFileError("a collision scenario needs a [human]", where)
        collisions.append(scenario)
    names = [s.name for s in (*runs, *collisions)]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise ScenarioFileError(f"every run needs its own name (its recording's), twice: {twice}")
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


def training_budget(
    task: Task, plan: Plan, runs: list[Path], path: Path, *, adapted: bool = False
) -> EnergyBudget:
    """The tanks' budget from the monitor-only training runs, tuned as the other detectors,
    saved to path; adapted: calibrated on the first and adapted with the others one by one,
    as a budget that learns from each completed run is (analysis.calibration.adapt_budget),
    rather than calibrated on all of them at once."""
    budget = calibrate(
        runs[:1] if adapted else runs,
        plan,
        initial_energy=task.controller.e_tf,
        margin=TANK_FLOOR_J,
        spread_factor=TUNING_MARGIN,
    )
    if adapted:
        budget = adapt_budget(budget, runs[1:], plan)
    save_budget(budget, path)
    return budget


def _probe(scenario: Scenario, config: SimConfig, arrive: float) -> ProbeRamp:
    """The growing push after a collision: on the hand, away from the body part."""
    assert config.human is not None, scenario.name
    return ProbeRamp(start_s=arrive + PROBE_AFTER_ARRIVAL_S, direction=config.human.direction)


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
    path: Path,
    out: Path,
    *,
    progress: bool = True,
    services: bool = False,
    generate: Sequence[Mapping[str, object]] = (),
    pool: RunPool | None = None,
    profile: str | None = None,
    keep: KeepRecordings = KeepRecordings.NOTABLE,
    adapted_budget: bool = False,
) -> BatteryReport:
    """Run a battery into out (one MCAP a run, the budget, index.json); its report_battery.
    services: each run over the services (robot-server, controller, recorder on zenoh) rather
    than in one process; the probe after a collision is sim-only and in-process only.
    generate: [[generate]] tables beyond the file's. pool: where the runs run (default: one
    after another in this process; workflows.run_pool.dask_pool for a cluster). profile: the
    runs' mismatch profile where they name none (None: the file's). keep: whose MCAPs stay.
    adapted_budget: the budget adapted run by run over the training runs (training_budget)."""
    pool = InProcessPool() if pool is None else pool
    model = RobotModel()
    task = default_task(model=model)
    battery = load_battery(path, task, generate, profile)
    out.mkdir(parents=True, exist_ok=True)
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
            refused.append(RefusedScenario(scenario.name, str(exc.within(f"scenarios[{i}]"))))
    training = battery.nominal[: battery.training]
    jobs: list[tuple[Scenario, RunKind]] = [(s, "training") for s in training]
    jobs += [(s, "nominal") for s in battery.nominal[battery.training :]]
    collision: tuple[RunKind, ...] = ("blind", "guarded")
    jobs += [(s, kind) for s in placed for kind in collision]
    spec = RunSpec(battery.after_arrival_s, plan_path, out, services)
    _CONTEXTS[spec] = context  # this process has it already; a worker builds its own
    trained = [_JobSpec(spec, s, kind, None) for s, kind in jobs if kind == "training"]
    try:
        with Progress(disable=not progress) as bar:
            task_bar = bar.add_task(f"battery {battery.name}", total=len(jobs))

            def advance() -> None:
                bar.advance(task_bar)

            # The budget is the training runs': they run first, the others after with it.
            first = pool.map(_run, trained, [j.name for j in trained], advance)
            done = [e for e in first if isinstance(e, IndexEntry)]
            recordings = [e.mcap_in(out) for e in done]
            training_budget(task, plan, recordings, out / BUDGET_FILE, adapted=adapted_budget)
            # The detectors set on the training runs, as the comparison will set them: a run
            # tells something if one of them misses or alarms. The fixed settings do not count:
            # franka_ros's alarms on every nominal run (the task pushes 52 N).
            rows = None
            if keep is KeepRecordings.NOTABLE:
                tuned = detector_rows(tune([_signals_of(e, out) for e in done]))
                rows = [row for row in tuned if row.name not in BUILTIN_SETTINGS]
            judged = [
                _JobSpec(spec, s, kind, out / BUDGET_FILE, rows)
                for s, kind in jobs
                if kind != "training"
            ]
            rest = pool.map(_run, judged, [j.name for j in judged], advance)
    finally:
        del _CONTEXTS[spec]  # a battery's model and plan are not kept past it
    entries = [e for e in (*first, *rest) if isinstance(e, IndexEntry)]
    failed = [FailedRun(e.name, e.reason) for e in (*first, *rest) if isinstance(e, RunFailure)]
    index = BatteryIndex(
        battery.name, battery.training, tuple(entries), tuple(refused), tuple(failed)
    )
    (out / INDEX_FILE).write_text(json.dumps(index.to_json(), indent=1), encoding="utf-8")
    return report_battery(out)


def _signals_of(entry: IndexEntry, out: Path) -> RunSignals:
    assert entry.signals is not None, entry.name  # run_job saves them for every run
    return load_signals(out / entry.signals)


@dataclass(frozen=True)
class RunSpec:
    """What a process needs to rebuild a battery's RunContext: a worker's are its own."""

    after_arrival_s: float
    plan_path: Path
    out: Path
    services: bool


@dataclass(frozen=True)
class _JobSpec:
    """A run to do where a pool runs it; keep_if: the rows a run must tell something to, to
    keep its recording (None: it keeps it)."""

    spec: RunSpec
    scenario: Scenario
    kind: RunKind
    budget: Path | None
    keep_if: Sequence[DetectorRow] | None = None

    @property
    def name(self) -> str:
        return f"{self.scenario.name}.{self.kind}"


_CONTEXTS: dict[RunSpec, RunContext] = {}


def _context(spec: RunSpec) -> RunContext:
    """The spec's context, built once a process (the model, the task, the plan)."""
    if spec not in _CONTEXTS:
        model = RobotModel()
        task = default_task(model=model)
        plan = load_plan(spec.plan_path, task_hash=task.content_hash)
        _CONTEXTS[spec] = RunContext(
            spec.after_arrival_s, task, plan, spec.plan_path, model, spec.out, spec.services
        )
    return _CONTEXTS[spec]


def _run(job: _JobSpec) -> IndexEntry:
    """One job where it runs: its context and budget read in this process."""
    budget = None if job.budget is None else load_budget(job.budget)
    return run_job(_context(job.spec), job.scenario, job.kind, budget, job.keep_if)


def run_job(
    context: RunContext,
    scenario: Scenario,
    kind: RunKind,
    budget: EnergyBudget | None,
    keep_if: Sequence[DetectorRow] | None = None,
) -> IndexEntry:
    """One run of a battery ("training": monitor-only, no budget; "nominal", "blind": monitor
    with the budget; "guarded": reacting, then the probe), recorded, its signals saved; its
    index entry. keep_if: the detector rows the run must tell something to (a guarded run: the
    tanks' alone, as only they react there) to keep its MCAP; None: it keeps it."""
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
        pushes = () if probe is None else (ProbePush(probe),)
        run_in_process(law, config, mcap, ticks=ticks, pushes=pushes)
    signals = read_signals(mcap, model)
    live = live_alarms(signals)
    signals_path = context.out / f"{scenario.name}.{kind}{SIGNALS_SUFFIX}"
    save_signals(signals, signals_path)
    kept: str | None = mcap.name
    if keep_if is not None:
        rows = [row for row in keep_if if row.name == "tank"] if kind == "guarded" else keep_if
        if not tells_something(signals, kind != "nominal", rows):
            mcap.unlink()
            kept = None
    return IndexEntry(
        name=scenario.name,
        kind=kind,
        mcap=kept,
        signals=signals_path.name,
        seed=scenario.seed,
        mismatch=json_object(config.mismatch),
        human=None if scenario.human is None else json_object(scenario.human),
        probe=probe,
        live_alarm_s={k: None if v is None else v * 1e-9 for k, v in live.items()},
    )
