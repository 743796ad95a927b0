"""The controller service: RobotState in, TorqueCommand out, once per tick.

The control law is injected (control.law.ControlLaw): this shell only decodes, calls the law,
encodes and publishes, so the safety controller replaces the law and nothing else. A law that
runs a task (control.law.TaskLaw) also gets its collision thresholds set on the robot before
the first tick, and its gripper actions sent as they fall due, without blocking the loop.
The controller holds the robot's lease (services.lease_client) from before its first tick and
releases it when it stops; every command and query carries it.
"""

from __future__ import annotations

import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import numpy as np
import zenoh

from tankguard.control.law import ControlLaw, SafetyLaw, TaskLaw
from tankguard.control.law_name import LawName
from tankguard.control.laws import LawFiles, build_law
from tankguard.protocol.codec import decode, encode
from tankguard.protocol.errors import DecodeError
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.messages import (
    RobotMode,
    RobotState,
    SafetyEvent,
    TankState,
    TorqueCommand,
)
from tankguard.protocol.robot import NUM_JOINTS
from tankguard.protocol.transport import TransportConfig, TypedPublisher
from tankguard.protocol.validation import integer, path, reraised, string
from tankguard.services.errors import ServiceConfigError, ServiceError
from tankguard.services.gripper_client import GripperClient
from tankguard.services.lease_client import RobotLease
from tankguard.services.runtime import ServiceRuntime

__all__ = ["ControllerConfig", "main", "run_controller"]

SERVICE = "controller"
_QUERY_TIMEOUT_S: Final = 10.0
_MAX_POLL_US: Final = 10_000  # ten periods: past that the robot is not ticking at 1 kHz


@dataclass(frozen=True)
class ControllerConfig:
    """robot_name: the robot's name in the key space; law: the control law to run (a LawName);
    task, plan, budget: the files it needs (see control.laws.LawFiles); poll_us: how long the
    loop polls for the next state before it blocks for it [us]. 0 (the default) blocks at once,
    right when the controller shares its CPU with the robot-server (lock-step, `tankguard up`
    pinned). In real time on a CPU of its own, polling keeps that CPU awake: a virtual CPU that
    went idle takes hundreds of microseconds to wake for the state (see the README's Figures)."""

    robot_name: str = DEFAULT_ROBOT_NAME
    law: LawName = LawName.HOLD
    task: Path | None = None
    plan: Path | None = None
    budget: Path | None = None
    poll_us: int = 0
    transport: TransportConfig = field(default_factory=TransportConfig)

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "law", LawName(self.law))
        except ValueError:
            raise ServiceConfigError(
                f"controller.law {self.law!r} is not known: valid are {[n.value for n in LawName]}"
            ) from None
        with reraised(ServiceConfigError.from_validation):
            string("controller.robot_name", self.robot_name)
            integer("controller.poll_us", self.poll_us, minimum=0, maximum=_MAX_POLL_US)
            for name in ("task", "plan", "budget"):
                if getattr(self, name) is not None:
                    object.__setattr__(self, name, path(f"controller.{name}", getattr(self, name)))

    @property
    def files(self) -> LawFiles:
        """The files the law is built from."""
        return LawFiles(task=self.task, plan=self.plan, budget=self.budget)


def _latest(
    subscriber: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]], poll_ns: int
) -> zenoh.Sample:
    """The next state: polled for up to poll_ns, then blocked for; then skip any backlog, as
    a late controller answers the newest tick."""
    handler = subscriber.handler
    give_up = time.perf_counter_ns() + poll_ns
    # Yielding, so that whatever else runs on this CPU (zenoh's threads, the recorder) does.
    while (sample := handler.try_recv()) is None and time.perf_counter_ns() < give_up:
        os.sched_yield()
    if sample is None:
        sample = handler.recv()
    while (newer := handler.try_recv()) is not None:
        sample = newer
    return sample


def _set_collision_behavior(lease: RobotLease, keys: RobotKeys, law: TaskLaw) -> None:
    """Ask the robot for the task's thresholds before the first tick, as a libfranka program
    calls setCollisionBehavior before it starts a motion."""
    request = encode(law.task.controller.collision_behavior.to_message())
    answer = lease.query(keys.set_collision_behavior, request, _QUERY_TIMEOUT_S)
    if not answer.success:
        raise ServiceError(f"the robot refused the task's thresholds: {answer.error}")


def run_controller(
    runtime: ServiceRuntime,
    law: ControlLaw,
    lease: RobotLease,
    states: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]],
    poll_us: int = 0,
) -> None:
    """The loop: answer every state (on the subscriber declared before the claim, so that the
    state a new lease gets is not missed) until the runtime stops; poll_us as ControllerConfig.
    The law ticks from the robot's first state in MOVE on; before it, a zero torque answers."""
    keys = runtime.keys
    commands = TypedPublisher(
        runtime.session,
        keys.loop_command,
        TorqueCommand,
        realtime=True,
        attachment=lease.attachment,
    )
    task_law = law if isinstance(law, TaskLaw) else None
    safety = law if isinstance(law, SafetyLaw) else None
    tanks = TypedPublisher(runtime.session, keys.tank_state, TankState, realtime=False)
    safety_events = TypedPublisher(runtime.session, keys.safety_events, SafetyEvent, realtime=False)
    gripper = GripperClient(lease, keys, SERVICE) if task_law is not None else None
    if task_law is not None:
        _set_collision_behavior(lease, keys, task_law)
    runtime.announce_alive()
    warned_mode: int | None = None
    moved = False
    while not runtime.stop.is_set():
        sample = _latest(states, poll_us * 1000)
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
        if not moved and state.robot_mode != RobotMode.MOVE:
            # A robot that starts torque control on the first command (the fci bridge) shows
            # states from before the motion, and its clock runs on while the motion starts:
            # they get a zero torque, and the law's clock starts with the motion's first
            # state, as a libfranka control callback's does.
            commands.put(TorqueCommand(seq=state.seq, tau_d=np.zeros(NUM_JOINTS)))
            continue
        moved = True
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
    law = build_law(config.law, config.files)
    with ServiceRuntime(SERVICE, config.robot_name, config.transport) as runtime:
        keys = runtime.keys
        states = runtime.session.declare_subscriber(
            keys.loop_state, zenoh.handlers.FifoChannel(256)
        )
        with RobotLease(runtime.session, keys, SERVICE) as lease:
            return runtime.run(
                lambda: run_controller(runtime, law, lease, states, config.poll_us),
                before_close=lease.release,
            )
