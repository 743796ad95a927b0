"""The geometric spring of eqs. (4)-(6) and the damper of eq. (10) in CasADi, for the optimiser.

The same formulas as control.spatial_spring.SpatialSpring.general_wrench (numpy, the 1 kHz
controller's), written for symbolic matrices; a test shows the two equal for random poses and
stiffnesses, and both equal to minus the derivative of the spring's potential. The stiffness is
the thesis's eq. (15), K = diag(k_o I3, k_p I2, k_v), in the virtual frame's axes (planar x, y
and vertical z of the target pose); no coupling.
"""

from __future__ import annotations

import casadi as ca

__all__ = ["spring_wrench", "stiffness_blocks"]


def _vee_as(A: ca.SX) -> ca.SX:
    """The vector of as(A) = (A - A^T)/2."""
    return 0.5 * ca.vertcat(A[2, 1] - A[1, 2], A[0, 2] - A[2, 0], A[1, 0] - A[0, 1])


def stiffness_blocks(k: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(K_o, K_t) of eq. (15) from k = [k_o, k_p, k_v]."""
    return ca.diag(ca.vertcat(k[0], k[0], k[0])), ca.diag(ca.vertcat(k[1], k[1], k[2]))


def spring_wrench(k: ca.SX, R: ca.SX, p: ca.SX) -> ca.SX:
    """[tau; f] on the end effector in its own frame (eqs. 4-5) at H_v_n = (R, p)."""
    K_o, K_t = stiffness_blocks(k)
    eye = ca.SX.eye(3)
    G_o = 0.5 * ca.trace(K_o) * eye - K_o
    G_t = 0.5 * ca.trace(K_t) * eye - K_t
    p_skew = ca.skew(p)
    R_T_p = ca.mtimes(R.T, p_skew)
    torque = -2.0 * _vee_as(ca.mtimes(G_o, R)) - _vee_as(ca.mtimes([G_t, R_T_p, p_skew, R]))
    force = -ca.mtimes(R.T, _vee_as(ca.mtimes(G_t, p_skew))) - _vee_as(
        ca.mtimes([G_t, R_T_p, R])
    )
    return ca.vertcat(torque, force)
