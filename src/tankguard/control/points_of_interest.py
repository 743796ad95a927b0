"""Points of interest (POI) along the arm and the mass each would reflect into a collision.

A POI is a point fixed on one of the arm's bodies where it may meet a person: the elbow, the
forearm, the wrist, the flange, the fingertips, the held peg's tip. Its reflected (effective)
mass along a unit direction n is

    m_u = (n^T J_p M^-1 J_p^T n)^-1,

J_p the point's linear Jacobian, M the arm's joint-space inertia: the mass a point mass at the
POI would need to answer an impulse along n as the arm does (the Cartesian inertia's inverse
projected on n, Khatib 1995; the thesis's Sec. 2.1.4). The direction taken here is the POI's
own motion, n = v / |v|: what it meets head on is hit at its full speed.

The numbers come from pinocchio; control.planning.symbolic_dynamics gives the same in CasADi.
The payload is blended in by its weight w in [0, 1], M = (1 - w) M_bare + w M_loaded (inertia is
linear in its parameters, as the planner's model does).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np
import pinocchio as pin

from tankguard.control.errors import ControlError
from tankguard.protocol.robot import TCP_FRAME, Vector

__all__ = [
    "HELD_WEIGHT",
    "PoiAnchor",
    "PoiMotion",
    "PointOfInterest",
    "anchors",
    "panda_points_of_interest",
    "poi_motion",
    "reflected_mass",
]

# A held POI (on the payload) counts once the payload weighs at least this much of its mass.
HELD_WEIGHT: Final = 0.5
_STILL: Final = 1e-9  # [m/s] below this a POI has no direction of motion


@dataclass(frozen=True, slots=True)
class PointOfInterest:
    """name; frame: the model's frame it is fixed in; offset [m] in that frame; held: on the
    payload, so it exists only while the payload is held."""

    name: str
    frame: str
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    held: bool = False


def panda_points_of_interest(
    tip_in_tcp: tuple[float, float, float] | None = None,
) -> tuple[PointOfInterest, ...]:
    """The Panda's POIs: the elbow (joint 4), the forearm's middle (halfway to joint 5, the
    URDF's joint5 origin being (-0.0825, 0.384, 0) in link4), the wrist (joint 6), the flange,
    the fingertips (the TCP) and, when given, the held object's tip in the TCP frame."""
    pois = [
        PointOfInterest("elbow", "panda_link4"),
        PointOfInterest("forearm", "panda_link4", (-0.04125, 0.192, 0.0)),
        PointOfInterest("wrist", "panda_link6"),
        PointOfInterest("flange", "panda_link8"),
        PointOfInterest("fingertips", TCP_FRAME),
    ]
    if tip_in_tcp is not None:
        pois.append(PointOfInterest("peg_tip", TCP_FRAME, tip_in_tcp, held=True))
    return tuple(pois)


@dataclass(frozen=True, slots=True)
class PoiAnchor:
    """A POI resolved on a model: the joint whose body carries it (pinocchio's index) and the
    point in that joint's frame [m]."""

    name: str
    joint: int
    point: Vector
    held: bool


def anchors(model: pin.Model, pois: tuple[PointOfInterest, ...]) -> tuple[PoiAnchor, ...]:
    """The POIs on model; ControlError naming a frame it does not have."""
    resolved = []
    for poi in pois:
        if not model.existFrame(poi.frame):
            raise ControlError(f"POI {poi.name!r}: the model has no frame {poi.frame!r}")
        frame = model.frames[model.getFrameId(poi.frame)]
        point = frame.placement.act(np.array(poi.offset, dtype=np.float64))
        resolved.append(PoiAnchor(poi.name, int(frame.parentJoint), np.array(point), poi.held))
    names = [a.name for a in resolved]
    if len(set(names)) != len(names):
        raise ControlError(f"POI names must be unique, got {names}")
    return tuple(resolved)


def reflected_mass(jacobian: Vector, mass_matrix: Vector, direction: Vector) -> float:
    """m_u = (n^T J M^-1 J^T n)^-1 [kg]: jacobian (3, nq) the point's linear Jacobian, M (nq,
    nq), direction a unit 3-vector."""
    n = np.asarray(direction, dtype=np.float64)
    row = n @ jacobian
    inverse = float(row @ np.linalg.solve(mass_matrix, row))
    if not inverse > 0.0:
        raise ControlError(f"the point cannot move along {n.tolist()}: no reflected mass")
    return 1.0 / inverse


@dataclass(frozen=True)
class PoiMotion:
    """Each POI along a trajectory: speed [m/s] and reflected mass along its motion [kg],
    (T, P) each (mass NaN where a POI is still), present (T, P): False for a held POI while
    nothing is held."""

    names: tuple[str, ...]
    speed: Vector
    mass: Vector
    present: Vector


def _blended_mass(
    models: tuple[pin.Model, pin.Model], datas: tuple[pin.Data, pin.Data], q: Vector, w: float
) -> Vector:
    masses = []
    for model, data in zip(models, datas, strict=True):
        M = np.array(pin.crba(model, data, q))
        masses.append(np.triu(M) + np.triu(M, 1).T)  # some versions fill the upper half only
    blended: Vector = (1.0 - w) * masses[0] + w * masses[1]
    return blended


def poi_motion(
    bare: pin.Model,
    loaded: pin.Model | None,
    pois: tuple[PointOfInterest, ...],
    q: Vector,
    dq: Vector,
    payload: Vector,
) -> PoiMotion:
    """The POIs' speeds and reflected masses at each row of q, dq (T, nq), payload (T,) the
    payload's weight in [0, 1]; loaded: the arm with the payload (None: there is none)."""
    resolved = anchors(bare, pois)
    models = (bare, bare if loaded is None else loaded)
    datas = (models[0].createData(), models[1].createData())
    kinematics = bare.createData()
    rows = q.shape[0]
    speed = np.zeros((rows, len(resolved)))
    mass = np.full((rows, len(resolved)), np.nan)
    present = np.ones((rows, len(resolved)), dtype=bool)
    for k in range(rows):
        pin.computeJointJacobians(bare, kinematics, q[k])
        M = _blended_mass(models, datas, q[k], float(payload[k]))
        for i, anchor in enumerate(resolved):
            present[k, i] = not anchor.held or payload[k] >= HELD_WEIGHT
            J = _point_jacobian(bare, kinematics, anchor)
            v = J @ dq[k]
            speed[k, i] = float(np.linalg.norm(v))
            if speed[k, i] > _STILL:
                mass[k, i] = reflected_mass(J, M, v / speed[k, i])
    return PoiMotion(tuple(a.name for a in resolved), speed, mass, present)


def _point_jacobian(model: pin.Model, data: pin.Data, anchor: PoiAnchor) -> Vector:
    """The linear Jacobian of the anchor's point in base axes (computeJointJacobians done)."""
    # reshaped: pinocchio hands a one-joint model's 6 x 1 Jacobian back as a vector
    joint = np.array(pin.getJointJacobian(model, data, anchor.joint, pin.LOCAL_WORLD_ALIGNED))
    joint = joint.reshape(6, model.nv)
    lever = data.oMi[anchor.joint].rotation @ anchor.point
    # v_point = v_joint + w x r = v_joint - r x w
    return np.array(joint[:3] - pin.skew(lever) @ joint[3:])
