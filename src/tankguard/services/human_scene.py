"""The sim's human body part as Foxglove scene entities: its contact pad (a sphere, red while
touched) and the force on it (an arrow, 1 cm per newton, with the force in newtons beside it).

From the SimHumanTruth the view shows (live_view); a part not yet in the scene (not present:
the sim parks it out of reach) is deleted from it.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np
from foxglove.messages import (
    ArrowPrimitive,
    Color,
    Pose,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    SceneEntityDeletionType,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Timestamp,
    Vector3,
)

from tankguard.protocol.body_regions import BODY_PART_RGBA, BODY_PART_TOUCHED_RGBA
from tankguard.protocol.messages import SimHumanTruth
from tankguard.protocol.robot import Vector

__all__ = ["ARROW_M_PER_N", "ENTITY_ID", "arrow_rotation", "human_scene"]

ENTITY_ID: Final = "human"
ARROW_M_PER_N: Final = 0.01  # [m/N] the force arrow's length per newton
_SHOWN_FROM_N: Final = 0.05  # [N] a smaller force draws no arrow
_SKIN: Final = Color(r=BODY_PART_RGBA[0], g=BODY_PART_RGBA[1], b=BODY_PART_RGBA[2], a=0.8)
_TOUCHED: Final = Color(
    r=BODY_PART_TOUCHED_RGBA[0], g=BODY_PART_TOUCHED_RGBA[1], b=BODY_PART_TOUCHED_RGBA[2], a=0.9
)
_FORCE: Final = Color(r=1.0, g=0.9, b=0.0, a=1.0)


def _stamp(time_ns: int) -> Timestamp:
    return Timestamp(sec=time_ns // 1_000_000_000, nsec=time_ns % 1_000_000_000)


def arrow_rotation(direction: Vector) -> tuple[float, float, float, float]:
    """The quaternion (x, y, z, w) taking the x axis (an arrow's) onto the unit vector
    direction."""
    x = np.array([1.0, 0.0, 0.0])
    axis = np.cross(x, direction)
    sine, cosine = float(np.linalg.norm(axis)), float(x @ direction)
    if sine < 1e-9:  # along x, or against it: half a turn about z
        return (0.0, 0.0, 0.0, 1.0) if cosine > 0 else (0.0, 0.0, 1.0, 0.0)
    half = 0.5 * math.atan2(sine, cosine)
    ax, ay, az = axis / sine * math.sin(half)
    return float(ax), float(ay), float(az), math.cos(half)


def human_scene(truth: SimHumanTruth, frame_id: str) -> SceneUpdate:
    """The body part's entity at this truth, in frame_id (the robot's base)."""
    stamp = _stamp(truth.time)
    position = np.asarray(truth.position, dtype=np.float64)
    if not truth.present:
        deletion = SceneEntityDeletion(
            timestamp=stamp, type=SceneEntityDeletionType.MatchingId, id=ENTITY_ID
        )
        return SceneUpdate(deletions=[deletion])
    centre = Vector3(x=float(position[0]), y=float(position[1]), z=float(position[2]))
    diameter = 2.0 * truth.radius
    sphere = SpherePrimitive(
        pose=Pose(position=centre, orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        size=Vector3(x=diameter, y=diameter, z=diameter),
        color=_TOUCHED if truth.in_contact else _SKIN,
    )
    force = np.asarray(truth.contact_force, dtype=np.float64)
    magnitude = float(np.linalg.norm(force))
    arrows, texts = [], []
    if magnitude >= _SHOWN_FROM_N:
        length = magnitude * ARROW_M_PER_N
        qx, qy, qz, qw = arrow_rotation(force / magnitude)
        arrows.append(
            ArrowPrimitive(
                pose=Pose(position=centre, orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
                shaft_length=0.8 * length,
                shaft_diameter=0.006,
                head_length=0.2 * length,
                head_diameter=0.015,
                color=_FORCE,
            )
        )
        texts.append(
            TextPrimitive(
                pose=Pose(
                    position=Vector3(
                        x=float(position[0]),
                        y=float(position[1]),
                        z=float(position[2]) + truth.radius + 0.03,
                    ),
                    orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
                ),
                billboard=True,
                font_size=14.0,
                scale_invariant=True,
                color=_FORCE,
                text=f"{magnitude:.1f} N",
            )
        )
    entity = SceneEntity(
        timestamp=stamp,
        frame_id=frame_id,
        id=ENTITY_ID,
        spheres=[sphere],
        arrows=arrows,
        texts=texts,
    )
    return SceneUpdate(entities=[entity])
