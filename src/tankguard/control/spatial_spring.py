"""The geometric (spatial) spring of the thesis, eqs. (2)-(6), after Fasse and Broenink (1997).

A spring of 6x6 stiffness K = [[K_o, K_c], [K_c^T, K_t]] (rotational, coupling, translational;
eq. 3) joins a virtual frame v to the end effector's frame n. With H_v_n = (R, p) the pose of n
in v (eq. 2; R = R^v_n, p = p^v_n) its potential energy is

    V = -1/4 tr(p~ G_t p~) - 1/4 tr(p~ R G_t R^T p~) - tr(G_o R) + tr(G_c R^T p~) + tr(G_o)

and the wrench it exerts on n, expressed in n, is, with as() the antisymmetric part and
G = 1/2 tr(K) I - K (eq. 6):

    tau~ = -2 as(G_o R) - as(G_t R^T p~ p~ R) - 2 as(G_c p~ R)            (eq. 4)
    f~   = -R^T as(G_t p~) R - as(G_t R^T p~ R) - 2 as(G_c R)             (eq. 5)

The extracted text of eqs. (4)-(5) drops the transposes; those above are the ones for which the
wrench is minus the derivative of V along n's body twist (a test checks it by finite
differences), and V's Hessian at H_v_n = I is K. The constant tr(G_o) makes V(I) = 0.

Order: this module keeps the thesis's order, twists [w; v] and wrenches [tau; f] (eq. 9), both
in n's axes with the torque about n's origin. The robot model's order is [v; w] / [f; tau].
"""

from __future__ import annotations

from typing import Final

import numpy as np

from tankguard.control.errors import ControlError
from tankguard.protocol.robot import Vector

__all__ = ["SpatialSpring", "co_stiffness"]

_SYMMETRY_TOLERANCE: Final = 1e-9


def co_stiffness(stiffness: Vector) -> Vector:
    """G = 1/2 tr(K) I - K of a 3x3 stiffness block (eq. 6)."""
    co: Vector = 0.5 * float(np.trace(stiffness)) * np.eye(3) - stiffness
    return co


def _skew(v: Vector) -> Vector:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _vee_as(A: Vector) -> Vector:
    """The vector of as(A) = (A - A^T)/2."""
    vee: Vector = np.array([A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1]])
    return 0.5 * vee


class SpatialSpring:
    """The spring of eq. (3), K = [[K_o, K_c], [K_c^T, K_t]].

    rotational K_o [N m/rad], translational K_t [N/m], coupling K_c [N/rad], each 3x3 and
    symmetric; the 6x6 K must be positive definite (both checked on construction).
    """

    def __init__(
        self, rotational: Vector, translational: Vector, coupling: Vector | None = None
    ) -> None:
        k_o = np.array(rotational, dtype=np.float64)
        k_t = np.array(translational, dtype=np.float64)
        k_c = np.zeros((3, 3)) if coupling is None else np.array(coupling, dtype=np.float64)
        for name, block in (("rotational", k_o), ("translational", k_t), ("coupling", k_c)):
            if block.shape != (3, 3) or not np.all(np.isfinite(block)):
                raise ControlError(f"the {name} stiffness must be a finite 3x3 matrix")
            if not np.allclose(block, block.T, atol=_SYMMETRY_TOLERANCE):
                raise ControlError(f"the {name} stiffness must be symmetric, got {block}")
        stiffness = np.block([[k_o, k_c], [k_c.T, k_t]])
        if np.min(np.linalg.eigvalsh(stiffness)) <= 0.0:
            raise ControlError("the spring's 6x6 stiffness must be positive definite")
        self._stiffness = stiffness
        self._g_o = co_stiffness(k_o)
        self._g_t = co_stiffness(k_t)
        self._g_c = co_stiffness(k_c)
        self._coupled = bool(np.any(k_c != 0.0))
        self._trace_g_o = float(np.trace(self._g_o))
        # K = diag(k_o I3, k_t I3) reduces eqs. (4)-(5) to tau~ = -k_o as(R), f = -k_t R^T p
        # (R^T p~ p~ R is symmetric): the 1 kHz path takes that shortcut.
        self._isotropic: tuple[float, float] | None = None
        if (
            not self._coupled
            and np.array_equal(k_o, k_o[0, 0] * np.eye(3))
            and np.array_equal(k_t, k_t[0, 0] * np.eye(3))
        ):
            self._isotropic = (float(k_o[0, 0]), float(k_t[0, 0]))

    @classmethod
    def diagonal(cls, rotational: float, translational: float) -> SpatialSpring:
        """K = diag(k_o I3, k_t I3): k_o [N m/rad], k_t [N/m], both > 0."""
        if not (rotational > 0.0 and translational > 0.0):
            raise ControlError(
                f"stiffnesses must be > 0, got rotational {rotational}, translational "
                f"{translational}"
            )
        return cls(rotational * np.eye(3), translational * np.eye(3))

    @property
    def stiffness(self) -> Vector:
        """The 6x6 K, rows and columns [w; v] (a copy)."""
        return self._stiffness.copy()

    def potential(self, T_v_n: Vector) -> float:
        """V [J] at the pose T_v_n (4x4) of the end effector in the virtual frame."""
        R = T_v_n[:3, :3]
        p_skew = _skew(T_v_n[:3, 3])
        g_t, g_o, g_c = self._g_t, self._g_o, self._g_c
        return float(
            -0.25 * np.trace(p_skew @ g_t @ p_skew)
            - 0.25 * np.trace(p_skew @ R @ g_t @ R.T @ p_skew)
            - np.trace(g_o @ R)
            + np.trace(g_c @ R.T @ p_skew)
            + self._trace_g_o
        )

    def wrench(self, T_v_n: Vector) -> Vector:
        """[tau; f] [N m, N] on the end effector in its own frame, eqs. (4)-(5)."""
        if self._isotropic is not None:
            k_o, k_t = self._isotropic
            R = T_v_n[:3, :3]
            torque = (
                -k_o * 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
            )
            return np.concatenate((torque, -k_t * (R.T @ T_v_n[:3, 3])))
        return self.general_wrench(T_v_n)

    def general_wrench(self, T_v_n: Vector) -> Vector:
        """eqs. (4)-(5) term by term, whatever K (wrench uses it unless K is isotropic)."""
        R = T_v_n[:3, :3]
        p_skew = _skew(T_v_n[:3, 3])
        g_t, g_o = self._g_t, self._g_o
        R_T_p = R.T @ p_skew
        torque = -2.0 * _vee_as(g_o @ R) - _vee_as(g_t @ R_T_p @ p_skew @ R)
        force = -R.T @ _vee_as(g_t @ p_skew) - _vee_as(g_t @ R_T_p @ R)
        if self._coupled:
            torque -= 2.0 * _vee_as(self._g_c @ p_skew @ R)
            force -= 2.0 * _vee_as(self._g_c @ R)
        return np.concatenate((torque, force))
