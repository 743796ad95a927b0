"""The robot description that the wire serves (GetRobotModel), and the hand it reports.

libfranka 0.21 builds its Model from the URDF the robot sends. It reads the joint velocity limits
from that URDF too. It wants:
- joints named like joint1..joint7, each with <limit> and <position_based_velocity_limits>;
- the flange as a frame named exactly link8;
- the arm alone, because it adds the end effector the state reports (m_ee, F_x_Cee, I_ee) to
  link8 itself.

So we serve example-robot-data's Panda, the file the sim is built from, in that form. The
position-based limit of joint i is min(dq_max, sqrt(2 ddq_max (q_max - q)) - offset). With the
Panda's joint acceleration limits as the deceleration and no offset, it is the speed from which
the joint can still brake before its limit.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Final, NamedTuple

import numpy as np

from tankguard.protocol.description import panda_urdf_path
from tankguard.protocol.robot import Vector

__all__ = ["EndEffector", "arm_urdf", "hand_end_effector"]

_PREFIX: Final = "panda_"
_FLANGE: Final = "panda_link8"
_HAND: Final = "panda_hand"
# The Panda's joint acceleration limits [rad/s^2] (Franka's datasheet; REFERENCE.md).
_DDQ_MAX: Final = (15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0)


class EndEffector(NamedTuple):
    """The hand as the robot reports it: its centre of mass [m] and its inertia about that
    centre [kg m^2], both in the flange frame."""

    com: Vector
    inertia: Vector


def _description() -> ET.Element:
    return ET.parse(panda_urdf_path()).getroot()


def _link_of(joint: ET.Element, end: str) -> str:
    """The joint's parent or child link (end: "parent" or "child"); "" if it names none."""
    element = joint.find(end)
    return "" if element is None else element.get("link", "")


def _arm_links(robot: ET.Element) -> set[str]:
    """link0 .. link8: the links from the base to the flange."""
    parent_of = {
        _link_of(joint, "child"): _link_of(joint, "parent") for joint in robot.iter("joint")
    }
    links, link = {_FLANGE}, _FLANGE
    while link in parent_of:
        link = parent_of[link]
        links.add(link)
    return links


def arm_urdf() -> str:
    """The URDF of GetRobotModel: the arm to the flange, names without panda_, and the
    position-based velocity limits libfranka requires."""
    robot = _description()
    arm = _arm_links(robot)
    for element in list(robot):
        link = element.get("name") if element.tag == "link" else _link_of(element, "child")
        if element.tag in {"link", "joint"} and link not in arm:
            robot.remove(element)
    for element in robot.iter():
        for attribute in ("name", "link"):
            value = element.get(attribute)
            if value is not None and value.startswith(_PREFIX):
                element.set(attribute, value.removeprefix(_PREFIX))
    revolute = [joint for joint in robot.iter("joint") if joint.get("type") == "revolute"]
    for joint, ddq_max in zip(revolute, _DDQ_MAX, strict=True):
        ET.SubElement(
            joint,
            "position_based_velocity_limits",
            velocity_offset="0.0",
            deceleration_limit=repr(ddq_max),
        )
    return ET.tostring(robot, encoding="unicode")


def _triple(element: ET.Element | None, attribute: str) -> Vector:
    """An origin's "x y z" or "r p y" (zeros when absent, as in URDF)."""
    text = "0 0 0" if element is None else element.get(attribute, "0 0 0")
    return np.array([float(v) for v in text.split()], dtype=np.float64)


def _rotation_rpy(rpy: Vector) -> Vector:
    roll, pitch, yaw = (float(v) for v in rpy)
    cx, sx, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    cz, sz = np.cos(yaw), np.sin(yaw)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    rotation: Vector = rz @ ry @ rx
    return rotation


def _inertia(element: ET.Element | None) -> Vector:
    def get(key: str) -> float:
        return 0.0 if element is None else float(element.get(key, "0"))

    return np.array(
        [
            [get("ixx"), get("ixy"), get("ixz")],
            [get("ixy"), get("iyy"), get("iyz")],
            [get("ixz"), get("iyz"), get("izz")],
        ]
    )


def hand_end_effector() -> EndEffector:
    """The hand body's inertial in the same URDF, moved into the flange frame."""
    robot = _description()
    mount = next(joint for joint in robot.iter("joint") if _link_of(joint, "child") == _HAND)
    origin = mount.find("origin")
    rotation, offset = _rotation_rpy(_triple(origin, "rpy")), _triple(origin, "xyz")
    hand = next(link for link in robot.iter("link") if link.get("name") == _HAND)
    inertial = hand.find("inertial")
    frame = None if inertial is None else inertial.find("origin")
    in_hand = _rotation_rpy(_triple(frame, "rpy"))  # the inertia's axes in the hand frame
    com = rotation @ _triple(frame, "xyz") + offset
    axes = rotation @ in_hand
    inertia = axes @ _inertia(None if inertial is None else inertial.find("inertia")) @ axes.T
    return EndEffector(com, inertia)
