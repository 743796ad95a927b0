"""A task run in one process, without transport: the emulated robot, its hand, a task law.

DESIGN.md's batch mode: the cores the services wrap, driven tick by tick in lock-step, with
what the recorder would have written (the robot's states and the controller's commands, tanks
and safety events, the hand's state at 100 Hz, the world's truth) in an MCAP file, so the same
analysis reads both. It also offers what the robot-server does not: sim-only pushes on the
robot's bodies (Push: at chosen task times, an unplanned collision, a hand moving the arm; or
until a condition on the robot's state, the battery's probe), and
detectors (control.detection) run live on each tick's state and tanks, as a controller would.
A human body part in the scene (SimConfig.human) has its truth recorded under sim/human_truth;
the contact truth (sim/ground_truth, as the robot-server publishes it) on request, as it costs
a contact walk a tick.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Final, Protocol

import numpy as np

from tankguard.backends.sim import SimBackend
from tankguard.control.detection import Detection, Detector
from tankguard.control.gripper_request import request_payload
from tankguard.control.law import SafetyLaw, TaskLaw
from tankguard.protocol.codec import decode
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME, RobotKeys
from tankguard.protocol.messages import GripperGrasp, GripperMove, RobotState, TorqueCommand
from tankguard.protocol.robot import Vector
from tankguard.recording import McapWriter, WriterOptions
from tankguard.sim_robot.config import SimConfig
from tankguard.workflows.errors import WorkflowConfigError

__all__ = ["BodyPush", "Push", "run_in_process"]

_GRIPPER_STATE_EVERY: Final = 10  # ticks, as the robot-server: GripperState at 100 Hz


class Push(Protocol):
    """Sim only: a wrench on a robot body that the runner asks for before each tick, so that
    a push may end on what the robot did (analysis.battery.probe.ProbePush)."""

    @property
    def body(self) -> str:
        """The robot body pushed."""
        ...

    def wrench_at(self, elapsed_ns: int, state: RobotState) -> Vector | None:
        """[N, N m] base frame, at the body's centre of mass, over the tick after state (at
        task time elapsed_ns); None: no push."""
        ...


@dataclass(frozen=True)
class BodyPush:
    """Sim only: a wrench [N, N m] (base frame, at the body's centre of mass) on a robot body
    over [start_s, start_s + duration_s) of task time."""

    body: str
    wrench: tuple[float, float, float, float, float, float]
    start_s: float
    duration_s: float

    def __post_init__(self) -> None:
        if len(self.wrench) != 6 or not np.all(np.isfinite(self.wrench)):
            raise WorkflowConfigError(f"a push's wrench must be 6 finite numbers: {self.wrench}")
        if not (self.start_s >= 0.0 and self.duration_s > 0.0):
            raise WorkflowConfigError(f"a push needs start_s >= 0 and duration_s > 0: {self}")

    def wrench_at(self, elapsed_ns: int, state: RobotState) -> Vector | None:
        """The wrench while it acts at this task time [ns] (a Push)."""
        t = elapsed_ns * 1e-9
        return np.array(self.wrench) if self.start_s <= t < self.start_s + self.duration_s else None


def run_in_process(
    law: TaskLaw,
    config: SimConfig,
    output: Path,
    *,
    ticks: int | None = None,
    pushes: Sequence[Push] = (),
    detectors: Sequence[Detector] = (),
    robot: str = DEFAULT_ROBOT_NAME,
    truth: bool = False,
) -> dict[str, Detection | None]:
    """Run the law for ticks (None: the task's duration) and record the run to output (with
    the contact truth if truth); the detectors' first alarms by name."""
    keys = RobotKeys(robot)
    backend = SimBackend(config)
    sim = backend.robot
    sim.set_collision_behavior(law.task.controller.collision_behavior.to_message())
    safety = law if isinstance(law, SafetyLaw) else None
    ticks = round(law.task.duration * 1000) if ticks is None else ticks
    pushing: set[int] = set()
    with McapWriter(output, WriterOptions(overwrite=True)) as writer:
        state = backend.state
        for _ in range(ticks):
            writer.write_message(keys.state, state, state.time)
            before = law.elapsed_ns
            command = TorqueCommand(seq=state.seq, tau_d=law.tick(state))
            writer.write_message(keys.command, command, state.time)
            tanks = safety.tank_state if safety is not None else None
            for detector in detectors:
                detector.update(state, tanks)
            if safety is not None and safety.tank_state is not None:
                writer.write_message(keys.tank_state, safety.tank_state, state.time)
                for event in safety.take_events():
                    writer.write_message(keys.safety_events, event, state.time)
            for action in law.events(before, law.elapsed_ns):
                _start_gripper_action(backend, keys, request_payload(keys, action))
            wrenches = {i: push.wrench_at(law.elapsed_ns, state) for i, push in enumerate(pushes)}
            now = {i: wrench for i, wrench in wrenches.items() if wrench is not None}
            for i in pushing - now.keys():
                sim.apply_external_wrench(pushes[i].body, np.zeros(6))
            for i, wrench in now.items():
                sim.apply_external_wrench(pushes[i].body, wrench)
            pushing = set(now)
            state, _ = backend.step(command)
            backend.hand.poll()
            if state.seq % _GRIPPER_STATE_EVERY == 0:
                writer.write_message(keys.gripper_state, backend.hand.state(state.time), state.time)
            if truth:
                writer.write_message(keys.sim_ground_truth, backend.ground_truth(), state.time)
            world = backend.world_truth()
            if world is not None:
                writer.write_message(keys.sim_world_truth, world, state.time)
            human = backend.human_truth()
            if human is not None:
                writer.write_message(keys.sim_human_truth, human, state.time)
    return {detector.name: detector.first for detector in detectors}


def _start_gripper_action(backend: SimBackend, keys: RobotKeys, request: tuple[str, bytes]) -> None:
    """Start an action as the gripper server would on receiving the controller's query."""
    key, payload = request
    if key == keys.gripper_grasp:
        backend.hand.start_grasp(decode(payload, GripperGrasp))
    elif key == keys.gripper_move:
        backend.hand.start_move(decode(payload, GripperMove))
    else:
        backend.hand.start_homing()
