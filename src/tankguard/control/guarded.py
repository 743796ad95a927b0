"""The safety-aware controller: the plan's law routed through energy tanks, with Fig. 5's reaction.

Each tick: tau_c = tau_TB + tau_TF from TaskBasedController (eq. 12); the tanks draw tau_c dq
and get the budget's power (energy_tank, energy_budget); any tank outside its bounds is a
detected collision and starts the reaction (reaction: decouple, drain, comply). The tick's
TankState and any SafetyEvent are kept for the service to publish.

With react=False (monitor-only, for calibration runs) the tanks are computed and published and
collisions reported, but tau_c is always sent; without a budget nothing is injected and the
bounds are infinite (a first run has no budget yet).
"""

from __future__ import annotations

from typing import Final

import numpy as np
import numpy.typing as npt

from tankguard.control.energy_budget import EnergyBudget, plan_content_hash
from tankguard.control.energy_tank import EnergyTanks
from tankguard.control.errors import ControlError
from tankguard.control.payload import PayloadGravity
from tankguard.control.plan import Plan
from tankguard.control.reaction import GuardMode, PushWatch, next_mode, reaction_torque
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_based import TaskBasedController
from tankguard.control.task_schema import GripperAction, Task
from tankguard.protocol.messages import RobotState, SafetyEvent, SafetyEventKind, TankState
from tankguard.protocol.robot import NUM_JOINTS, Vector

__all__ = ["KINETIC_ENERGY_THRESHOLD_J", "GuardedController"]

KINETIC_ENERGY_THRESHOLD_J: Final = 1e-3
"""[J] below this the drain ends and the arm turns compliant: the arm's kinetic energy at a
TCP speed of roughly 1-2 cm/s, so the arm has nearly stopped when it lets go."""

_ENTRY_EVENT: Final = {
    GuardMode.DRAINING: SafetyEventKind.DRAIN_STARTED,
    GuardMode.COMPLIANT: SafetyEventKind.COMPLIANT,
}


class GuardedController:
    """TaskBasedController through per-joint energy tanks, with detection and reaction.

    A TaskLaw and a SafetyLaw (control.law). Raises BudgetMismatchError if the budget was
    calibrated for another plan or task, ControlError if asked to react without a budget.
    """

    def __init__(
        self,
        plan: Plan,
        task: Task,
        budget: EnergyBudget | None,
        model: RobotModel,
        *,
        react: bool = True,
        kinetic_energy_threshold: float = KINETIC_ENERGY_THRESHOLD_J,
    ) -> None:
        self._law = TaskBasedController(plan, task)
        self._plan_hash = plan_content_hash(plan)
        self._task_hash = task.content_hash
        if budget is None and react:
            raise ControlError("a guarded run needs an energy budget: calibrate first")
        if budget is not None:
            budget.check(plan_hash=self._plan_hash, task_hash=self._task_hash)
        if not (np.isfinite(kinetic_energy_threshold) and kinetic_energy_threshold > 0.0):
            raise ControlError(
                f"the kinetic energy threshold must be > 0 J, got {kinetic_energy_threshold}"
            )
        self._budget = budget
        self._model = model
        self._damping = (task.controller.b_drain, task.controller.b_tf)
        ramp_ns = round(task.controller.baseline.payload_ramp * 1e9)  # the plan's schedule
        self._payload = PayloadGravity(task, model, ramp_ns)
        self._threshold = kinetic_energy_threshold
        # The same threshold: the drain may leave the arm this much energy, or take it in. One
        # watch a run: compliance is latched, so there is one drain at most.
        self._push = PushWatch(kinetic_energy_threshold)
        energy = budget.initial_energy if budget is not None else task.controller.e_tf
        self._tanks = EnergyTanks(energy)
        self._mode = GuardMode.COUPLED if react else GuardMode.MONITORING
        self._no_power = np.zeros(NUM_JOINTS)
        self._unbounded = (np.full(NUM_JOINTS, -np.inf), np.full(NUM_JOINTS, np.inf))
        self._was_out = False
        self._started = False
        self._previous_ns = 0
        self._tank_state: TankState | None = None
        self._events: list[SafetyEvent] = []

    @property
    def task(self) -> Task:
        """The task being run."""
        return self._law.task

    @property
    def elapsed_ns(self) -> int:
        """[ns] task time at the last tick."""
        return self._law.elapsed_ns

    @property
    def mode(self) -> GuardMode:
        """The safety layer's mode after the last tick."""
        return self._mode

    @property
    def tank_state(self) -> TankState | None:
        """The last tick's tanks (None before the first tick)."""
        return self._tank_state

    def take_events(self) -> list[SafetyEvent]:
        """The transitions since the last call, in order."""
        events, self._events = self._events, []
        return events

    def events(self, t_prev: int, t: int) -> list[GripperAction]:
        """The plan's gripper actions due in (t_prev, t] [ns]."""
        return self._law.events(t_prev, t)

    def tick(self, state: RobotState) -> Vector:
        """The command answering this state [N m], without gravity."""
        task_based, task_free, _ = self._law.torques(state)
        tau_c: Vector = task_based + task_free
        elapsed = self._law.elapsed_ns
        dt_s = (elapsed - self._previous_ns) * 1e-9
        self._previous_ns = elapsed
        if self._budget is not None:
            i = self._budget.index(elapsed)
            power = self._budget.power[i]
            lower, upper = self._budget.lower[i], self._budget.upper[i]
        else:
            power, (lower, upper) = self._no_power, self._unbounded
        coupled = self._mode in (GuardMode.MONITORING, GuardMode.COUPLED)
        flows = self._tanks.step(tau_c, state.dq, power, dt_s, coupled=coupled)
        energy = self._tanks.energy
        outside = (energy < lower) | (energy > upper)
        out = bool(outside.any())
        kinetic = self._model.kinetic_energy(state.q, state.dq)
        # The held payload's gravity, once a tick: the drain's work and the reaction both use it.
        hold: Vector | None = None
        pushed = False
        if self._mode is GuardMode.DRAINING:
            hold = self._payload.torque(elapsed, state.q)
            applied = state.tau_j_d - hold
            pushed = self._push.pushed(kinetic, float(applied @ state.dq) * dt_s)
        mode = next_mode(self._mode, out, kinetic, self._threshold, pushed)

        if not self._started:
            self._started = True
            self._event(state, SafetyEventKind.STARTED, mode, outside, energy, kinetic)
        if out and not self._was_out and coupled:
            self._event(state, SafetyEventKind.COLLISION_DETECTED, mode, outside, energy, kinetic)
        self._was_out = out
        if mode is not self._mode:
            self._event(state, _ENTRY_EVENT[mode], mode, outside, energy, kinetic)
        self._mode = mode

        self._tank_state = TankState(
            seq=state.seq,
            time=state.time,
            task_time=elapsed,
            mode=int(mode),
            coupled=mode in (GuardMode.MONITORING, GuardMode.COUPLED),
            energy=energy,
            lower=lower,
            upper=upper,
            injected_power=flows.injected,
            drawn_power=flows.drawn,
            kinetic_energy=kinetic,
        )
        if mode not in (GuardMode.DRAINING, GuardMode.COMPLIANT):
            hold = self._no_power
        elif hold is None:
            hold = self._payload.torque(elapsed, state.q)
        return reaction_torque(mode, tau_c, state.dq, self._damping, hold)

    def _event(
        self,
        state: RobotState,
        kind: SafetyEventKind,
        mode: GuardMode,
        outside: npt.NDArray[np.bool_],
        energy: Vector,
        kinetic: float,
    ) -> None:
        self._events.append(
            SafetyEvent(
                seq=state.seq,
                time=state.time,
                task_time=self._law.elapsed_ns,
                kind=int(kind),
                mode=int(mode),
                joints=outside.copy(),
                energy=energy,
                kinetic_energy=kinetic,
                plan_hash=self._plan_hash,
                task_hash=self._task_hash,
            )
        )
