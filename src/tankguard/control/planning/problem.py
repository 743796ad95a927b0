"""What the task-based optimisation solves: the closed-loop model's data on the optimiser's grid.

A PlanningProblem is numeric and complete: the arm (pinocchio models without and with the
payload, the TCP frame), where it starts, the virtual frame's pose and twist, the null-space
posture and the payload's weight at every step, the phases' ends and targets, the contact (if
any), the weights and bounds. Builders turn a task into one (control.planning.peg_in_hole) or
make a small one (control.planning.double_pendulum); control.planning.optimiser solves it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from tankguard.control.errors import ControlError
from tankguard.control.points_of_interest import PointOfInterest
from tankguard.control.pre_impact import PhaseRegions
from tankguard.control.task_parameters import ControllerParameters
from tankguard.control.task_schema import GripperAction
from tankguard.control.timeline import PhaseTimeline
from tankguard.control.virtual_frame import VirtualFrameSample, VirtualFrameTrajectory
from tankguard.protocol.body_regions import RegionModel
from tankguard.protocol.robot import Vector

__all__ = [
    "FrameOnGrid",
    "PlanningProblem",
    "PlateContact",
    "PreImpact",
    "StiffnessBounds",
    "frame_on_grid",
]


@dataclass(frozen=True)
class PlateContact:
    """A spring-loaded plate the held object's tip presses on (the peg-in-hole's spring).

    plate_z [m]: the plate's top at rest; stiffness [N/m]; tip_in_tcp [m]: the object's tip in
    the TCP frame; centre_xy, half_width [m]: the square opening over the plate (outside it the
    tip meets nothing). The force is only there while the payload is held (weight > 0).
    """

    plate_z: float
    stiffness: float
    tip_in_tcp: tuple[float, float, float]
    centre_xy: tuple[float, float]
    half_width: float


@dataclass(frozen=True)
class PreImpact:
    """Pre-impact safety's data: the points of interest, and per phase its name and the body
    regions it may meet (control.pre_impact)."""

    pois: tuple[PointOfInterest, ...]
    phases: tuple[tuple[str, tuple[RegionModel, ...]], ...]

    @property
    def constrained(self) -> bool:
        """Whether any phase names a region."""
        return any(regions for _, regions in self.phases)


@dataclass(frozen=True)
class StiffnessBounds:
    """k- and k+ of eq. (18) per curve [k_o N m/rad, k_p N/m, k_v N/m]."""

    lower: tuple[float, float, float]
    upper: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not all(0.0 < lo < up for lo, up in zip(self.lower, self.upper, strict=True)):
            raise ControlError(f"expected 0 < k- < k+, got {self.lower} and {self.upper}")

    @classmethod
    def of(cls, parameters: ControllerParameters) -> StiffnessBounds:
        """Table I's k-/k+ for k_p and k_v, [controller.planning]'s for k_o."""
        planning = parameters.planning
        return cls(
            (planning.rotational_k_min, parameters.k_min, parameters.k_min),
            (planning.rotational_k_max, parameters.k_max, parameters.k_max),
        )


@dataclass(frozen=True, eq=False)
class PlanningProblem:
    """The closed-loop model's data; arrays have one row per step k = 0..n_steps (time k dt).

    frame_rotation (n+1, 3, 3), frame_position (n+1, 3), frame_twist (n+1, 6, [v; w] in base
    axes): the virtual frame. posture (n+1, nq): the null-space posture reference [rad].
    payload (n+1,): the payload's weight in [0, 1]. phase_end_steps: the step at which each
    phase ends; targets: each phase's 4x4 target. damping_mass: m of eq. (16), (rotational [kg m^2],
    translational [kg]). nullspace: (stiffness [N m/rad], damping [N m s/rad]) of the
    posture term. initial_stiffness: the solver's starting guess, constant [k_o, k_p, k_v].
    """

    name: str
    task_hash: str
    bare: pin.Model
    loaded: pin.Model | None
    tcp_frame: str
    q0: Vector
    dt: float
    frame_rotation: Vector
    frame_position: Vector
    frame_twist: Vector
    posture: Vector
    payload: Vector
    phase_end_steps: tuple[int, ...]
    targets: tuple[Vector, ...]
    parameters: ControllerParameters
    bounds: StiffnessBounds
    damping_mass: tuple[float, float]
    nullspace: tuple[float, float]
    initial_stiffness: tuple[float, float, float]
    contact: PlateContact | None = None
    gripper: tuple[tuple[float, GripperAction], ...] = ()
    pre_impact: PreImpact | None = None

    def __post_init__(self) -> None:
        rows = self.frame_position.shape[0]
        if rows < 3:
            raise ControlError(f"a planning problem needs at least 2 steps, got {rows - 1}")
        shapes = {
            "frame_rotation": (rows, 3, 3),
            "frame_twist": (rows, 6),
            "posture": (rows, self.bare.nq),
            "payload": (rows,),
            "q0": (self.bare.nq,),
        }
        for name, shape in shapes.items():
            array = getattr(self, name)
            if array.shape != shape or not np.all(np.isfinite(array)):
                raise ControlError(f"{name} must be finite of shape {shape}, got {array.shape}")
        if len(self.phase_end_steps) != len(self.targets) or not all(
            0 < k <= rows - 1 for k in self.phase_end_steps
        ):
            raise ControlError("every phase needs a target and an end step on the grid")
        if self.pre_impact is not None and len(self.pre_impact.phases) != len(self.targets):
            raise ControlError("pre_impact needs one entry per phase")

    @property
    def n_steps(self) -> int:
        """Steps of dt from the start to the end."""
        return int(self.frame_position.shape[0] - 1)

    @property
    def duration(self) -> float:
        """The horizon [s]."""
        return self.n_steps * self.dt

    def phase_regions(self) -> tuple[PhaseRegions, ...]:
        """Each phase's steps [start, end] and the regions it may meet (none without
        pre_impact)."""
        if self.pre_impact is None:
            return ()
        starts = (0, *self.phase_end_steps[:-1])
        return tuple(
            PhaseRegions(name, start, end, regions)
            for (name, regions), start, end in zip(
                self.pre_impact.phases, starts, self.phase_end_steps, strict=True
            )
        )

    def step_parameters(self) -> Vector:
        """Per step, the frame (R row-major, p, twist), posture and payload: (n+1, 19 + nq)."""
        rows = self.frame_position.shape[0]
        return np.hstack(
            (
                self.frame_rotation.reshape(rows, 9),
                self.frame_position,
                self.frame_twist,
                self.posture,
                self.payload[:, None],
            )
        )


class FrameOnGrid(NamedTuple):
    """The virtual frame at every step: its samples, and the problem's frame_* arrays."""

    samples: list[VirtualFrameSample]
    rotation: Vector
    position: Vector
    twist: Vector


def frame_on_grid(
    timeline: PhaseTimeline, targets: tuple[Vector, ...], T_world_start: Vector, dt: float
) -> FrameOnGrid:
    """The virtual frame (minimum-jerk from pose to pose, control.virtual_frame) at every step
    of dt over the timeline."""
    frame = VirtualFrameTrajectory(timeline, list(targets), T_world_start)
    n_steps = round(timeline.duration_ns * 1e-9 / dt)
    samples = [frame.at(round(k * dt * 1e9)) for k in range(n_steps + 1)]
    return FrameOnGrid(
        samples,
        np.array([s.T_world_v[:3, :3] for s in samples]),
        np.array([s.T_world_v[:3, 3] for s in samples]),
        np.array([s.twist for s in samples]),
    )
