"""How a recorded task run moved: the figures the plan and the baseline are compared on.

From the recorded RobotStates (the robot's own signals; the plate's energy from the sim's
truth): each phase end's TCP distance from the phase's target, the metabolic cost of eq. (4.1)
(sum_j int (C tau_j^2 + tau_j dq_j)^+ dt, with the measured link torque tau_J, gravity
included, as the motors deliver it), the peak rate of the commanded torque, and the peak energy
in the task's spring plate.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from tankguard.analysis.run_data import read_run, row_at
from tankguard.control.cartesian_impedance import BaselineController
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_schema import Task
from tankguard.control.timeline import PhaseTimeline
from tankguard.protocol.codec import decode, typename_of
from tankguard.protocol.json_record import JsonRecord
from tankguard.protocol.messages import RobotState
from tankguard.recording import read_messages
from tankguard.recording.errors import RecordingError

__all__ = ["MotionFigures", "baseline_peak_spring_energy", "motion_figures"]

_STATE = typename_of(RobotState)


@dataclass(frozen=True)
class MotionFigures(JsonRecord):
    """phase_end_errors_mm: per phase; metabolic_cost_j [J]; peak_torque_rate [N m/s];
    peak_plate_energy_j [J] (0 without the sim's truth)."""

    phase_end_errors_mm: tuple[float, ...]
    metabolic_cost_j: float
    peak_torque_rate: float
    peak_plate_energy_j: float


def motion_figures(path: str | os.PathLike[str], task: Task) -> MotionFigures:
    """The figures of a recorded run of task (read once, analysis.run_data)."""
    run = read_run(path)
    states = run.states
    if len(states) < 2:
        raise RecordingError(f"{path} holds fewer than two RobotStates: no motion to judge")
    t = run.task_time_s()
    # o_t_ee is column-major: the translation is elements 12..14.
    positions = states["o_t_ee"][:, 12:15]
    tau, dq = states["tau_j"], states["dq"]
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2]))
    power = task.controller.c_loss * tau**2 + tau * dq
    metabolic = float(np.sum(np.maximum(power, 0.0) * dt[:, None]))
    rate = np.abs(np.diff(states["tau_j_d"], axis=0)) / np.diff(t)[:, None]
    errors = []
    for i, end in enumerate(PhaseTimeline(task).ends_ns):
        k = int(row_at(t, end * 1e-9))
        target = np.array(task.phase_pose(i).position)
        errors.append(round(float(np.linalg.norm(positions[k] - target)) * 1e3, 3))
    compression = float(run.world["spring_compression"].max()) if len(run.world) else 0.0
    stiffness = task.environment.spring_stiffness
    return MotionFigures(
        phase_end_errors_mm=tuple(errors),
        metabolic_cost_j=round(metabolic, 3),
        peak_torque_rate=round(float(rate.max()), 1),
        peak_plate_energy_j=round(0.5 * stiffness * compression**2, 4),
    )


def baseline_peak_spring_energy(path: str | os.PathLike[str], task: Task) -> float:
    """The baseline's Cartesian spring's largest potential energy in a recorded baseline run
    [J]: the law replayed on the recorded states (it is deterministic) to read its spring."""
    law = BaselineController(task, RobotModel())
    peak = 0.0
    for message in read_messages(path):
        if message.typename == _STATE:
            law.tick(decode(message.payload, RobotState))
            peak = max(peak, law.spring_energy())
    return peak
