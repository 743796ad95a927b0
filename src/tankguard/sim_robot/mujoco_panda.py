"""The Panda with its hand as a MuJoCo model, built from example-robot-data's URDF with MjSpec.

The same builder makes two models: the *plant* (the true robot, with the true hand and payload
masses and the scene it can touch) and the robot's *internal model* (what the robot believes,
no scene). Both come from the one URDF the controller's pinocchio model is built from, so that,
without mismatch, the three agree on M(q) and g(q) to rounding.

Actuation is chosen so that the torque the FCI semantics computes is exactly the torque applied:
seven motors with gear 1 and no control range (saturation happens in the FCI processing, where
it is visible in tau_j_d), and no joint damping, friction loss or armature on the arm (physical
friction is the Gaz et al. model, applied explicitly as a generalised force).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from tankguard.protocol.description import panda_description_dir, panda_urdf_path
from tankguard.protocol.environment import PegInHole
from tankguard.protocol.robot import (
    ARM_JOINT_NAMES,
    FINGER_JOINT_NAMES,
    GRIPPER_MAX_FORCE,
    HAND_MAX_WIDTH,
    NUM_JOINTS,
    TCP_FRAME,
    Vector,
)
from tankguard.protocol.validation import floats, number, reraised
from tankguard.sim_robot.contact_bits import (
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    STATIC_CONAFFINITY,
    STATIC_CONTYPE,
)
from tankguard.sim_robot.errors import FingerWidthError, SimConfigError
from tankguard.sim_robot.human import HumanContact, HumanIds, add_human, resolve_human
from tankguard.sim_robot.inertial_errors import BodyError, apply_inertial_errors
from tankguard.sim_robot.mujoco_bindings import MjData, MjModel, MjSpec, mujoco
from tankguard.sim_robot.world import WorldIds, add_peg_in_hole, resolve_world

__all__ = [
    "ARM_ACTUATOR_NAMES",
    "CONTROL_TIMESTEP",
    "FINGER_ACTUATOR_NAME",
    "FINGER_FORCE_ACTUATOR_NAME",
    "FINGER_FORCE_LIMIT",
    "FINGER_KP",
    "FINGER_KV",
    "HAND_BODY_NAMES",
    "PAYLOAD_BODY_NAME",
    "ROBOT_BODY_NAMES",
    "TCP_OFFSET",
    "URDF_HAND_MASS",
    "PandaIds",
    "PandaModel",
    "Table",
    "build_panda",
    "command_finger_width",
    "finger_width",
    "panda_spec",
]

CONTROL_TIMESTEP: Final = 1e-3  # [s] one FCI tick = one mj_step
TCP_OFFSET: Final = 0.1034  # [m] panda_hand_tcp beyond panda_hand, along the hand's z
URDF_HAND_MASS: Final = 0.73  # [kg] panda_hand in franka_description (fingers apart)
FINGER_FORCE_LIMIT: Final = GRIPPER_MAX_FORCE  # [N] the actuators' range
FINGER_KP: Final = 1000.0  # [N/m] hand position servo on the finger width
FINGER_KV: Final = 5.0  # [N s/m] kept small: explicit in the Euler integrator
# End stops (arm and fingers) and finger coupling: hard, the stiffest MuJoCo keeps stable at
# 1 ms ([s], [-]).
_HARD_SOLREF: Final = (0.002, 1.0)
_HARD_SOLIMP: Final = (0.99, 0.999, 0.001, 0.5, 2.0)

ARM_ACTUATOR_NAMES: Final = tuple(f"{name}_motor" for name in ARM_JOINT_NAMES)
FINGER_ACTUATOR_NAME: Final = "panda_hand_width"
FINGER_FORCE_ACTUATOR_NAME: Final = "panda_hand_force"
_FINGER_TENDON_NAME: Final = "panda_hand_width"
PAYLOAD_BODY_NAME: Final = "panda_payload"
HAND_BODY_NAMES: Final = ("panda_hand", "panda_leftfinger", "panda_rightfinger", PAYLOAD_BODY_NAME)
ROBOT_BODY_NAMES: Final = (
    *(f"panda_link{i}" for i in range(9)),
    "panda_hand",
    TCP_FRAME,
    "panda_leftfinger",
    "panda_rightfinger",
    PAYLOAD_BODY_NAME,
)

_ROBOT_TAG: Final = "<robot "


@dataclass(frozen=True, slots=True)
class Table:
    """A box table in the base frame; its top surface is at z = height.

    Attributes:
        center: (x, y) of the table's centre [m].
        size: (x, y) extent of the top [m].
        height: z of the top surface [m].
        thickness: [m].
    """

    center: tuple[float, float] = (0.6, 0.0)
    size: tuple[float, float] = (0.5, 0.8)
    height: float = 0.25
    thickness: float = 0.05

    @reraised(SimConfigError.from_validation)
    def __post_init__(self) -> None:
        for name in ("center", "size"):
            object.__setattr__(self, name, floats(f"Table.{name}", getattr(self, name), 2))
        if min(self.size) <= 0.0:
            raise SimConfigError(f"Table.size must be > 0, got {list(self.size)}")
        for name in ("height", "thickness"):
            object.__setattr__(self, name, number(f"Table.{name}", getattr(self, name)))
        if self.thickness <= 0.0:
            raise SimConfigError(f"Table.thickness must be > 0, got {self.thickness}")


@dataclass(frozen=True, slots=True)
class PandaIds:
    """Addresses in one compiled Panda model, resolved once from names.

    The arm's 7 joints are contiguous in qpos and qvel (checked when built), so the 1 kHz loop
    uses slices [arm_qpos : arm_qpos + 7], which numpy turns into views, not copies.
    """

    arm_qpos: int
    arm_dof: int
    arm_actuator: int
    finger_qpos: tuple[int, int]
    finger_dof: tuple[int, int]
    finger_actuator: int
    finger_force_actuator: int
    tcp_site: int
    flange_body: int
    hand_body: int
    bodies: dict[str, int]
    robot_body_mask: Vector  # bool per body: part of the robot
    hand_body_mask: Vector  # bool per body: hand, fingers or payload


@dataclass(frozen=True, slots=True)
class PandaModel:
    """A compiled MuJoCo Panda and its resolved ids (world: the peg-in-hole's, human: the body
    part's, if built)."""

    model: MjModel
    ids: PandaIds
    world: WorldIds | None = None
    human: HumanIds | None = None

    def new_data(self) -> MjData:
        """A fresh mujoco.MjData of this model."""
        return mujoco.MjData(self.model)


def _urdf_with_compiler() -> str:
    """The URDF text with the <mujoco><compiler/></mujoco> element MuJoCo needs to load it."""
    text = panda_urdf_path().read_text(encoding="utf-8")
    meshdir = panda_description_dir() / "meshes" / "collision"
    # package:// mesh paths are not resolved by MuJoCo: strippath keeps the file name, meshdir
    # points at the collision meshes; .dae visuals are unsupported, hence discardvisual. Static
    # links are kept as bodies (fusestatic false) so that panda_hand_tcp and the flange exist.
    element = (
        f'<mujoco><compiler meshdir="{meshdir}" strippath="true" discardvisual="true" '
        'fusestatic="false"/></mujoco>'
    )
    start = text.index(_ROBOT_TAG)
    end = text.index(">", start) + 1
    return text[:end] + element + text[end:]


def panda_spec(
    *,
    hand_mass: float = URDF_HAND_MASS,
    payload_mass: float = 0.0,
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0),
    table: Table | None = None,
    floor: bool = True,
    world: PegInHole | None = None,
    human: HumanContact | None = None,
    inertial_errors: dict[str, BodyError] | None = None,
) -> MjSpec:
    """An uncompiled mujoco.MjSpec of the Panda, its hand and (optionally) floor, table, world.

    Args:
        hand_mass: mass of panda_hand without the fingers [kg]; its inertia scales with it.
        payload_mass: a point mass rigidly attached to the flange [kg] (0 for none).
        payload_com: its position in the flange frame, libfranka's F_x_Cload [m].
        table: a table box, or None.
        floor: add a floor plane at z = 0.
        world: the peg-in-hole world (world.add_peg_in_hole), or None. Its table is `table`:
            put it at world.table_height (SimConfig does).
        human: a human body part (human.add_human), or None.
        inertial_errors: the true links' errors against the URDF (inertial_errors), or None.
    """
    spec = mujoco.MjSpec.from_string(_urdf_with_compiler())
    spec.modelname = "panda"
    spec.option.timestep = CONTROL_TIMESTEP
    _add_arm_motors(spec)
    _set_hand_mass(spec, hand_mass)
    if inertial_errors is not None:
        apply_inertial_errors(spec, inertial_errors)
    _add_payload(spec, payload_mass, payload_com)
    spec.body(TCP_FRAME).add_site(name=TCP_FRAME, pos=[0.0, 0.0, 0.0])
    _add_finger_drives(spec)
    for body in spec.bodies:
        for geom in body.geoms:
            geom.contype = ROBOT_CONTYPE
            geom.conaffinity = ROBOT_CONAFFINITY
    if floor:
        _add_floor(spec)
    if table is not None:
        _add_table(spec, table)
    if world is not None:
        add_peg_in_hole(spec, world)
    if human is not None:
        add_human(spec, human)
    return spec


def _add_arm_motors(spec: MjSpec) -> None:
    """One motor of gear 1, unlimited, per arm joint; the joints without damping or friction,
    their end stops hard at the URDF's range."""
    for name in ARM_JOINT_NAMES:
        joint = spec.joint(name)
        # Physical friction is the Gaz model, applied explicitly; the URDF's 0.003 would be an
        # unmodelled extra that the robot's model knows nothing about.
        joint.damping = [0.0, 0.0, 0.0]
        joint.frictionloss = 0.0
        joint.armature = 0.0
        # The URDF's range (Q_MIN, Q_MAX) is kept; MuJoCo's default soft limit let a push carry a
        # joint ~0.1 rad past it and settle there: the arm's end stops are hard, like the hand's.
        joint.solref_limit = list(_HARD_SOLREF)
        joint.solimp_limit = list(_HARD_SOLIMP)
        motor = spec.add_actuator()
        motor.name = f"{name}_motor"
        motor.target = name
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.set_to_motor()
        motor.gear = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]
        motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        # No clipping here: FCI processing saturates to tau_max before gravity is added, and the
        # applied torque must be exactly what that processing computed.
        motor.forcelimited = mujoco.mjtLimited.mjLIMITED_FALSE


def _set_hand_mass(spec: MjSpec, hand_mass: float) -> None:
    """panda_hand's mass, its inertia scaled with it."""
    scale = hand_mass / URDF_HAND_MASS
    apply_inertial_errors(spec, {"panda_hand": BodyError(scale, (0.0, 0.0, 0.0), scale)})


def _add_payload(spec: MjSpec, mass: float, com: tuple[float, float, float]) -> None:
    """A point mass rigidly attached to the flange, at com in the flange frame."""
    payload = spec.body("panda_link8").add_body()
    payload.name = PAYLOAD_BODY_NAME
    payload.pos = list(com)
    payload.explicitinertial = True
    payload.mass = mass
    payload.inertia = [0.0, 0.0, 0.0]


def _add_finger_drives(spec: MjSpec) -> None:
    """Hard finger stops and couplings, the width tendon, its position servo and force motor."""
    for name in FINGER_JOINT_NAMES:
        # The hand's end stops are hard: MuJoCo's default soft limit would let a 70 N grasp of
        # nothing squeeze the fingers ~1 cm past closed.
        joint = spec.joint(name)
        joint.solref_limit = list(_HARD_SOLREF)
        joint.solimp_limit = list(_HARD_SOLIMP)

    # Finger width = joint1 + joint2; the URDF's mimic already became an equality joint1 = joint2.
    # The real fingers are geared to one motor: a sideways load on a grasped object must not
    # slide the fingers apart from the hand's axis, as MuJoCo's default soft equality lets it.
    for equality in spec.equalities:
        equality.solref = list(_HARD_SOLREF)
        equality.solimp = list(_HARD_SOLIMP)
    tendon = spec.add_tendon()
    tendon.name = _FINGER_TENDON_NAME
    for name in FINGER_JOINT_NAMES:
        tendon.wrap_joint(name, 1.0)
    servo = spec.add_actuator()
    servo.name = FINGER_ACTUATOR_NAME
    servo.target = _FINGER_TENDON_NAME
    servo.trntype = mujoco.mjtTrn.mjTRN_TENDON
    servo.set_to_position(kp=FINGER_KP, kv=FINGER_KV)
    servo.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    servo.ctrlrange = [0.0, HAND_MAX_WIDTH]
    servo.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    servo.forcerange = [-FINGER_FORCE_LIMIT, FINGER_FORCE_LIMIT]
    # The grasp's force control: a motor on the same width, its ctrl the squeezing force
    # (negative closes) [N]; the gripper zeroes it whenever the servo is in charge.
    motor = spec.add_actuator()
    motor.name = FINGER_FORCE_ACTUATOR_NAME
    motor.target = _FINGER_TENDON_NAME
    motor.trntype = mujoco.mjtTrn.mjTRN_TENDON
    motor.set_to_motor()
    motor.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    motor.ctrlrange = [-FINGER_FORCE_LIMIT, FINGER_FORCE_LIMIT]


def _add_floor(spec: MjSpec) -> None:
    spec.worldbody.add_geom(
        name="floor",
        type=mujoco.mjtGeom.mjGEOM_PLANE,
        size=[2.0, 2.0, 0.05],
        contype=STATIC_CONTYPE,
        conaffinity=STATIC_CONAFFINITY,
        rgba=[0.8, 0.8, 0.8, 1.0],
    )


def _add_table(spec: MjSpec, table: Table) -> None:
    half = table.thickness / 2
    spec.worldbody.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[table.size[0] / 2, table.size[1] / 2, half],
        pos=[table.center[0], table.center[1], table.height - half],
        contype=STATIC_CONTYPE,
        conaffinity=STATIC_CONAFFINITY,
        rgba=[0.6, 0.45, 0.3, 1.0],
    )


def _resolve(model: MjModel) -> PandaIds:
    joint_ids = [int(model.joint(name).id) for name in ARM_JOINT_NAMES]
    qpos = [int(model.jnt_qposadr[j]) for j in joint_ids]
    dofs = [int(model.jnt_dofadr[j]) for j in joint_ids]
    actuators = [int(model.actuator(name).id) for name in ARM_ACTUATOR_NAMES]
    for addresses in (qpos, dofs, actuators):
        if addresses != list(range(addresses[0], addresses[0] + NUM_JOINTS)):
            raise AssertionError(f"arm addresses are not contiguous: {addresses}")
    fingers = [int(model.joint(name).id) for name in FINGER_JOINT_NAMES]
    bodies = {name: int(model.body(name).id) for name in ROBOT_BODY_NAMES}
    robot_mask = np.zeros(model.nbody, dtype=bool)
    robot_mask[list(bodies.values())] = True
    hand_mask = np.zeros(model.nbody, dtype=bool)
    hand_mask[[bodies[name] for name in HAND_BODY_NAMES]] = True
    robot_mask.setflags(write=False)
    hand_mask.setflags(write=False)
    return PandaIds(
        arm_qpos=qpos[0],
        arm_dof=dofs[0],
        arm_actuator=actuators[0],
        finger_qpos=(int(model.jnt_qposadr[fingers[0]]), int(model.jnt_qposadr[fingers[1]])),
        finger_dof=(int(model.jnt_dofadr[fingers[0]]), int(model.jnt_dofadr[fingers[1]])),
        finger_actuator=int(model.actuator(FINGER_ACTUATOR_NAME).id),
        finger_force_actuator=int(model.actuator(FINGER_FORCE_ACTUATOR_NAME).id),
        tcp_site=int(model.site(TCP_FRAME).id),
        flange_body=bodies["panda_link8"],
        hand_body=bodies["panda_hand"],
        bodies=bodies,
        robot_body_mask=robot_mask,
        hand_body_mask=hand_mask,
    )


def build_panda(
    *,
    hand_mass: float = URDF_HAND_MASS,
    payload_mass: float = 0.0,
    payload_com: tuple[float, float, float] = (0.0, 0.0, 0.0),
    table: Table | None = None,
    floor: bool = True,
    world: PegInHole | None = None,
    human: HumanContact | None = None,
    inertial_errors: dict[str, BodyError] | None = None,
) -> PandaModel:
    """Compile panda_spec(...) once and resolve its names to ids (arguments as panda_spec)."""
    spec = panda_spec(
        hand_mass=hand_mass,
        payload_mass=payload_mass,
        payload_com=payload_com,
        table=table,
        floor=floor,
        world=world,
        human=human,
        inertial_errors=inertial_errors,
    )
    model = spec.compile()
    world_ids = resolve_world(model, world) if world is not None else None
    human_ids = resolve_human(model, human) if human is not None else None
    return PandaModel(model=model, ids=_resolve(model), world=world_ids, human=human_ids)


def command_finger_width(panda: PandaModel, data: MjData, width: float) -> None:
    """Set the hand servo's target finger width in [0, 0.08] [m]; FingerWidthError otherwise."""
    value = float(width)
    if not 0.0 <= value <= HAND_MAX_WIDTH:  # also refuses NaN
        raise FingerWidthError(f"finger width must be in [0, {HAND_MAX_WIDTH}] m, got {width}")
    data.ctrl[panda.ids.finger_actuator] = value


def finger_width(panda: PandaModel, data: MjData) -> float:
    """The fingers' width, joint1 + joint2 [m]."""
    first, second = panda.ids.finger_qpos
    return float(data.qpos[first] + data.qpos[second])
