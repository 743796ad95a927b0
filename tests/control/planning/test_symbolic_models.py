"""The optimiser's symbolic arm and spring against pinocchio and the controller's numpy spring."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

from tankguard.control.errors import ControlError
from tankguard.control.planning.bspline import basis_matrix
from tankguard.control.planning.double_pendulum import TIP_FRAME, double_pendulum_model
from tankguard.control.planning.symbolic_dynamics import SymbolicArm
from tankguard.control.planning.symbolic_spring import spring_wrench
from tankguard.control.points_of_interest import anchors, panda_points_of_interest, poi_motion
from tankguard.control.robot_model import RobotModel
from tankguard.control.spatial_spring import SpatialSpring
from tankguard.protocol.robot import TCP_FRAME


def _functions(arm: SymbolicArm) -> tuple[ca.Function, ca.Function]:
    n = arm.nq
    q, dq, ddq, w = ca.SX.sym("q", n), ca.SX.sym("dq", n), ca.SX.sym("ddq", n), ca.SX.sym("w")
    dynamics = ca.Function(
        "dyn",
        [q, dq, ddq, w],
        [arm.rnea(q, dq, ddq, weight=w), arm.mass(q, weight=w), arm.gravity(q, weight=w)],
    )
    kin = arm.kinematics(q)
    return dynamics, ca.Function("kin", [q], [kin.R, kin.p, kin.jacobian])


@pytest.mark.parametrize("weight", [0.0, 1.0, 0.4])
def test_the_panda_matches_pinocchio(model: RobotModel, weight: float) -> None:
    loaded = model.with_payload(0.8, (0.01, -0.02, 0.06))
    arm = SymbolicArm(model.pinocchio_model, TCP_FRAME, loaded.pinocchio_model)
    dynamics, kinematics = _functions(arm)
    rng = np.random.default_rng(7)
    # A blended payload is a body whose inertial parameters are blended.
    blended = pin.Model(model.pinocchio_model)
    last = blended.njoints - 1
    bare_i, loaded_i = model.pinocchio_model.inertias[last], loaded.pinocchio_model.inertias[last]
    blended.inertias[last] = pin.Inertia.FromDynamicParameters(
        (1 - weight) * bare_i.toDynamicParameters() + weight * loaded_i.toDynamicParameters()
    )
    data = blended.createData()
    for _ in range(5):
        q, dq, ddq = (rng.uniform(-1.5, 1.5, 7) for _ in range(3))
        tau, mass, gravity = (np.array(v) for v in dynamics(q, dq, ddq, weight))
        np.testing.assert_allclose(tau.ravel(), pin.rnea(blended, data, q, dq, ddq), atol=1e-10)
        np.testing.assert_allclose(mass, pin.crba(blended, data, q), atol=1e-10)
        np.testing.assert_allclose(
            gravity.ravel(), pin.computeGeneralizedGravity(blended, data, q), atol=1e-10
        )
        R, p, J = (np.array(v) for v in kinematics(q))
        T, jacobian = model.kinematics(q)
        np.testing.assert_allclose(R, T[:3, :3], atol=1e-12)
        np.testing.assert_allclose(p.ravel(), T[:3, 3], atol=1e-12)
        np.testing.assert_allclose(J, jacobian, atol=1e-12)


def test_the_points_of_interest_move_as_pinocchio_says(model: RobotModel) -> None:
    bare = model.pinocchio_model
    arm = SymbolicArm(bare, TCP_FRAME)
    q_sym = ca.SX.sym("q", 7)
    pois = panda_points_of_interest((0.0, 0.0, 0.085))
    functions = [
        ca.Function(a.name, [q_sym], list(arm.point_kinematics(q_sym, a.joint, a.point)))
        for a in anchors(bare, pois)
    ]
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-1.5, 1.5, 7)
        dq = rng.normal(size=7)
        motion = poi_motion(bare, bare, pois, q[None, :], dq[None, :], np.ones(1))
        data = bare.createData()
        pin.framesForwardKinematics(bare, data, q)
        for poi, function in zip(pois, functions, strict=True):
            position, jacobian = (np.array(v) for v in function(q))
            frame = data.oMf[bare.getFrameId(poi.frame)]
            np.testing.assert_allclose(
                position.ravel(), frame.act(np.array(poi.offset)), atol=1e-12
            )
            speed = np.linalg.norm(jacobian @ dq)
            assert speed == pytest.approx(motion.speed[0, motion.names.index(poi.name)], rel=1e-10)
    with pytest.raises(ControlError, match="joint index 8"):
        arm.point_kinematics(q_sym, 8, np.zeros(3))


def test_the_double_pendulum_matches_pinocchio() -> None:
    pendulum = double_pendulum_model()
    arm = SymbolicArm(pendulum, TIP_FRAME)
    dynamics, kinematics = _functions(arm)
    data = pendulum.createData()
    q, dq, ddq = np.array([0.4, -0.9]), np.array([1.0, 2.0]), np.array([-3.0, 0.5])
    tau, mass, _ = (np.array(v) for v in dynamics(q, dq, ddq, 0.0))
    np.testing.assert_allclose(tau.ravel(), pin.rnea(pendulum, data, q, dq, ddq), atol=1e-12)
    np.testing.assert_allclose(mass, pin.crba(pendulum, data, q), atol=1e-12)
    _, p, _ = kinematics(np.zeros(2))
    np.testing.assert_allclose(np.array(p).ravel(), [0.0, 0.0, -1.0], atol=1e-15)  # hanging


def test_the_symbolic_spring_is_the_controllers_spring() -> None:
    k, R, p = ca.SX.sym("k", 3), ca.SX.sym("R", 3, 3), ca.SX.sym("p", 3)
    wrench = ca.Function("w", [k, R, p], [spring_wrench(k, R, p)])
    rng = np.random.default_rng(11)
    for _ in range(20):
        stiffness = rng.uniform(1.0, 5000.0, 3)
        T = np.eye(4)
        T[:3, :3] = pin.exp3(rng.normal(size=3))
        T[:3, 3] = rng.normal(scale=0.2, size=3)
        spring = SpatialSpring(
            stiffness[0] * np.eye(3), np.diag([stiffness[1], stiffness[1], stiffness[2]])
        )
        expected = spring.general_wrench(T)
        got = np.array(wrench(stiffness, T[:3, :3], T[:3, 3])).ravel()
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-9)


def test_the_spline_stays_within_its_coefficients_bounds_sampled_at_1_khz() -> None:
    rng = np.random.default_rng(2)
    basis = basis_matrix(np.arange(30_001) * 1e-3, 30, 30.0)
    lower, upper = 20.0, 1e5
    for _ in range(20):
        alpha = rng.choice([lower, upper], size=30) * rng.uniform(1.0, 1.0001, 30)
        alpha = np.clip(alpha, lower, upper)
        k = basis @ alpha
        assert k.min() >= lower - 1e-9
        assert k.max() <= upper + 1e-9
    np.testing.assert_allclose(basis.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(basis >= 0.0)
    # Clamped: the curve starts at the first coefficient and ends at the last.
    alpha = rng.uniform(lower, upper, 30)
    k = basis @ alpha
    assert k[0] == pytest.approx(alpha[0])
    assert k[-1] == pytest.approx(alpha[-1])
