"""A serial arm's kinematics and dynamics as CasADi SX expressions, from a numeric pinocchio model.

The PyPI pin wheel has no pinocchio.casadi, so the optimiser gets its own: the joint
placements, axes and link inertias are read from the pinocchio model (one source of truth) and
the recursive Newton-Euler algorithm is written out symbolically in pinocchio's conventions
(motions [v; w], forces [f; n], each body's quantities in its own joint frame). M(q) is
assembled column by column from RNEA with unit accelerations. Tests compare every function
with pinocchio's to 1e-10.

A payload is blended in by a weight a in [0, 1]: the last body's spatial inertia is
(1 - a) I_bare + a I_loaded, which is exact for a = 0 and a = 1 and, inertia being linear in
its parameters, a physical body in between (the payload fading in, as the gravity compensation
does after a grasp).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import casadi as ca
import numpy as np
import pinocchio as pin

from tankguard.control.errors import ControlError
from tankguard.protocol.robot import Vector

__all__ = ["SymbolicArm", "SymbolicKinematics"]

_AXES: Final = {"JointModelRX": 0, "JointModelRY": 1, "JointModelRZ": 2}


def _rotation(axis: int, angle: ca.SX) -> ca.SX:
    c, s = ca.cos(angle), ca.sin(angle)
    if axis == 0:
        return ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, c, -s), ca.horzcat(0, s, c))
    if axis == 1:
        return ca.vertcat(ca.horzcat(c, 0, s), ca.horzcat(0, 1, 0), ca.horzcat(-s, 0, c))
    return ca.vertcat(ca.horzcat(c, -s, 0), ca.horzcat(s, c, 0), ca.horzcat(0, 0, 1))


@dataclass(frozen=True)
class _Body:
    """One joint and the body it moves: placement in the parent joint's frame (R, p), the
    joint's axis (0, 1, 2 for x, y, z) and the body's inertia (mass, com, inertia at com)."""

    R: Vector
    p: Vector
    axis: int
    mass: float
    com: Vector
    inertia: Vector


def _bodies(model: pin.Model) -> list[_Body]:
    bodies = []
    for i in range(1, model.njoints):
        kind = model.joints[i].shortname()
        if kind not in _AXES:
            raise ControlError(f"joint {model.names[i]} is a {kind}: only revolute x/y/z joints")
        if model.parents[i] != i - 1:
            raise ControlError("the symbolic model handles serial chains only")
        placement = model.jointPlacements[i]
        inertia = model.inertias[i]
        bodies.append(
            _Body(
                np.array(placement.rotation),
                np.array(placement.translation),
                _AXES[kind],
                float(inertia.mass),
                np.array(inertia.lever),
                np.array(inertia.inertia),
            )
        )
    return bodies


@dataclass(frozen=True)
class SymbolicKinematics:
    """The TCP at q: its pose (R, p) in the base frame and its zero Jacobian, rows [v; w]."""

    R: ca.SX
    p: ca.SX
    jacobian: ca.SX


class SymbolicArm:
    """Symbolic forward kinematics, RNEA, gravity and mass matrix of a serial revolute arm.

    Args:
        bare: the arm's pinocchio model without payload.
        loaded: the same arm with the payload on its last body (None: no payload).
        tcp_frame: the frame whose pose and Jacobian kinematics() gives.
    """

    def __init__(self, bare: pin.Model, tcp_frame: str, loaded: pin.Model | None = None) -> None:
        self._bodies = _bodies(bare)
        self.nq = bare.nq
        if loaded is None:
            loaded = bare
        last = loaded.inertias[loaded.njoints - 1]
        self._loaded_last = (float(last.mass), np.array(last.lever), np.array(last.inertia))
        if not bare.existFrame(tcp_frame):
            raise ControlError(f"the model has no frame {tcp_frame!r}")
        frame = bare.frames[bare.getFrameId(tcp_frame)]
        if frame.parentJoint != bare.njoints - 1:
            raise ControlError(f"frame {tcp_frame!r} is not on the arm's last joint")
        self._tcp_R = np.array(frame.placement.rotation)
        self._tcp_p = np.array(frame.placement.translation)
        self._gravity = np.array(bare.gravity.linear)

    def _inertia(self, index: int, weight: ca.SX | float) -> tuple[ca.SX, ca.SX, ca.SX]:
        """(mass, mass * com, inertia about the joint origin) of body index, payload blended."""
        body = self._bodies[index]

        def about_origin(mass: float, com: Vector, inertia: Vector) -> Vector:
            return inertia + mass * (float(com @ com) * np.eye(3) - np.outer(com, com))

        mass = ca.SX(body.mass)
        first = ca.SX(body.mass * body.com)
        second = ca.SX(about_origin(body.mass, body.com, body.inertia))
        if index < len(self._bodies) - 1:
            return mass, first, second
        m, c, inertia = self._loaded_last
        return (
            (1 - weight) * mass + weight * m,
            (1 - weight) * first + weight * ca.SX(m * c),
            (1 - weight) * second + weight * ca.SX(about_origin(m, c, inertia)),
        )

    def _placements(self, q: ca.SX) -> list[tuple[ca.SX, ca.SX]]:
        """Each joint's (R, p) in its parent joint's frame at q."""
        return [
            (ca.mtimes(ca.SX(b.R), _rotation(b.axis, q[i])), ca.SX(b.p))
            for i, b in enumerate(self._bodies)
        ]

    def rnea(
        self, q: ca.SX, dq: ca.SX, ddq: ca.SX, *, weight: ca.SX | float = 0.0, gravity: bool = True
    ) -> ca.SX:
        """tau = M(q) ddq + C(q, dq) dq + g(q) [N m] (g left out when gravity is False)."""
        placements = self._placements(q)
        n = self.nq
        v_lin, v_ang = ca.SX.zeros(3), ca.SX.zeros(3)
        a_lin = ca.SX(-self._gravity) if gravity else ca.SX.zeros(3)
        a_ang = ca.SX.zeros(3)
        forces = []
        for i, (R, p) in enumerate(placements):
            axis = ca.SX.zeros(3)
            axis[self._bodies[i].axis] = 1
            Rt = R.T
            # actInv: into the child's frame, then the joint's own motion along its axis.
            v_lin = ca.mtimes(Rt, v_lin - ca.cross(p, v_ang))
            v_ang = ca.mtimes(Rt, v_ang) + axis * dq[i]
            a_lin = ca.mtimes(Rt, a_lin - ca.cross(p, a_ang))
            a_ang = ca.mtimes(Rt, a_ang) + axis * ddq[i]
            # + v x (S dq): the joint's velocity seen from the moving body.
            joint_w = axis * dq[i]
            a_lin = a_lin + ca.cross(v_lin, joint_w)
            a_ang = a_ang + ca.cross(v_ang, joint_w)
            m, mc, inertia = self._inertia(i, weight)
            # I a + v x* (I v), with I about the joint origin: f = m a - mc x w, n = I w + mc x a.
            f_lin = m * a_lin - ca.cross(mc, a_ang)
            f_ang = ca.mtimes(inertia, a_ang) + ca.cross(mc, a_lin)
            h_lin = m * v_lin - ca.cross(mc, v_ang)
            h_ang = ca.mtimes(inertia, v_ang) + ca.cross(mc, v_lin)
            f_lin = f_lin + ca.cross(v_ang, h_lin)
            f_ang = f_ang + ca.cross(v_ang, h_ang) + ca.cross(v_lin, h_lin)
            forces.append([f_lin, f_ang])
        tau = ca.SX.zeros(n)
        for i in reversed(range(n)):
            f_lin, f_ang = forces[i]
            tau[i] = f_ang[self._bodies[i].axis]
            if i > 0:
                R, p = placements[i]
                parent_f = ca.mtimes(R, f_lin)
                forces[i - 1][0] = forces[i - 1][0] + parent_f
                forces[i - 1][1] = forces[i - 1][1] + ca.mtimes(R, f_ang) + ca.cross(p, parent_f)
        return tau

    def gravity(self, q: ca.SX, *, weight: ca.SX | float = 0.0) -> ca.SX:
        """g(q) [N m]."""
        zero = ca.SX.zeros(self.nq)
        return self.rnea(q, zero, zero, weight=weight)

    def mass(self, q: ca.SX, *, weight: ca.SX | float = 0.0) -> ca.SX:
        """M(q) [kg m^2], column j = RNEA with ddq = e_j, no velocity, no gravity."""
        zero = ca.SX.zeros(self.nq)
        columns = []
        for j in range(self.nq):
            unit = ca.SX.zeros(self.nq)
            unit[j] = 1
            columns.append(self.rnea(q, zero, unit, weight=weight, gravity=False))
        return ca.horzcat(*columns)

    def _chain(self, q: ca.SX) -> list[tuple[ca.SX, ca.SX, ca.SX]]:
        """Each joint's frame in the base at q: (R, origin, axis), axis R's column of the joint."""
        R = ca.SX.eye(3)
        p = ca.SX.zeros(3)
        chain = []
        for i, (R_i, p_i) in enumerate(self._placements(q)):
            p = p + ca.mtimes(R, p_i)
            R = ca.mtimes(R, R_i)
            chain.append((R, p, R[:, self._bodies[i].axis]))
        return chain

    @staticmethod
    def _linear_jacobian(
        chain: list[tuple[ca.SX, ca.SX, ca.SX]], point: ca.SX, joints: int
    ) -> ca.SX:
        """The linear velocity's Jacobian of a point moved by the first joints, zero beyond."""
        columns = [ca.cross(z, point - o) for _, o, z in chain[:joints]]
        columns += [ca.SX.zeros(3)] * (len(chain) - joints)
        return ca.horzcat(*columns)

    def kinematics(self, q: ca.SX) -> SymbolicKinematics:
        """The TCP's pose in the base frame and its zero Jacobian (LOCAL_WORLD_ALIGNED)."""
        chain = self._chain(q)
        R, p, _ = chain[-1]
        p_tcp = p + ca.mtimes(R, ca.SX(self._tcp_p))
        R_tcp = ca.mtimes(R, ca.SX(self._tcp_R))
        linear = self._linear_jacobian(chain, p_tcp, len(chain))
        angular = ca.horzcat(*(z for _, _, z in chain))
        return SymbolicKinematics(R_tcp, p_tcp, ca.vertcat(linear, angular))

    def point_kinematics(self, q: ca.SX, joint: int, point: Vector) -> tuple[ca.SX, ca.SX]:
        """(position, linear Jacobian 3 x nq) in the base frame of a point fixed in joint's
        frame (pinocchio's joint index, 1..nq) at point [m]."""
        if not 1 <= joint <= self.nq:
            raise ControlError(f"joint index {joint} is not one of the arm's 1..{self.nq}")
        chain = self._chain(q)
        R, origin, _ = chain[joint - 1]
        position = origin + ca.mtimes(R, ca.SX(point))
        return position, self._linear_jacobian(chain, position, joint)
