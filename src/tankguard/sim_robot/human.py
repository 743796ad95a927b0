"""A human body part in the scene: ISO/TS 15066's mass-spring-mass contact (thesis Fig. 2.3).

The body part is three bodies along one axis, ``direction`` (unit, from the human towards the
robot, base frame):

- an anchor, a mocap body: parked far below the floor until ``appear_s``, then at ``position``;
- unconstrained only: the free mass, on a slide joint along the axis, of the region's effective
  mass m_H less the pad's (the whole part weighs m_H);
- the contact pad, a sphere on a slide joint along the axis with the region's stiffness K: the
  spring between the robot and the mass (constrained: the anchor, a wall behind the part).

Why an explicit spring and not MuJoCo's contact softness (solref/solimp): a soft contact's force
per penetration scales with the contact's effective mass, which changes with the arm's pose, so
it cannot be set to K in N/m. The pad's joint spring is exactly K; its contact with the robot is
made nearly rigid (solref 2 ms, solimp 0.99-0.999), so the series stiffness stays within a few
per cent of K (measured in tests/sim_robot/test_human.py). The pad's spring gets 30 % of its
critical damping: ISO/TS 15066 gives none, and an undamped 0.2 kg pad would ring at ~100 Hz.

Motion: a constrained part stands still (a clamped body). An unconstrained one moves along the
axis at ``speed``, prescribed, reaching ``position`` at ``arrive_s`` and standing there after;
at the first contact it is released as a free mass with its velocity, so what the robot meets is
the mass-spring-mass of Fig. 2.3 (one dof along the axis: the simplification of the model).
Both parts gravity-compensate: a body part is held up by its owner.

The truth (evaluation only, SimHumanTruth): contact onset, the force on the part, the spring's
compression, and the energy transferred: the work the contact force does on the part's spring
and damper (its deformation, ISO/TS 15066's F^2 / (2K) at rest), integrated tick by tick.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.protocol.body_regions import BODY_PART_RGBA, BodyRegion, RegionModel, region_model
from tankguard.protocol.messages import SimHumanTruth
from tankguard.protocol.robot import CONTROL_PERIOD_NS, Vector
from tankguard.protocol.validation import boolean, floats, number, reraised
from tankguard.sim_robot.contact_bits import HUMAN_CONAFFINITY, HUMAN_CONTYPE
from tankguard.sim_robot.errors import SimConfigError
from tankguard.sim_robot.mujoco_bindings import MjData, MjModel, MjSpec, mujoco

__all__ = [
    "HUMAN_PAD_MASS",
    "HUMAN_PAD_RADIUS",
    "HumanContact",
    "HumanDriver",
    "HumanIds",
    "add_human",
    "resolve_human",
]

HUMAN_PAD_MASS: Final = 0.2  # [kg] heavy enough for a near-rigid contact with the robot
HUMAN_PAD_RADIUS: Final = 0.05  # [m]
_PAD_DAMPING_RATIO: Final = 0.3
_PAD_SOLREF: Final = (0.002, 1.0)  # [s], [-]: the stiffest MuJoCo keeps stable at 1 ms
_PAD_SOLIMP: Final = (0.99, 0.999, 0.0005, 0.5, 2.0)
_PARKED: Final = (0.0, 0.0, -10.0)  # [m] out of every reach until the part appears
_ANCHOR: Final = "human_anchor"
_MASS: Final = "human_mass"
_PAD: Final = "human_pad"


@dataclass(frozen=True, slots=True)
class HumanContact:
    """One body part's entry into the scene.

    Attributes:
        region: the ISO/TS 15066 region (its mass, stiffness and limits).
        position: the pad's centre once arrived, base frame [m].
        direction: the axis of motion and compression, from the human towards the robot.
        arrive_s: sim time the part is at position [s].
        appear_s: sim time it enters the scene [s], <= arrive_s (before: parked, untouchable).
        speed: along direction while entering [m/s]; 0 stands still.
        constrained: backed by a wall (stands still, speed 0) or a free mass.
    """

    region: BodyRegion
    position: tuple[float, float, float]
    direction: tuple[float, float, float]
    arrive_s: float
    appear_s: float
    speed: float = 0.0
    constrained: bool = False

    @reraised(SimConfigError.from_validation)
    def __post_init__(self) -> None:
        try:
            region = region_model(str(self.region)).region
        except ValueError as exc:
            raise SimConfigError(f"HumanContact.region: {exc}") from None
        object.__setattr__(self, "region", region)
        for name in ("position", "direction"):
            object.__setattr__(self, name, floats(f"HumanContact.{name}", getattr(self, name), 3))
        norm = math.sqrt(sum(v * v for v in self.direction))
        if norm < 1e-9:
            raise SimConfigError("HumanContact.direction must not be zero")
        # A unit vector (to rounding) is kept as it is, so that a contact written out (a
        # robot-server's TOML) reads back equal: normalising again can move it by an ulp.
        if abs(norm - 1.0) > 1e-12:
            object.__setattr__(self, "direction", tuple(v / norm for v in self.direction))
        for name in ("arrive_s", "appear_s", "speed"):
            value = number(f"HumanContact.{name}", getattr(self, name), minimum=0.0)
            object.__setattr__(self, name, value)
        boolean("HumanContact.constrained", self.constrained)
        if self.appear_s > self.arrive_s:
            raise SimConfigError(
                f"HumanContact.appear_s ({self.appear_s}) must not be after arrive_s "
                f"({self.arrive_s})"
            )
        if self.constrained and self.speed != 0.0:
            raise SimConfigError(
                "HumanContact.speed: a constrained body part stands still (speed 0), got "
                f"{self.speed}"
            )

    @property
    def model(self) -> RegionModel:
        """The region's ISO/TS 15066 figures."""
        return region_model(str(self.region))


@dataclass(frozen=True, slots=True)
class HumanIds:
    """The body part's addresses in one compiled model."""

    mocap: int
    pad_body: int
    pad_geom: int
    pad_qpos: int
    pad_dof: int
    mass_qpos: int | None
    mass_dof: int | None


def add_human(spec: MjSpec, human: HumanContact) -> None:
    """Add the anchor, the free mass (unconstrained) and the pad to an MjSpec."""
    region = human.model
    anchor = spec.worldbody.add_body()
    anchor.name = _ANCHOR
    anchor.mocap = True
    anchor.pos = list(_PARKED)
    parent = anchor
    if not human.constrained:
        mass = anchor.add_body()
        mass.name = _MASS
        mass.gravcomp = 1.0
        mass.explicitinertial = True
        mass.mass = region.mass - HUMAN_PAD_MASS
        mass.inertia = [1e-3, 1e-3, 1e-3]  # irrelevant: the body only slides
        slide = mass.add_joint()
        slide.name = _MASS
        slide.type = mujoco.mjtJoint.mjJNT_SLIDE
        slide.axis = list(human.direction)
        parent = mass
    pad = parent.add_body()
    pad.name = _PAD
    pad.gravcomp = 1.0
    spring = pad.add_joint()
    spring.name = _PAD
    spring.type = mujoco.mjtJoint.mjJNT_SLIDE
    spring.axis = list(human.direction)
    spring.stiffness = [region.stiffness, 0.0, 0.0]
    critical = 2.0 * math.sqrt(region.stiffness * HUMAN_PAD_MASS)
    spring.damping = [_PAD_DAMPING_RATIO * critical, 0.0, 0.0]
    geom = pad.add_geom()
    geom.name = _PAD
    geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
    geom.size = [HUMAN_PAD_RADIUS, 0.0, 0.0]
    geom.mass = HUMAN_PAD_MASS
    geom.priority = 2  # its solref/solimp win over the robot's and the peg's
    geom.solref = list(_PAD_SOLREF)
    geom.solimp = list(_PAD_SOLIMP)
    geom.contype = HUMAN_CONTYPE
    geom.conaffinity = HUMAN_CONAFFINITY
    geom.rgba = list(BODY_PART_RGBA)


def resolve_human(model: MjModel, human: HumanContact) -> HumanIds:
    """The part's addresses in a model compiled from a spec that add_human filled."""
    pad_joint = int(model.joint(_PAD).id)
    mass_joint = None if human.constrained else int(model.joint(_MASS).id)
    return HumanIds(
        mocap=int(model.body_mocapid[model.body(_ANCHOR).id]),
        pad_body=int(model.body(_PAD).id),
        pad_geom=int(model.geom(_PAD).id),
        pad_qpos=int(model.jnt_qposadr[pad_joint]),
        pad_dof=int(model.jnt_dofadr[pad_joint]),
        mass_qpos=None if mass_joint is None else int(model.jnt_qposadr[mass_joint]),
        mass_dof=None if mass_joint is None else int(model.jnt_dofadr[mass_joint]),
    )


class HumanDriver:
    """Moves the part before each physics step and measures its truth after it."""

    def __init__(self, model: MjModel, data: MjData, human: HumanContact, ids: HumanIds) -> None:
        self._model = model
        self._data = data
        self._human = human
        self._ids = ids
        self._axis: Vector = np.array(human.direction)
        self._appear_ns = round(human.appear_s * 1e9)
        self._present = False  # placed in the scene by the last before_step
        self._arrive_ns = round(human.arrive_s * 1e9)
        self._released = human.constrained  # a clamped part is never driven
        self._onset = -1
        self._energy = 0.0
        self._force = np.zeros(3)
        self._wrench = np.zeros(6)
        self._in_contact = False

    @property
    def onset_time(self) -> int:
        """[ns] the first contact's tick, -1 before it."""
        return self._onset

    def before_step(self, seq: int) -> None:
        """Place the part for the tick that starts at seq."""
        now = seq * CONTROL_PERIOD_NS
        data = self._data
        ids = self._ids
        self._present = now >= self._appear_ns
        data.mocap_pos[ids.mocap] = self._human.position if self._present else _PARKED
        if self._released or ids.mass_qpos is None or ids.mass_dof is None:
            return
        # Entering: prescribed along the axis, arriving at position at arrive_s, then standing.
        moving = now < self._arrive_ns
        speed = self._human.speed if moving else 0.0
        data.qpos[ids.mass_qpos] = speed * (now - self._arrive_ns) * 1e-9 if moving else 0.0
        data.qvel[ids.mass_dof] = speed
        data.qpos[ids.pad_qpos] = 0.0
        data.qvel[ids.pad_dof] = 0.0

    def after_step(self, seq: int) -> SimHumanTruth:
        """The truth of the tick the step produced (seq: the new state's)."""
        model, data, ids = self._model, self._data, self._ids
        force = self._force
        force[:] = 0.0
        touching = False
        for i in range(int(data.ncon)):
            contact = data.contact[i]
            if ids.pad_geom not in (contact.geom1, contact.geom2) or contact.efc_address < 0:
                continue
            touching = True
            mujoco.mj_contactForce(model, data, i, self._wrench)
            world = contact.frame.reshape(3, 3).T @ self._wrench[:3]
            # The force geom1 exerts on geom2: the pad as geom1 feels its opposite.
            force += world if contact.geom2 == ids.pad_geom else -world
        time = seq * CONTROL_PERIOD_NS
        if touching and self._onset < 0:
            self._onset = time
            self._released = True
        # Work on the part's spring and damper, its deformation: ISO/TS 15066's transfer
        # energy F^2 / (2K) once still; the free mass's own motion is not counted.
        deformation_speed = float(data.qvel[ids.pad_dof])
        self._energy += float(force @ self._axis) * deformation_speed * CONTROL_PERIOD_NS * 1e-9
        return SimHumanTruth(
            seq=seq,
            time=time,
            present=self._present,
            position=data.xpos[ids.pad_body].copy(),
            radius=HUMAN_PAD_RADIUS,
            in_contact=touching,
            onset_time=self._onset,
            contact_force=force.copy(),
            compression=-float(data.qpos[ids.pad_qpos]),
            energy_transferred=self._energy,
        )
