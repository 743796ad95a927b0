"""A stand-in plan for the guarded tests: a recorded baseline run replayed as a plan.

Not the optimiser's plan (issue 4's `tankguard plan`): q*, dq* are the run's measured joint
positions and velocities, tau_TB the commands it sent plus the model's gravity at q*. Played by
TaskBasedController it repeats that run, which is what the safety layer's tests need: a plan
that completes the task in the sim.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tankguard.control.plan import Plan
from tankguard.control.robot_model import RobotModel
from tankguard.control.task import Task
from tankguard.control.timeline import PhaseTimeline
from tankguard.protocol.codec import decode, typename_of
from tankguard.protocol.messages import RobotState, TorqueCommand
from tankguard.recording import read_messages

__all__ = ["plan_from_recording"]


def plan_from_recording(path: Path, task: Task, model: RobotModel) -> Plan:
    states: dict[int, RobotState] = {}
    commands: dict[int, TorqueCommand] = {}
    for message in read_messages(path):
        if message.typename == typename_of(RobotState):
            state = decode(message.payload, RobotState)
            states[state.seq] = state
        elif message.typename == typename_of(TorqueCommand):
            command = decode(message.payload, TorqueCommand)
            commands[command.seq] = command
    seqs = sorted(set(states) & set(commands))
    q = np.array([states[k].q for k in seqs])
    gravity = np.array([model.gravity(x) for x in q])
    timeline = PhaseTimeline(task)
    return Plan(
        task_hash=task.content_hash,
        dt_s=1e-3,
        q=q,
        dq=np.array([states[k].dq for k in seqs]),
        tau_tb=np.array([commands[k].tau_d for k in seqs]) + gravity,
        tau_gravity=gravity,
        stiffness=np.zeros((len(seqs), 3)),
        gripper=tuple(
            (end * 1e-9, phase.gripper)
            for end, phase in zip(timeline.ends_ns, timeline.phases, strict=True)
            if phase.gripper is not None
        ),
        metadata={"source": "a recorded baseline run (test stand-in, not optimised)"},
    )
