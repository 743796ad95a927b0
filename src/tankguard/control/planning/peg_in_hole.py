"""A task file's planning problem: the Panda, the peg as payload, the spring plate, the phases.

The virtual frame moves from pose to pose as the baseline's does (control.virtual_frame,
minimum-jerk per phase from the TCP at Q_START), aiming at each phase's pose itself (never a
baseline_pose): the thesis's recommendation of a frame that moves smoothly rather than jumping
at the switches, so that the torque stays continuous whatever the stiffness. The null-space
posture and the payload's weight follow the baseline's schedules (posture_reference,
PayloadSchedule). m of eq. (16) is the upper bound of the Cartesian inertia
Lambda = (J M^-1 J^T)^-1 over the phases' postures, rotational and translational blocks. The
points of interest are the Panda's (control.points_of_interest), the peg's tip among them when
the task grasps it; each phase's body regions come from the task file.
"""

from __future__ import annotations

import numpy as np

from tankguard.control.cartesian_impedance import posture_reference
from tankguard.control.payload import PayloadSchedule, peg_com_in_tcp
from tankguard.control.planning.problem import (
    PlanningProblem,
    PlateContact,
    PreImpact,
    StiffnessBounds,
    frame_on_grid,
)
from tankguard.control.points_of_interest import panda_points_of_interest
from tankguard.control.robot_model import RobotModel
from tankguard.control.task_loader import phase_joint_positions
from tankguard.control.task_schema import GripperActionKind, Task
from tankguard.control.timeline import PhaseTimeline
from tankguard.protocol.body_regions import BODY_REGIONS
from tankguard.protocol.robot import Q_START, TCP_FRAME, Vector

__all__ = ["cartesian_inertia_bound", "problem_from_task"]


def cartesian_inertia_bound(model: RobotModel, postures: list[Vector]) -> tuple[float, float]:
    """(rotational [kg m^2], translational [kg]) largest eigenvalues of Lambda's diagonal
    blocks over the postures."""
    rotational, translational = 0.0, 0.0
    for q in postures:
        _, jacobian = model.kinematics(q)
        inertia = np.linalg.inv(jacobian @ np.linalg.solve(model.mass(q), jacobian.T))
        translational = max(translational, float(np.linalg.eigvalsh(inertia[:3, :3])[-1]))
        rotational = max(rotational, float(np.linalg.eigvalsh(inertia[3:, 3:])[-1]))
    return rotational, translational


def _tip_in_tcp(task: Task) -> tuple[float, float, float]:
    """The peg's bottom in the TCP frame once grasped (at the first grasp's pose)."""
    for phase in task.phases:
        if phase.gripper is not None and phase.gripper.action is GripperActionKind.GRASP:
            pose = task.pose(phase.pose)
            tip = pose.rotation().T @ (np.array(task.environment.peg_base) - pose.position)
            return (float(tip[0]), float(tip[1]), float(tip[2]))
    return (0.0, 0.0, 0.0)


def problem_from_task(task: Task, model: RobotModel | None = None) -> PlanningProblem:
    """The task's planning problem on its [controller.planning] grid."""
    model = model if model is not None else RobotModel()
    bare = model.with_payload(0.0, (0.0, 0.0, 0.0))
    world = task.environment
    loaded = bare.with_payload(world.peg_mass, peg_com_in_tcp(task))
    parameters = task.controller
    dt = parameters.planning.dt
    timeline = PhaseTimeline(task)
    q0 = np.array(Q_START)
    targets = tuple(task.phase_pose(i).transform() for i in range(len(task.phases)))
    frame = frame_on_grid(timeline, targets, bare.t_world_tcp(q0), dt)
    postures = phase_joint_positions(task, bare, q0)
    payload = PayloadSchedule(timeline, round(parameters.baseline.payload_ramp * 1e9))
    gripper = tuple(
        (end * 1e-9, phase.gripper)
        for phase, end in zip(timeline.phases, timeline.ends_ns, strict=True)
        if phase.gripper is not None
    )
    baseline = parameters.baseline
    tip_in_tcp = _tip_in_tcp(task)
    return PlanningProblem(
        name=task.name,
        task_hash=task.content_hash,
        bare=bare.pinocchio_model,
        loaded=loaded.pinocchio_model,
        tcp_frame=TCP_FRAME,
        q0=q0,
        dt=dt,
        frame_rotation=frame.rotation,
        frame_position=frame.position,
        frame_twist=frame.twist,
        posture=np.array([posture_reference(s, q0, postures) for s in frame.samples]),
        payload=np.array([payload.weight(round(k * dt * 1e9)) for k in range(len(frame.samples))]),
        phase_end_steps=tuple(round(end * 1e-9 / dt) for end in timeline.ends_ns),
        targets=targets,
        parameters=parameters,
        bounds=StiffnessBounds.of(parameters),
        damping_mass=cartesian_inertia_bound(bare, [q0, *postures]),
        nullspace=(baseline.nullspace_stiffness, baseline.nullspace_damping),
        initial_stiffness=(
            baseline.rotational_stiffness,
            baseline.translational_stiffness,
            baseline.translational_stiffness,
        ),
        contact=PlateContact(
            plate_z=world.plate_rest[2],
            stiffness=world.spring_stiffness,
            tip_in_tcp=tip_in_tcp,
            centre_xy=world.block_xy,
            half_width=world.peg_radius + world.hole_clearance,
        ),
        gripper=gripper,
        pre_impact=PreImpact(
            panda_points_of_interest(tip_in_tcp if task.first_grasp() is not None else None),
            tuple(
                (phase.name, tuple(BODY_REGIONS[r] for r in phase.regions)) for phase in task.phases
            ),
        ),
    )
