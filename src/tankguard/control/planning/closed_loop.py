"""The closed-loop model the optimiser rolls out: the arm under the time-varying Cartesian
impedance of eqs. (13), (15) and (16), one step of dt.

Per step, from (q, dq), the stiffness k = [k_o, k_p, k_v] and the step's data (virtual frame,
posture, payload weight):

- the spring's wrench of eqs. (4)-(6) at H_v_n (eq. 2), rotated to base axes about the TCP
  (the zero Jacobian's counterpart of eq. 7) and mapped by J^T (eq. 8);
- the damper of eq. (10) with b = 2 sqrt(k m) (eq. 16) on the TCP's twist relative to the
  virtual frame's (the frame moves; damping its absolute twist would drag on every planned
  motion), as the baseline does;
- the null-space posture term of the baseline, so that the redundant arm's elbow stays put;
- G_hat, the gravity of the arm and of the payload as far as it is held (eq. 13);
- the plate's contact on the held object's tip (a smooth one-sided spring) when there is one.

The arm: M(q) ddq + C(q, dq) dq + g(q) = tau_c + tau_contact, with the payload in M, C and g.
The impedance is stiff (k up to 1e5 N/m on an arm whose lightest Cartesian direction weighs
grams), so the step is linearly implicit in it: (M + dt J^T B J + dt^2 J^T K J) (dq' - dq) =
dt (tau_c + tau_contact - C dq - g), then q' = q + dt dq' (a backward-Euler step on the
spring-damper's linearisation, stable for any k; explicit in the contact, whose 5240 N/m is
soft at dt = 10 ms). The step's outputs are the next state and tau_c of eq. (13), the torque
that eq. (19) evaluates along the optimum.
"""

from __future__ import annotations

from typing import Final

import casadi as ca

from tankguard.control.planning.problem import PlanningProblem, PlateContact
from tankguard.control.planning.symbolic_dynamics import SymbolicArm
from tankguard.control.planning.symbolic_spring import spring_wrench

__all__ = ["STEP_DATA_WIDTH", "closed_loop_step", "tcp_pose_function"]

STEP_DATA_WIDTH: Final = 19  # frame R (9), p (3), twist (6), payload (1); plus the posture
_PROJECTOR_DAMPING: Final = 1e-6  # as the baseline's null-space projector
_CONTACT_SMOOTHING: Final = 2e-4  # [m] the contact's one-sided spring is smooth over this


def _softplus(x: ca.SX, width: float) -> ca.SX:
    """A smooth max(x, 0), within width * log 2 of it, without overflow."""
    return ca.fmax(x, 0) + width * ca.log1p(ca.exp(-ca.fabs(x) / width))


def _contact_torque(
    contact: PlateContact, kin_R: ca.SX, kin_p: ca.SX, jacobian: ca.SX, weight: ca.SX
) -> ca.SX:
    """J^T of the plate's push on the tip, about the TCP."""
    offset = ca.mtimes(kin_R, ca.DM(contact.tip_in_tcp))
    tip = kin_p + offset
    depth = _softplus(contact.plate_z - tip[2], _CONTACT_SMOOTHING)
    inside = ca.SX(1.0)
    for axis in (0, 1):
        distance = ca.sqrt((tip[axis] - contact.centre_xy[axis]) ** 2 + _CONTACT_SMOOTHING**2)
        # A logistic step written with tanh: exp() would overflow (and its derivative be NaN)
        # a metre away from the opening.
        inside = inside * 0.5 * (1 - ca.tanh((distance - contact.half_width) / _CONTACT_SMOOTHING))
    force = ca.vertcat(0, 0, weight * inside * contact.stiffness * depth)
    return ca.mtimes(jacobian.T, ca.vertcat(force, ca.cross(offset, force)))


def closed_loop_step(problem: PlanningProblem) -> ca.Function:
    """step(x, k, data) -> (x', tau_c): x = [q; dq], data = one row of the problem's
    step_parameters() (frame, posture, payload)."""
    arm = SymbolicArm(problem.bare, problem.tcp_frame, problem.loaded)
    nq = arm.nq
    dt = problem.dt
    x = ca.SX.sym("x", 2 * nq)
    k = ca.SX.sym("k", 3)
    data = ca.SX.sym("data", STEP_DATA_WIDTH + nq)
    q, dq = x[:nq], x[nq:]
    R_v = ca.reshape(data[0:9], 3, 3).T  # stored row-major
    p_v, twist_v = data[9:12], data[12:18]
    posture, weight = data[18 : 18 + nq], data[18 + nq]

    kin = arm.kinematics(q)
    J = kin.jacobian
    R_rel = ca.mtimes(R_v.T, kin.R)
    p_rel = ca.mtimes(R_v.T, kin.p - p_v)
    wrench_n = spring_wrench(k, R_rel, p_rel)  # [tau; f] in n
    spring = ca.vertcat(ca.mtimes(kin.R, wrench_n[3:]), ca.mtimes(kin.R, wrench_n[:3]))

    m_o, m_t = problem.damping_mass
    b = 2 * ca.sqrt(k * ca.vertcat(m_o, m_t, m_t))
    B_lin = ca.mtimes([R_v, ca.diag(ca.vertcat(b[1], b[1], b[2])), R_v.T])
    K_lin = ca.mtimes([R_v, ca.diag(ca.vertcat(k[1], k[1], k[2])), R_v.T])
    relative = ca.mtimes(J, dq) - twist_v
    damper = -ca.vertcat(ca.mtimes(B_lin, relative[:3]), b[0] * relative[3:])
    tau_impedance = ca.mtimes(J.T, spring + damper)

    k_ns, b_ns = problem.nullspace
    tau_posture = k_ns * (posture - q) - b_ns * dq
    JJt = ca.mtimes(J, J.T) + _PROJECTOR_DAMPING * ca.SX.eye(6)
    tau_ns = tau_posture - ca.mtimes(J.T, ca.solve(JJt, ca.mtimes(J, tau_posture)))

    gravity = arm.gravity(q, weight=weight)
    tau_c = tau_impedance + tau_ns + gravity
    tau_contact = (
        ca.SX.zeros(nq)
        if problem.contact is None
        else _contact_torque(problem.contact, kin.R, kin.p, J, weight)
    )
    coriolis = arm.rnea(q, dq, ca.SX.zeros(nq), weight=weight, gravity=False)
    mass = arm.mass(q, weight=weight)

    def block(linear: ca.SX, angular: ca.SX) -> ca.SX:
        return ca.blockcat(linear, ca.SX.zeros(3, 3), ca.SX.zeros(3, 3), angular)

    eye = ca.SX.eye(3)
    implicit = (
        mass
        + dt * ca.mtimes([J.T, block(B_lin, b[0] * eye), J])
        + dt**2 * ca.mtimes([J.T, block(K_lin, k[0] * eye), J])
    )
    # tau_c + tau_contact - C dq - g: G_hat equals the plant's g, so it cancels exactly.
    accel_dt = ca.solve(implicit, dt * (tau_impedance + tau_ns + tau_contact - coriolis))
    dq_next = dq + accel_dt
    x_next = ca.vertcat(q + dt * dq_next, dq_next)
    return ca.Function(
        "closed_loop_step", [x, k, data], [x_next, tau_c], ["x", "k", "data"], ["x_next", "tau_c"]
    )


def tcp_pose_function(problem: PlanningProblem) -> ca.Function:
    """tcp(q) -> (R, p): the TCP's pose in the base frame."""
    arm = SymbolicArm(problem.bare, problem.tcp_frame, problem.loaded)
    q = ca.SX.sym("q", arm.nq)
    kin = arm.kinematics(q)
    return ca.Function("tcp_pose", [q], [kin.R, kin.p], ["q"], ["R", "p"])
