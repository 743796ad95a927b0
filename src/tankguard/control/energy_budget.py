"""The energy budget: what dynamic energy injection puts into each tank along the task (eq. 31).

The thesis injects the power of a completed run, P_TB,completed = tau_measured dq_measured
(eq. 31), because the optimiser's nominal power differed too much from the robot's. For a tank
to stay level in a nominal run, what is injected must be what will be drawn from it: so the
budget holds the power the tank-routed command drew in calibration runs, tau_c dq (the control
torque times the measured velocity, TankState.drawn_power), per joint, not the optimiser's
tau_TB dq* nor the joint-torque sensor's tau_J dq (which also carries gravity and friction).

- power[i, j]: the mean drawn power of joint j over [t_i, t_i + dt) on the plan's grid [W],
  averaged over the calibration runs; binned tick by tick, weighted by each tick's step, so
  that injecting it over a bin's ticks puts back exactly what a calibration run drew there.
- lower, upper: each tank's bounds [J] per grid sample, E_TF -/+ (margin + spread_factor x
  spread_j(t)); spread_j(t) is the largest excursion a calibration run's tank makes when
  replayed against the averaged power, within spread_window_s of t (None: over the whole task,
  constant bounds as in the thesis's Fig. 11). A tank's scatter grows along the task (friction
  and noise accumulate), so a tube that follows it is tight where the runs agree, early in the
  task, and the window absorbs a run's timing against the others'. One run: no spread, and the
  margin alone stands for the scatter it cannot show (0.1 J). Several runs: their scatter sets
  the bounds, as a threshold detector is tuned on nominal runs (e.g. 1.1 x the spread and a
  1 mJ floor, analysis.battery.detector_table).
- initial_energy: H_j(0) = E_TF [J] (eq. 30).
- plan_hash and task_hash: the plan and the task it was calibrated for; a guarded run refuses
  a budget of another plan or task (BudgetMismatchError).

A budget file is an .npz with these arrays and one JSON metadata entry, as a plan file.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final, NamedTuple

import numpy as np
import numpy.typing as npt

from tankguard.control.errors import ControlError
from tankguard.control.npz_file import load_npz, save_npz
from tankguard.control.plan import Plan
from tankguard.protocol.robot import NUM_JOINTS, Vector
from tankguard.protocol.validation import ValidationError, integer, number, string, table

__all__ = [
    "BUDGET_FORMAT_VERSION",
    "DEFAULT_MARGIN_J",
    "BudgetFileError",
    "BudgetMismatchError",
    "CalibrationError",
    "CalibrationRun",
    "EnergyBudget",
    "adapted_budget",
    "build_budget",
    "load_budget",
    "plan_content_hash",
    "save_budget",
]

BUDGET_FORMAT_VERSION: Final = 1
DEFAULT_MARGIN_J: Final = 0.1
"""[J] the bounds' half-width beyond the calibration runs' spread (see the module docstring)."""
DEFAULT_SPREAD_WINDOW_S: Final = 0.5
"""[s] the spread at t is the largest within this window around t (see the module docstring)."""

_ARRAYS: Final = ("power", "lower", "upper", "initial_energy")


class BudgetFileError(ControlError):
    """A budget file cannot be read: missing, truncated, not a budget, or invalid."""


class BudgetMismatchError(ControlError):
    """A budget was calibrated for another plan or task, or is of another format version."""


class CalibrationError(ControlError):
    """Calibration runs cannot make a budget: none, truncated, non-finite or too wide bounds."""


def plan_content_hash(plan: Plan) -> str:
    """sha256 of what a plan commands: its task hash, grid and arrays (not its metadata)."""
    digest = hashlib.sha256(f"tankguard-plan-1:{plan.task_hash}:{plan.dt_s!r}".encode())
    for array in (plan.q, plan.dq, plan.tau_tb, plan.tau_gravity, plan.stiffness):
        digest.update(np.ascontiguousarray(array, dtype="<f8").tobytes())
    return digest.hexdigest()


class CalibrationRun(NamedTuple):
    """One calibration run's ticks: task time [ns] from the first tick and drawn power [W]."""

    elapsed_ns: npt.NDArray[np.int64]
    drawn_power: Vector


@dataclass(frozen=True, eq=False)
class EnergyBudget:
    """Per-joint injected power and bounds on a plan's grid; see the module docstring."""

    plan_hash: str
    task_hash: str
    dt_s: float
    power: Vector
    lower: Vector
    upper: Vector
    initial_energy: Vector
    metadata: dict[str, object] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt_s) and self.dt_s > 0.0):
            raise ControlError(f"a budget's dt_s must be > 0, got {self.dt_s}")
        n = self.power.shape[0]
        for name in ("power", "lower", "upper"):
            array = getattr(self, name)
            if array.shape != (n, NUM_JOINTS) or not np.all(np.isfinite(array)):
                raise ControlError(
                    f"budget array {name} must be finite of shape ({n}, {NUM_JOINTS}), "
                    f"got {array.shape}"
                )
        energy = self.initial_energy
        if energy.shape != (NUM_JOINTS,) or not np.all(np.isfinite(energy)):
            raise ControlError(f"a budget's initial_energy must be 7 finite numbers, got {energy}")
        if not (
            np.all(self.lower > 0.0) and np.all(self.lower < energy) and np.all(self.upper > energy)
        ):
            raise ControlError("a budget's bounds must satisfy 0 < lower < initial_energy < upper")

    def check(
        self, *, plan_hash: str | None, task_hash: str | None, source: str = "the energy budget"
    ) -> None:
        """Refuse, by name, a budget calibrated for another plan or task (None: not checked)."""
        for what, found, expected in (
            ("plan", self.plan_hash, plan_hash),
            ("task", self.task_hash, task_hash),
        ):
            if expected is not None and found != expected:
                raise BudgetMismatchError(
                    f"{source} was calibrated for {what} {found!r}, not for this {what} "
                    f"({expected!r}): calibrate with a run of this {what}"
                )

    @property
    def dt_ns(self) -> int:
        """The grid's step [ns]."""
        return round(self.dt_s * 1e9)

    def index(self, elapsed_ns: int) -> int:
        """The grid bin of a task time [ns]: [t_i, t_i + dt) is bin i; held beyond the ends."""
        return min(max(elapsed_ns // self.dt_ns, 0), int(self.power.shape[0]) - 1)


def _binned_power(run: CalibrationRun, dt_ns: int, samples: int) -> Vector:
    """The run's mean drawn power per grid bin, weighted by the ticks' steps as the tank
    integrates it (tick k adds P_k dt_k): injected over the same ticks, it is what was drawn."""
    elapsed = np.asarray(run.elapsed_ns, dtype=np.int64)
    steps = np.diff(elapsed, prepend=elapsed[:1]) * 1e-9
    bins = np.minimum(elapsed // dt_ns, samples - 1)
    energy = np.zeros((samples, NUM_JOINTS))
    np.add.at(energy, bins, run.drawn_power * steps[:, None])
    durations = np.zeros(samples)
    np.add.at(durations, bins, steps)
    binned: Vector = np.divide(
        energy, durations[:, None], out=np.zeros_like(energy), where=durations[:, None] > 0.0
    )
    return binned


def build_budget(
    runs: Sequence[CalibrationRun],
    plan: Plan,
    *,
    initial_energy: float,
    margin: float = DEFAULT_MARGIN_J,
    spread_factor: float = 1.0,
    spread_window_s: float | None = DEFAULT_SPREAD_WINDOW_S,
    metadata: dict[str, object] | None = None,
) -> EnergyBudget:
    """The budget of a plan from its calibration runs (module docstring: how bounds are set)."""
    if not runs:
        raise CalibrationError("calibration needs at least one completed run")
    if not (np.isfinite(margin) and margin >= 0.0):
        raise CalibrationError(f"the margin must be finite and >= 0 J, got {margin}")
    if not (np.isfinite(spread_factor) and spread_factor >= 1.0):
        raise CalibrationError(f"the spread factor must be finite and >= 1, got {spread_factor}")
    if spread_window_s is not None and not (np.isfinite(spread_window_s) and spread_window_s > 0):
        raise CalibrationError(f"the spread window must be > 0 s or None, got {spread_window_s}")
    samples = plan.q.shape[0]
    dt_ns = round(plan.dt_s * 1e9)
    duration_ns = round(plan.duration_s * 1e9)
    powers = []
    for i, run in enumerate(runs):
        elapsed = np.asarray(run.elapsed_ns)
        drawn = np.asarray(run.drawn_power)
        if elapsed.ndim != 1 or drawn.shape != (elapsed.shape[0], NUM_JOINTS):
            raise CalibrationError(f"run {i}: expected n times and (n, 7) powers")
        if not np.all(np.isfinite(drawn)):
            raise CalibrationError(f"run {i}: its drawn power is not finite")
        end = int(elapsed[-1]) if elapsed.size else 0
        if end < duration_ns - dt_ns:
            raise CalibrationError(
                f"run {i} ends at {end * 1e-9:.3f} s of the task's {plan.duration_s:.3f} s: "
                "only a completed run can calibrate"
            )
        powers.append(_binned_power(run, dt_ns, samples))
    power = np.mean(powers, axis=0)
    spread = np.max([_spread(power, p, plan.dt_s, spread_window_s) for p in powers], axis=0)
    facts = {
        "runs": len(runs),
        "margin_j": margin,
        "spread_factor": spread_factor,
        "spread_window_s": spread_window_s,
    }
    return _budget(plan, power, spread, initial_energy, {**facts, **(metadata or {})})


def _spread(power: Vector, run_power: Vector, dt_s: float, window_s: float | None) -> Vector:
    """How far a run's tank strays with power injected instead of its own, within the window
    around each sample (None: over the whole task) [J]: the run's scatter."""
    excursion = np.abs(np.cumsum((power - run_power) * dt_s, axis=0))
    if window_s is None:
        spread: Vector = np.broadcast_to(excursion.max(axis=0), excursion.shape).copy()
        return spread
    return _running_max(excursion, round(0.5 * window_s / dt_s))


def _budget(
    plan: Plan, power: Vector, spread: Vector, initial_energy: float, facts: dict[str, object]
) -> EnergyBudget:
    """The budget of power with the bounds E_TF -/+ (margin + spread_factor x spread), the
    margin and factor from facts; CalibrationError if the bounds would reach an empty tank."""
    margin, factor = number("margin_j", facts["margin_j"]), number("factor", facts["spread_factor"])
    half_width = margin + factor * spread  # (samples, 7)
    energy = np.full(NUM_JOINTS, initial_energy)
    if np.any(half_width >= energy):
        widest = half_width.max(axis=0)
        raise CalibrationError(
            f"bounds of E_TF -/+ {np.round(widest, 3).tolist()} J would reach an empty tank "
            f"(E_TF = {initial_energy} J): lower the margin or raise e_tf"
        )
    return EnergyBudget(
        plan_hash=plan_content_hash(plan),
        task_hash=plan.task_hash,
        dt_s=plan.dt_s,
        power=power,
        lower=energy - half_width,
        upper=energy + half_width,
        initial_energy=energy,
        metadata={**facts, "max_spread_j": spread.max(axis=0).tolist()},
    )


def adapted_budget(
    budget: EnergyBudget, run: CalibrationRun, plan: Plan, recording: str
) -> EnergyBudget:
    """budget with one more completed run of plan (named recording) behind it: the injected
    power the mean over all its runs, the spread the wider of the budget's and the new run's
    against that mean, so that only a nominal run's own scatter widens the tube (a run that
    saw a collision never reaches here: analysis.calibration refuses it). CalibrationError for
    a run of another plan, or a budget that does not say how it was made."""
    budget.check(plan_hash=plan_content_hash(plan), task_hash=plan.task_hash, source="the budget")
    facts = budget.metadata
    try:
        runs = integer("runs", facts["runs"], minimum=1)
        margin = number("margin_j", facts["margin_j"], minimum=0.0)
        factor = number("spread_factor", facts["spread_factor"], minimum=1.0)
        window = facts["spread_window_s"]
        window_s = None if window is None else number("spread_window_s", window)
    except (KeyError, ValidationError):
        raise CalibrationError(
            "the budget does not hold how it was made (runs, margin_j, spread_factor, "
            "spread_window_s): calibrate it again"
        ) from None
    new = _binned_power(run, budget.dt_ns, budget.power.shape[0])
    power = (runs * budget.power + new) / (runs + 1)
    energy = float(budget.initial_energy[0])
    before = (budget.upper - energy - margin) / factor  # the spread the budget was made with
    spread = np.maximum(before, _spread(power, new, plan.dt_s, window_s))
    recordings = facts.get("recordings", [])
    recorded = [*recordings, recording] if isinstance(recordings, list) else [recording]
    metadata = {**facts, "runs": runs + 1, "recordings": recorded}
    return _budget(plan, power, spread, energy, metadata)


def _running_max(values: Vector, reach: int) -> Vector:
    """Per column, the largest value within reach samples either side (edges: what there is)."""
    if reach <= 0:
        return values.copy()
    padded = np.pad(values, ((reach, reach), (0, 0)), mode="edge")
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * reach + 1, axis=0)
    result: Vector = windows.max(axis=-1)
    return result


def save_budget(budget: EnergyBudget, path: Path) -> None:
    """Write the budget to path (.npz), atomically."""
    metadata = {
        "plan_hash": budget.plan_hash,
        "task_hash": budget.task_hash,
        "dt_s": budget.dt_s,
        "facts": budget.metadata,
    }
    arrays = {name: getattr(budget, name) for name in _ARRAYS}
    save_npz(path, arrays, metadata, BUDGET_FORMAT_VERSION)


def load_budget(
    path: Path, *, plan_hash: str | None = None, task_hash: str | None = None
) -> EnergyBudget:
    """Read a budget; refuse one calibrated for another plan or task (BudgetMismatchError)."""
    arrays, metadata = load_npz(
        path,
        _ARRAYS,
        kind="energy budget",
        version=BUDGET_FORMAT_VERSION,
        unreadable=BudgetFileError,
        mismatch=BudgetMismatchError,
        remedy="calibrate again",
    )
    try:
        budget = EnergyBudget(
            plan_hash=string("plan_hash", metadata["plan_hash"]),
            task_hash=string("task_hash", metadata["task_hash"]),
            dt_s=number("dt_s", metadata["dt_s"]),
            metadata=dict(table("facts", metadata.get("facts", {}))),
            **arrays,
        )
    except (KeyError, TypeError, ValueError, ControlError, ValidationError) as exc:
        raise BudgetFileError(f"{path} holds an invalid energy budget ({exc})") from None
    budget.check(plan_hash=plan_hash, task_hash=task_hash, source=str(path))
    return budget
