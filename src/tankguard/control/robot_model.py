"""The controller's model of the Panda: pinocchio on franka_description's URDF, fingers fixed.

The URDF has nq = 9 (seven arm joints and two finger joints). The controller commands only the
arm, and the robot reports only the arm's q, so the model is pinocchio's *reduced* model: the
finger joints are locked at a given width (pinocchio.buildReducedModel), their links become
rigid parts of the hand, and q, dq, tau are the 7-vectors of protocol.robot. The fingers' mass
(2 x 0.015 kg) stays; only its position moves with the width, a sub-millimetre shift of the
hand's centre of mass, which is why one width (open, as the hand starts) serves the whole task.

Conventions:
    - Poses are 4x4 homogeneous matrices named like ``T_world_tcp`` (the TCP frame
      panda_hand_tcp in the robot's base frame, which is pinocchio's world frame).
    - Twists and Jacobians are pinocchio's and libfranka's: **[v; w]**, linear part first. The
      Jacobian is the "zero Jacobian" of libfranka, pinocchio's LOCAL_WORLD_ALIGNED: v is the
      velocity of the TCP's origin and w the angular velocity, both in base-frame axes. The
      thesis writes twists [w; v] (eq. 9) with the linear part of the *spatial* twist
      (pinocchio's WORLD); tankguard.control.spatial_spring keeps the thesis's order and
      cartesian_impedance converts in one place.
    - Wrenches dual to these twists are [f; tau], the torque taken about the TCP's origin.

The methods on the 1 kHz path reuse one pinocchio Data (no allocation inside pinocchio) and
return fresh numpy arrays, so a result never changes under the caller's feet. Measured on the
2-core reference machine: t_world_tcp, jacobian, gravity, mass ~1 us each; kinematics (pose and
Jacobian in one pass) + gravity ~2.6 us; solve_ik ~0.15 ms from Q_START to the task's poses.
The model is not thread-safe: give each thread its own (``copy()``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Final

import numpy as np
import pinocchio as pin

from tankguard.control.errors import ControlError, UnreachablePoseError
from tankguard.protocol.description import panda_urdf_path
from tankguard.protocol.robot import (
    ARM_JOINT_NAMES,
    FINGER_JOINT_NAMES,
    HAND_MAX_WIDTH,
    NUM_JOINTS,
    Q_MAX,
    Q_MIN,
    Q_START,
    TCP_FRAME,
    Vector,
)

__all__ = [
    "GRAVITY",
    "IK_ORIENTATION_TOLERANCE",
    "IK_POSITION_TOLERANCE",
    "RobotModel",
]

GRAVITY: Final = np.array([0.0, 0.0, -9.81])  # [m/s^2], libfranka's default
IK_POSITION_TOLERANCE: Final = 1e-3  # [m] what solve_ik accepts as reached
IK_ORIENTATION_TOLERANCE: Final = 1e-2  # [rad]

# The IK iterates well past its tolerances when it can (a planner seeding from its result wants
# the exact pose); these are the errors at which it stops early.
_IK_POSITION_CONVERGED: Final = 1e-7  # [m]
_IK_ORIENTATION_CONVERGED: Final = 1e-6  # [rad]
_IK_MAX_DAMPING: Final = 1e6  # Levenberg-Marquardt gives up when its damping grows past this


def _reduced_arm_model(urdf: Path, finger_width: float) -> pin.Model:
    full = pin.buildModelFromUrdf(str(urdf))
    for name in (*ARM_JOINT_NAMES, *FINGER_JOINT_NAMES):
        if not full.existJointName(name):
            raise ControlError(f"{urdf} has no joint {name}; its joints: {list(full.names)[1:]}")
    q_reference = pin.neutral(full)
    for i, name in enumerate(ARM_JOINT_NAMES):
        q_reference[full.joints[full.getJointId(name)].idx_q] = Q_START[i]
    for name in FINGER_JOINT_NAMES:
        q_reference[full.joints[full.getJointId(name)].idx_q] = finger_width / 2
    locked = [full.getJointId(name) for name in FINGER_JOINT_NAMES]
    reduced = pin.buildReducedModel(full, locked, q_reference)
    if tuple(reduced.names)[1:] != ARM_JOINT_NAMES:
        raise ControlError(f"the reduced model's joints are {list(reduced.names)[1:]}")
    return reduced


class RobotModel:
    """Kinematics and dynamics of the arm with the hand (fingers fixed) and an optional payload.

    Args:
        finger_width: the width the finger joints are locked at, in [0, 0.08] [m].
        urdf: the URDF to load; default: protocol.description.panda_urdf_path().

    A payload (the grasped peg) is added with ``with_payload``, which returns a new model.
    """

    def __init__(self, *, finger_width: float = HAND_MAX_WIDTH, urdf: Path | None = None) -> None:
        if not 0.0 <= finger_width <= HAND_MAX_WIDTH:
            raise ControlError(
                f"finger_width must be in [0, {HAND_MAX_WIDTH}] m, got {finger_width}"
            )
        self._urdf = urdf if urdf is not None else panda_urdf_path()
        self._finger_width = float(finger_width)
        self._bare = _reduced_arm_model(self._urdf, self._finger_width)
        self._payload_mass = 0.0
        self._payload_com_in_tcp: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self._init_from(self._bare)

    def _init_from(self, model: pin.Model) -> None:
        self._model = model
        self._data = model.createData()
        self._ik_data = model.createData()
        # Names resolved to ids once, never in the 1 kHz loop.
        self._frames: dict[str, int] = {frame.name: i for i, frame in enumerate(model.frames)}
        self._tcp = self._frames[TCP_FRAME]
        self._zero = np.zeros(NUM_JOINTS)
        self._q_min = np.array(Q_MIN)
        self._q_max = np.array(Q_MAX)
        # Some pinocchio versions' crba fill only M's upper triangle; pin 4's binding returns
        # it whole. Found out once, so that mass() symmetrises only where it must.
        probe = np.array(pin.crba(model, model.createData(), np.array(Q_START)))
        self._crba_is_full = bool(np.array_equal(probe, probe.T))

    # -- construction -----------------------------------------------------------------------

    def with_payload(
        self,
        mass: float,
        com_in_tcp: tuple[float, float, float] | Vector,
        inertia_at_com: Vector | None = None,
    ) -> RobotModel:
        """A new model with a payload rigidly attached to the hand, replacing any previous one.

        mass [kg] >= 0; com_in_tcp: its centre of mass in the TCP frame [m]; inertia_at_com:
        its 3x3 rotational inertia about the centre of mass in TCP axes [kg m^2] (default: a
        point mass, all that gravity compensation needs).
        """
        com = np.asarray(com_in_tcp, dtype=np.float64)
        if not (np.isfinite(mass) and mass >= 0.0):
            raise ControlError(f"payload mass must be finite and >= 0 kg, got {mass}")
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ControlError(f"payload com_in_tcp must be 3 finite values [m], got {com_in_tcp}")
        inertia = np.zeros((3, 3)) if inertia_at_com is None else np.asarray(inertia_at_com)
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise ControlError(f"payload inertia_at_com must be a finite 3x3 matrix, got {inertia}")
        loaded = pin.Model(self._bare)
        if mass > 0.0:
            tcp = self._bare.frames[self._bare.getFrameId(TCP_FRAME)]
            # Rigid on the last arm joint, placed at the TCP: pinocchio merges the inertia.
            loaded.appendBodyToJoint(
                tcp.parentJoint, pin.Inertia(mass, com, inertia), tcp.placement
            )
        other = object.__new__(RobotModel)
        other._urdf = self._urdf
        other._finger_width = self._finger_width
        other._bare = self._bare
        other._payload_mass = float(mass)
        other._payload_com_in_tcp = (float(com[0]), float(com[1]), float(com[2]))
        other._init_from(loaded)
        return other

    def copy(self) -> RobotModel:
        """An independent model (own pinocchio Data) with the same payload, e.g. for a thread."""
        return self.with_payload(self._payload_mass, self._payload_com_in_tcp)

    # -- facts ------------------------------------------------------------------------------

    @property
    def pinocchio_model(self) -> pin.Model:
        """The underlying pinocchio model (nq = nv = 7), e.g. for a planner; do not mutate."""
        return self._model

    @property
    def finger_width(self) -> float:
        """The width the fingers are locked at [m]."""
        return self._finger_width

    @property
    def payload_mass(self) -> float:
        """[kg]; 0 without a payload."""
        return self._payload_mass

    @property
    def payload_com_in_tcp(self) -> tuple[float, float, float]:
        """The payload's centre of mass in the TCP frame [m]."""
        return self._payload_com_in_tcp

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Every frame of the model (links, joints, panda_hand, panda_hand_tcp, ...)."""
        return tuple(self._frames)

    # -- the 1 kHz path ---------------------------------------------------------------------

    def t_world_tcp(self, q: Vector) -> Vector:
        """The TCP's pose in the base frame at q [rad]: a 4x4 matrix [m]."""
        pin.forwardKinematics(self._model, self._data, q)
        return np.array(pin.updateFramePlacement(self._model, self._data, self._tcp).homogeneous)

    def jacobian(self, q: Vector) -> Vector:
        """The TCP's 6x7 zero Jacobian at q: rows [v; w] in base-frame axes."""
        return np.array(
            pin.computeFrameJacobian(self._model, self._data, q, self._tcp, pin.LOCAL_WORLD_ALIGNED)
        )

    def kinematics(self, q: Vector) -> tuple[Vector, Vector]:
        """(T_world_tcp, zero Jacobian) at q in one kinematics pass; as the two methods."""
        model, data = self._model, self._data
        pin.computeJointJacobians(model, data, q)
        t_world_tcp = np.array(pin.updateFramePlacement(model, data, self._tcp).homogeneous)
        jacobian = pin.getFrameJacobian(model, data, self._tcp, pin.LOCAL_WORLD_ALIGNED)
        return t_world_tcp, np.array(jacobian)

    def gravity(self, q: Vector) -> Vector:
        """g(q) [N m]: the torque that holds the arm (and payload) still against gravity."""
        return np.array(pin.computeGeneralizedGravity(self._model, self._data, q))

    def mass(self, q: Vector) -> Vector:
        """M(q), the 7x7 joint-space inertia matrix [kg m^2], symmetric."""
        mass: Vector = np.array(pin.crba(self._model, self._data, q))
        if not self._crba_is_full:
            upper = np.triu(mass)
            mass = upper + np.triu(upper, 1).T
        return mass

    def kinetic_energy(self, q: Vector, dq: Vector) -> float:
        """1/2 dq^T M(q) dq [J], by pinocchio's forward pass: a fifth of building M(q)."""
        return float(pin.computeKineticEnergy(self._model, self._data, q, dq))

    def nonlinear_effects(self, q: Vector, dq: Vector) -> Vector:
        """C(q, dq) dq + g(q) [N m]."""
        return np.array(pin.nonLinearEffects(self._model, self._data, q, dq))

    def coriolis_matrix(self, q: Vector, dq: Vector) -> Vector:
        """C(q, dq), 7x7, with dM/dt = C + C^T (the momentum observer's C^T dq needs it)."""
        return np.array(pin.computeCoriolisMatrix(self._model, self._data, q, dq))

    def forward_dynamics(self, q: Vector, dq: Vector, tau: Vector) -> Vector:
        """ddq [rad/s^2] under the total joint torque tau [N m] (gravity not added: tau is all)."""
        return np.array(pin.aba(self._model, self._data, q, dq, tau))

    # -- off the 1 kHz path -----------------------------------------------------------------

    def t_world_frame(self, q: Vector, frame: str) -> Vector:
        """The pose of any named frame at q, a 4x4 matrix [m]."""
        frame_id = self._frames.get(frame)
        if frame_id is None:
            raise ControlError(f"no frame {frame!r}; available frames: {', '.join(self._frames)}")
        pin.forwardKinematics(self._model, self._ik_data, q)
        return np.array(pin.updateFramePlacement(self._model, self._ik_data, frame_id).homogeneous)

    def solve_ik(
        self,
        T_world_target: Vector,
        q_seed: Vector,
        *,
        position_tolerance: float = IK_POSITION_TOLERANCE,
        orientation_tolerance: float = IK_ORIENTATION_TOLERANCE,
        max_iterations: int = 200,
    ) -> Vector:
        """Joint positions within [Q_MIN, Q_MAX] that put the TCP at T_world_target.

        Damped least squares (Levenberg-Marquardt: the damping shrinks after a step that
        reduces the error and grows after one that does not), each step clipped to the joint
        limits. Tries q_seed, then Q_START. Raises UnreachablePoseError when the best result
        misses the pose by more than position_tolerance [m] or orientation_tolerance [rad].
        """
        target = _se3(T_world_target)
        seed = np.clip(np.asarray(q_seed, dtype=np.float64), self._q_min, self._q_max)
        if seed.shape != (NUM_JOINTS,) or not np.all(np.isfinite(seed)):
            raise ControlError(f"q_seed must be {NUM_JOINTS} finite values [rad], got {q_seed}")
        seeds = [seed] if np.allclose(seed, Q_START) else [seed, np.array(Q_START)]
        best: tuple[float, float] | None = None
        for start in seeds:
            q, position_error, orientation_error = self._levenberg_marquardt(
                target, start, max_iterations
            )
            if position_error <= position_tolerance and orientation_error <= orientation_tolerance:
                return q
            if best is None or position_error + orientation_error < sum(best):
                best = (position_error, orientation_error)
        assert best is not None
        p = np.round(target.translation, 4).tolist()
        raise UnreachablePoseError(
            f"no joint positions within the limits reach the TCP pose at {p} m: the best "
            f"misses it by {best[0] * 1e3:.1f} mm and {best[1]:.3f} rad (tolerance "
            f"{position_tolerance * 1e3:.1f} mm, {orientation_tolerance} rad)"
        )

    def _ik_residual(self, q: Vector, target: pin.SE3) -> tuple[Vector, pin.SE3]:
        pin.forwardKinematics(self._model, self._ik_data, q)
        current = pin.updateFramePlacement(self._model, self._ik_data, self._tcp)
        tcp_m_target = current.actInv(target)
        return np.array(pin.log6(tcp_m_target).vector), tcp_m_target

    def _levenberg_marquardt(
        self, target: pin.SE3, q: Vector, max_iterations: int
    ) -> tuple[Vector, float, float]:
        model, data = self._model, self._ik_data
        residual, tcp_m_target = self._ik_residual(q, target)
        cost = float(residual @ residual)
        damping = 1e-3
        identity = np.eye(6)
        for _ in range(max_iterations):
            if (
                np.linalg.norm(tcp_m_target.translation) < _IK_POSITION_CONVERGED
                and np.linalg.norm(residual[3:]) < _IK_ORIENTATION_CONVERGED
            ):
                break
            jacobian = pin.computeFrameJacobian(model, data, q, self._tcp, pin.LOCAL)
            # d log6(T_tcp^-1 T_target)/dq, as in pinocchio's inverse-kinematics example.
            error_jacobian = -pin.Jlog6(tcp_m_target.inverse()) @ jacobian
            step = -error_jacobian.T @ np.linalg.solve(
                error_jacobian @ error_jacobian.T + damping * identity, residual
            )
            candidate = np.clip(q + step, self._q_min, self._q_max)
            candidate_residual, candidate_m_target = self._ik_residual(candidate, target)
            candidate_cost = float(candidate_residual @ candidate_residual)
            if candidate_cost < cost:
                q, residual, tcp_m_target, cost = (
                    candidate,
                    candidate_residual,
                    candidate_m_target,
                    candidate_cost,
                )
                damping = max(damping * 0.3, 1e-9)
            else:
                damping *= 10.0
                if damping > _IK_MAX_DAMPING:
                    break
        # The position error in metres, whatever the rotation (log6's v is not a distance).
        position_error = float(np.linalg.norm(tcp_m_target.translation))
        orientation_error = float(np.linalg.norm(pin.log3(tcp_m_target.rotation)))
        return q, position_error, orientation_error


def _se3(T: Vector) -> pin.SE3:
    matrix = np.asarray(T, dtype=np.float64)
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise ControlError(f"a pose must be a finite 4x4 matrix, got shape {matrix.shape}")
    rotation = matrix[:3, :3]
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-6) or np.linalg.det(rotation) < 0:
        raise ControlError(f"a pose's rotation must be orthonormal and proper, got {rotation}")
    return pin.SE3(rotation, matrix[:3, 3])
