"""The thesis's double-pendulum case study (Sec. 1.5.5) as a small planning problem.

Two 0.5 m links of 1 kg (uniform rods) hang from revolute joints about y, swinging in the
vertical x-z plane, the TCP at the second link's tip. The task: two 1.5 s phases to two poses
the arm can reach exactly (taken from its forward kinematics), 10 stiffness coefficients per
curve, the optimiser's full cost and machinery; it solves in seconds, so tests exercise the
whole optimisation on it.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Final

import numpy as np
import pinocchio as pin

from tankguard.control.planning.problem import (
    PlanningProblem,
    PreImpact,
    StiffnessBounds,
    frame_on_grid,
)
from tankguard.control.points_of_interest import PointOfInterest
from tankguard.control.task_parameters import ControllerParameters, PlanningParameters
from tankguard.control.task_schema import Phase, Pose, Task
from tankguard.control.timeline import PhaseTimeline
from tankguard.protocol.body_regions import BODY_REGIONS, BodyRegion
from tankguard.protocol.robot import Vector

__all__ = ["LINK_LENGTH", "LINK_MASS", "double_pendulum_model", "double_pendulum_problem"]

LINK_LENGTH: Final = 0.5  # [m]
LINK_MASS: Final = 1.0  # [kg]
TIP_FRAME: Final = "tip"
_START: Final = (0.3, 0.6)  # [rad]
_TARGETS: Final = ((0.9, 0.2), (0.5, 1.1))  # [rad]: the poses are where these put the tip
_DURATION: Final = 1.5  # [s] a phase


def double_pendulum_model() -> pin.Model:
    """The pendulum as a pinocchio model, its tip frame TIP_FRAME."""
    model = pin.Model()
    rod = pin.Inertia.FromCylinder(LINK_MASS, 0.01, LINK_LENGTH)
    # The cylinder's axis is z: the links hang along -z from each joint.
    inertia = pin.Inertia(rod.mass, np.array([0.0, 0.0, -LINK_LENGTH / 2]), rod.inertia)
    parent = 0
    placement = pin.SE3.Identity()
    for i in range(2):
        parent = model.addJoint(parent, pin.JointModelRY(), placement, f"joint{i + 1}")
        model.appendBodyToJoint(parent, inertia, pin.SE3.Identity())
        placement = pin.SE3(np.eye(3), np.array([0.0, 0.0, -LINK_LENGTH]))
    model.addFrame(pin.Frame(TIP_FRAME, parent, 0, placement, pin.FrameType.OP_FRAME))
    return model


def _tip(model: pin.Model, q: Vector) -> Vector:
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    return np.array(data.oMf[model.getFrameId(TIP_FRAME)].homogeneous)


def double_pendulum_problem(
    parameters: PlanningParameters | None = None,
    *,
    k_max: float = 1e4,
    regions: tuple[BodyRegion, ...] = (),
    duration: float = _DURATION,
) -> PlanningProblem:
    """The case study; planning parameters as given (default: PlanningParameters's); regions:
    the body regions both phases may meet, the tip their one point of interest; duration [s]
    of each phase."""
    model = double_pendulum_model()
    q0 = np.array(_START)
    reached = tuple(_tip(model, np.array(q)) for q in _TARGETS)
    poses = tuple(
        Pose(f"pose{i}", tuple(T[:3, 3]), tuple(pin.Quaternion(T[:3, :3]).coeffs()[[3, 0, 1, 2]]))
        for i, T in enumerate(reached)
    )
    phases = tuple(
        Phase(f"phase{i}", pose.name, duration, regions=regions) for i, pose in enumerate(poses)
    )
    planning = parameters if parameters is not None else PlanningParameters()
    controller = replace(
        ControllerParameters(), t_final=2 * duration, n_coefs=10, k_max=k_max, planning=planning
    )
    task = Task("double_pendulum", poses, phases, controller=controller)
    dt = planning.dt
    timeline = PhaseTimeline(task)
    targets = tuple(pose.transform() for pose in poses)
    frame = frame_on_grid(timeline, targets, _tip(model, q0), dt)
    return PlanningProblem(
        name=task.name,
        task_hash=task.content_hash,
        bare=model,
        loaded=None,
        tcp_frame=TIP_FRAME,
        q0=q0,
        dt=dt,
        frame_rotation=frame.rotation,
        frame_position=frame.position,
        frame_twist=frame.twist,
        posture=np.tile(q0, (len(frame.samples), 1)),
        payload=np.zeros(len(frame.samples)),
        phase_end_steps=tuple(round(end * 1e-9 / dt) for end in timeline.ends_ns),
        targets=targets,
        parameters=controller,
        bounds=StiffnessBounds.of(controller),
        # m of eq. (16): both links' mass at the tip, their inertia about the first joint.
        damping_mass=(2 * LINK_MASS * (2 * LINK_LENGTH) ** 2, 2 * LINK_MASS),
        nullspace=(0.0, 0.0),
        initial_stiffness=(10.0, 200.0, 200.0),
        pre_impact=PreImpact(
            (PointOfInterest("tip", TIP_FRAME),),
            tuple((phase.name, tuple(BODY_REGIONS[r] for r in phase.regions)) for phase in phases),
        ),
    )
