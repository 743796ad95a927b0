"""The controller service: RobotState in, TorqueCommand out, once per tick.

The control law is injected (control.law.ControlLaw): this shell only decodes, calls the law,
encodes and publishes, so the safety controller replaces the law and nothing else. A law that
runs a task (control.law.TaskLaw) also gets its collision thresholds set on the robot before
the first tick, and its gripper actions sent as they fall due, without blocking the loop.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import zenoh

from tankguard.control.cartesian_impedance import BaselineController
from tankguard.control.energy_budget import load_budget
from tankguard.control.guarded import GuardedController
from tankguard.control.joint_impedance import HoldPose
from tankguard.control.law import ControlLaw, SafetyLaw, TaskLaw
from tankguard.control.plan import Plan, load_plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task import Task, default_task, load_task
from tankguard.control.task_based import TaskBasedController
from tankguard.protocol.codec import decode, encode
from tankguard.protocol.errors import DecodeError
from tankguard.protocol.messages import (
    RobotMode,
    RobotState,
    SafetyEvent,
    TankState,
    TorqueCommand,
)
from tankguard.protocol.transport import TransportConfig, TypedPublisher
from tankguard.services.errors import ServiceConfigError, ServiceError
from tankguard.services.gripper_client import GripperClient
from tankguard.services.planning import cached_plan_path
from tankguard.services.queries import read_answer
from tankguard.services.runtime import ServiceRuntime

__all__ = ["CONTROL_LAWS", "ControllerConfig", "main", "run_controller"]

SERVICE = "controller"
_QUERY_TIMEOUT_S: Final = 10.0


@dataclass(frozen=True)
class ControllerConfig:
    """robot_name: the robot's name in the key space; law: a name of CONTROL_LAWS; task: the task
    file of a task-running law (None: the shipped peg-in-hole task); plan: the plan file of the
    plan, guarded and monitor laws (None: the task's plan in the plan cache, see
    services.planning); budget: the energy budget (required by "guarded", optional for the
    monitor-only "monitor")."""

    robot_name: str = "panda"
    law: str = "hold"
    task: Path | None = None
    plan: Path | None = None
    budget: Path | None = None
    transport: TransportConfig = field(default_factory=TransportConfig)

    def __post_init__(self) -> None:
        if self.law not in CONTROL_LAWS:
            raise ServiceConfigError(
                f"controller.law {self.law!r} is not known: valid are {sorted(CONTROL_LAWS)}"
            )
        for name in ("task", "plan", "budget"):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, Path(getattr(self, name)))


def _task_of(config: ControllerConfig) -> Task:
    return default_task() if config.task is None else load_task(config.task)


def _plan_of(config: ControllerConfig, task: Task) -> Plan:
    """The plan file's plan, refused if made for another task."""
    path = config.plan if config.plan is not None else cached_plan_path(task)
    if not path.exists():
        raise ServiceConfigError(f"no plan at {path}: make one with `tankguard plan`")
    return load_plan(path, task_hash=task.content_hash)


def _plan_law(config: ControllerConfig) -> TaskBasedController:
    """The task's plan played with the task-free term."""
    task = _task_of(config)
    return TaskBasedController(_plan_of(config, task), task)


def _guarded(config: ControllerConfig, *, react: bool) -> GuardedController:
    """The plan through the tanks; "monitor" (react=False) runs without a budget if none given."""
    if react and config.budget is None:
        raise ServiceConfigError("controller.law 'guarded' needs controller.budget: calibrate")
    task = _task_of(config)
    budget = None if config.budget is None else load_budget(config.budget)
    return GuardedController(_plan_of(config, task), task, budget, RobotModel(), react=react)


# The laws a controller can run, by name; later issues add theirs here.
CONTROL_LAWS: dict[str, Callable[[ControllerConfig], ControlLaw]] = {
    "hold": lambda config: HoldPose(),
    "baseline": lambda config: BaselineController(_task_of(config), RobotModel()),
    "plan": _plan_law,
    "guarded": lambda config: _guarded(config, react=True),
    "monitor": lambda config: _guarded(config, react=False),
}


def _latest(subscriber: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]]) -> zenoh.Sample:
    """Block for a state, then skip any backlog: a late controller answers the newest tick."""
    sample = subscriber.handler.recv()
    while (newer := subscriber.handler.try_recv()) is not None:
        sample = newer
    return sample


def _set_collision_behavior(runtime: ServiceRuntime, law: TaskLaw) -> None:
    """Ask the robot for the task's thresholds before the first tick, as a libfranka program
    calls setCollisionBehavior before it starts a motion."""
    request = encode(law.task.controller.collision_behavior.to_message())
    key = runtime.keys.set_collision_behavior
    for reply in runtime.session.get(key, payload=request, timeout=_QUERY_TIMEOUT_S):
        answer = read_answer(reply)
        if not answer.success:
            raise ServiceError(f"the robot refused the task's thresholds: {answer.error}")
        return
    raise ServiceError(f"no robot answered {key} within {_QUERY_TIMEOUT_S:.0f} s")


def run_controller(runtime: ServiceRuntime, law: ControlLaw) -> None:
    """The loop: answer every state until the runtime stops."""
    keys = runtime.keys
    states = runtime.session.declare_subscriber(keys.state, zenoh.handlers.FifoChannel(256))
    commands = TypedPublisher(runtime.session, keys.command, TorqueCommand, realtime=True)
    task_law = law if isinstance(law, TaskLaw) else None
    safety = law if isinstance(law, SafetyLaw) else None
    tanks = TypedPublisher(runtime.session, keys.tank_state, TankState, realtime=False)
    safety_events = TypedPublisher(runtime.session, keys.safety_events, SafetyEvent, realtime=False)
    gripper = GripperClient(runtime.session, keys, SERVICE) if task_law is not None else None
    if task_law is not None:
        _set_collision_behavior(runtime, task_law)
    runtime.announce_alive()
    warned_mode: int | None = None
    while not runtime.stop.is_set():
        sample = _latest(states)
        try:
            state = decode(sample.payload.to_bytes(), RobotState)
        except DecodeError as exc:
            print(f"{SERVICE}: ignored a state: {exc}", file=sys.stderr, flush=True)
            continue
        if state.robot_mode not in {RobotMode.MOVE, warned_mode}:
            active = ", ".join(state.current_errors.active()) or "none"
            print(
                f"{SERVICE}: robot in mode {state.mode.name} at tick {state.seq}, errors: {active}",
                file=sys.stderr,
                flush=True,
            )
        warned_mode = state.robot_mode
        if task_law is None or gripper is None:
            commands.put(TorqueCommand(seq=state.seq, tau_d=law.tick(state)))
            continue
        before = task_law.elapsed_ns
        tau = task_law.tick(state)
        commands.put(TorqueCommand(seq=state.seq, tau_d=tau))
        if safety is not None and safety.tank_state is not None:
            tanks.put(safety.tank_state)
            for event in safety.take_events():
                safety_events.put(event)
        for action in task_law.events(before, task_law.elapsed_ns):
            gripper.request(action)
        gripper.poll()


def main(config: ControllerConfig) -> int:
    """Run the controller service until SIGINT/SIGTERM; the exit code."""
    law = CONTROL_LAWS[config.law](config)
    with ServiceRuntime(SERVICE, config.robot_name, config.transport) as runtime:
        return runtime.run(lambda: run_controller(runtime, law))
