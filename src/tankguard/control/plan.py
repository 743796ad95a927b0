"""The plan: the offline task-based optimisation's result (Sec. III-A), as the controller uses it.

Arrays are sampled on the optimiser's grid, times t_s[0] = 0 to the task's end, every dt_s:

- q, dq: the nominal joint trajectory q*(t), dq*(t) [rad, rad/s] (eq. 19's, the task-free
  term's reference in eq. 26);
- tau_tb: the task-based torque of eq. (19) [N m], J^T W + G_hat; tau_gravity is the part of
  it that is the arm's own gravity g(q*), which FCI adds by itself; tau_command =
  tau_tb - tau_gravity is what a controller sends (it keeps the payload's gravity);
- stiffness: k_o, k_p, k_v of eq. (15) [N m/rad, N/m, N/m];
- power = tau_command * dq per joint [W] and energy, its running integral (trapezoidal) from
  0 [J]: the nominal power and energy E_TB of the commanded torque per joint (Sec. IV);
- gripper: (time [s], action) of each gripper action, in order;
- learned, lineage: a plan made by iterative learning from runs of another
  (control.feedforward_learning) holds the feed-forward it learned, the part of tau_tb that is
  not the optimiser's (None: none), and its lineage: its parent's content hash, how many
  learning iterations lie behind it, and the learning law's settings.

A plan file is a numpy .npz with these arrays and one JSON metadata entry (format version, the
task's content hash, the parameters, the solver's status, iterations and each cost term).
Loading checks the version and, when asked, the task hash, and refuses a mismatch by name.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final, NamedTuple

import numpy as np

from tankguard.control.errors import ControlError
from tankguard.control.npz_file import load_npz, save_npz
from tankguard.control.solver_facts import SolverFacts
from tankguard.control.task_schema import GripperAction
from tankguard.protocol.robot import Vector
from tankguard.protocol.validation import ValidationError, integer, number, string, table

__all__ = [
    "PLAN_FORMAT_VERSION",
    "Plan",
    "PlanFileError",
    "PlanLineage",
    "PlanMismatchError",
    "PlanSample",
    "load_plan",
    "save_plan",
]

PLAN_FORMAT_VERSION: Final = 1
_ARRAYS: Final = ("q", "dq", "tau_tb", "tau_gravity", "stiffness")


class PlanFileError(ControlError):
    """A plan file cannot be read: missing, truncated, not a plan, or of another format."""


class PlanMismatchError(ControlError):
    """A plan was made for another task (its content hash differs) or another format version."""


@dataclass(frozen=True)
class PlanLineage:
    """Where a learned plan comes from: parent, its parent's content hash; iteration, the
    learning iterations behind it (1: learned from runs of an optimised plan); law, the
    learning law's settings (control.feedforward_learning.LearningLaw.to_json); runs, the
    recordings it learned from (their file names)."""

    parent: str
    iteration: int
    law: dict[str, float]
    runs: tuple[str, ...]

    def to_json(self) -> dict[str, object]:
        """The lineage as the plan file's metadata holds it."""
        return {
            "parent": self.parent,
            "iteration": self.iteration,
            "law": dict(self.law),
            "runs": list(self.runs),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, object]) -> PlanLineage:
        """The lineage from the plan file's metadata (KeyError, TypeError, ValidationError)."""
        law = table("lineage.law", data["law"])
        runs = data["runs"]
        if not isinstance(runs, list):
            raise TypeError(f"lineage.runs must be a list of file names, got {runs!r}")
        return cls(
            parent=string("lineage.parent", data["parent"]),
            iteration=integer("lineage.iteration", data["iteration"], minimum=1),
            law={str(k): number(f"lineage.law.{k}", v) for k, v in law.items()},
            runs=tuple(string(f"lineage.runs[{i}]", r) for i, r in enumerate(runs)),
        )


class PlanSample(NamedTuple):
    """The plan at one instant: q*, dq* [rad, rad/s], the torque to command [N m] (without the
    arm's gravity)."""

    q: Vector
    dq: Vector
    tau_command: Vector

    @property
    def power(self) -> Vector:
        """The nominal power of the commanded torque per joint [W]."""
        power: Vector = self.tau_command * self.dq
        return power


@dataclass(frozen=True, eq=False)
class Plan:
    """A task-based plan; see the module's docstring for the arrays' meaning.

    task_hash: the content hash of the task it was made for (control.task_schema.Task.content_hash);
    facts: what the optimiser found and how (None for a plan not made by it).
    """

    task_hash: str
    dt_s: float
    q: Vector
    dq: Vector
    tau_tb: Vector
    tau_gravity: Vector
    stiffness: Vector
    gripper: tuple[tuple[float, GripperAction], ...] = ()
    facts: SolverFacts | None = None
    learned: Vector | None = None
    lineage: PlanLineage | None = None
    _command: Vector = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt_s) and self.dt_s > 0.0):
            raise ControlError(f"a plan's dt_s must be > 0, got {self.dt_s}")
        n = self.q.shape[0]
        for name in _ARRAYS:
            array = getattr(self, name)
            width = 3 if name == "stiffness" else self.q.shape[1]
            if array.shape != (n, width) or not np.all(np.isfinite(array)):
                raise ControlError(
                    f"plan array {name} must be finite of shape ({n}, {width}), got {array.shape}"
                )
        if n < 2:
            raise ControlError(f"a plan needs at least 2 samples, got {n}")
        if (self.learned is None) != (self.lineage is None):
            raise ControlError("a learned plan has both its learned feed-forward and its lineage")
        if self.learned is not None and (
            self.learned.shape != self.tau_tb.shape or not np.all(np.isfinite(self.learned))
        ):
            raise ControlError(
                f"plan array learned must be finite of shape {self.tau_tb.shape}, got "
                f"{self.learned.shape}"
            )
        times = [t for t, _ in self.gripper]
        if times != sorted(times):
            raise ControlError(f"the plan's gripper actions must be in time order, got {times}")
        # Once, not per sample at 1 kHz.
        object.__setattr__(self, "_command", self.tau_tb - self.tau_gravity)

    @property
    def solved(self) -> SolverFacts:
        """The optimiser's facts; ControlError for a plan it did not make."""
        if self.facts is None:
            raise ControlError("this plan holds no solver facts: it was not made by the optimiser")
        return self.facts

    @property
    def t_s(self) -> Vector:
        """The sample times [s]."""
        return np.arange(self.q.shape[0], dtype=np.float64) * self.dt_s

    @property
    def duration_s(self) -> float:
        """The last sample's time [s]."""
        return float((self.q.shape[0] - 1) * self.dt_s)

    @property
    def tau_command(self) -> Vector:
        """tau_tb without the arm's gravity: what goes to FCI [N m] (a copy)."""
        return self._command.copy()

    @property
    def power(self) -> Vector:
        """The commanded torque's nominal power per joint, tau_command * dq [W]."""
        power: Vector = self._command * self.dq
        return power

    @property
    def energy(self) -> Vector:
        """The running integral of power from 0 per joint (trapezoidal) [J]; energy[-1] = E_TB."""
        power = self.power
        steps = 0.5 * (power[1:] + power[:-1]) * self.dt_s
        energy: Vector = np.vstack((np.zeros((1, power.shape[1])), np.cumsum(steps, axis=0)))
        return energy

    def sample(self, t_s: float) -> PlanSample:
        """The plan at t [s], linear between samples, held beyond the ends.

        q* is interpolated as a cubic Hermite curve through the samples' q* and dq*, so that it
        is consistent with dq*; the torque, dq* and power linearly (both continuous).
        """
        last = self.q.shape[0] - 1
        x = min(max(t_s / self.dt_s, 0.0), float(last))
        i = min(int(x), last - 1)
        s = x - i
        dq0, dq1 = self.dq[i], self.dq[i + 1]
        h00 = (1.0 + 2.0 * s) * (1.0 - s) ** 2
        h10 = s * (1.0 - s) ** 2
        h01 = s * s * (3.0 - 2.0 * s)
        h11 = s * s * (s - 1.0)
        q = h00 * self.q[i] + h10 * self.dt_s * dq0 + h01 * self.q[i + 1] + h11 * self.dt_s * dq1
        dq = (1.0 - s) * dq0 + s * dq1
        command = self._command
        tau = (1.0 - s) * command[i] + s * command[i + 1]
        return PlanSample(q, dq, tau)


def _facts(value: object) -> SolverFacts | None:
    """The solver's facts (none, or an empty table, for a plan not made by the optimiser)."""
    if value is None or value == {}:
        return None
    return SolverFacts.from_json(table("facts", value))


def _lineage(value: object) -> PlanLineage | None:
    """A learned plan's lineage (None for a plan the optimiser made)."""
    return None if value is None else PlanLineage.from_json(table("lineage", value))


def _gripper_events(value: object) -> tuple[tuple[float, GripperAction], ...]:
    """The plan file's gripper events: [time, action table] pairs."""
    if not isinstance(value, list):
        raise TypeError(f"gripper must be a list of [time, action] pairs, got {value!r}")
    events = []
    for i, entry in enumerate(value):
        if not (isinstance(entry, list) and len(entry) == 2):
            raise TypeError(f"gripper[{i}] must be a [time, action] pair, got {entry!r}")
        action = GripperAction.from_mapping(table(f"gripper[{i}][1]", entry[1]))
        events.append((number(f"gripper[{i}][0]", entry[0]), action))
    return tuple(events)


def save_plan(plan: Plan, path: Path) -> None:
    """Write the plan to path (.npz), atomically: a reader sees the old file or the new one."""
    metadata = {
        "task_hash": plan.task_hash,
        "dt_s": plan.dt_s,
        "gripper": [[t, action.to_mapping()] for t, action in plan.gripper],
        # {} without facts: the same v1 file an older tankguard reads.
        "facts": {} if plan.facts is None else plan.facts.to_json(),
    }
    arrays = {name: getattr(plan, name) for name in _ARRAYS}
    if plan.learned is not None and plan.lineage is not None:
        arrays["learned"] = plan.learned
        metadata["lineage"] = plan.lineage.to_json()
    save_npz(path, arrays, metadata, PLAN_FORMAT_VERSION)


def load_plan(path: Path, *, task_hash: str | None = None) -> Plan:
    """Read a plan; with task_hash, refuse one made for another task (PlanMismatchError)."""
    arrays, metadata = load_npz(
        path,
        _ARRAYS,
        kind="plan",
        version=PLAN_FORMAT_VERSION,
        unreadable=PlanFileError,
        mismatch=PlanMismatchError,
        remedy="plan the task again",
        optional=("learned",),
    )
    if task_hash is not None and metadata.get("task_hash") != task_hash:
        raise PlanMismatchError(
            f"{path} was planned for task {metadata.get('task_hash')!r}, not for this task "
            f"({task_hash!r}): plan this task again"
        )
    try:
        return Plan(
            task_hash=string("task_hash", metadata["task_hash"]),
            dt_s=number("dt_s", metadata["dt_s"]),
            gripper=_gripper_events(metadata["gripper"]),
            facts=_facts(metadata.get("facts")),
            lineage=_lineage(metadata.get("lineage")),
            **arrays,
        )
    except (KeyError, TypeError, ValueError, ControlError, ValidationError) as exc:
        raise PlanFileError(f"{path} holds an invalid plan ({exc})") from None
