"""The controller's pinocchio model: FK, zero Jacobian, gravity, mass, payload, IK."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tankguard.control.errors import ControlError, UnreachablePoseError
from tankguard.control.robot_model import GRAVITY, RobotModel
from tankguard.protocol.robot import NUM_JOINTS, Q_MAX, Q_MIN, Q_START, Vector


def _random_q(rng: np.random.Generator) -> Vector:
    # A margin inside the limits so finite differences never step across one.
    margin = 0.05
    return rng.uniform(np.array(Q_MIN) + margin, np.array(Q_MAX) - margin)


def test_fk_of_q_start_puts_the_tcp_in_front_pointing_down(model: RobotModel) -> None:
    T = model.t_world_tcp(np.array(Q_START))
    np.testing.assert_allclose(T[:3, 3], [0.307, 0.0, 0.487], atol=1e-3)
    np.testing.assert_allclose(T[:3, :3], np.diag([1.0, -1.0, -1.0]), atol=1e-9)
    np.testing.assert_allclose(T[3], [0.0, 0.0, 0.0, 1.0])


def test_the_tcp_is_0_1034_m_beyond_the_hand(model: RobotModel) -> None:
    q = np.array(Q_START)
    hand = model.t_world_frame(q, "panda_hand")
    tcp = model.t_world_tcp(q)
    np.testing.assert_allclose(
        hand[:3, :3].T @ (tcp[:3, 3] - hand[:3, 3]), [0, 0, 0.1034], atol=1e-9
    )


def test_an_unknown_frame_names_the_available_ones(model: RobotModel) -> None:
    with pytest.raises(ControlError, match="panda_hand_tcp"):
        model.t_world_frame(np.array(Q_START), "no_such_frame")


def test_the_model_has_the_seven_arm_joints_only(model: RobotModel) -> None:
    assert model.pinocchio_model.nq == NUM_JOINTS
    assert model.pinocchio_model.nv == NUM_JOINTS


def test_the_jacobian_is_the_derivative_of_fk_in_base_axes(model: RobotModel) -> None:
    rng = np.random.default_rng(7)
    eps = 1e-6
    for _ in range(10):
        q = _random_q(rng)
        T = model.t_world_tcp(q)
        numeric = np.zeros((6, NUM_JOINTS))
        for i in range(NUM_JOINTS):
            dq = np.zeros(NUM_JOINTS)
            dq[i] = eps
            plus, minus = model.t_world_tcp(q + dq), model.t_world_tcp(q - dq)
            numeric[:3, i] = (plus[:3, 3] - minus[:3, 3]) / (2 * eps)
            # The world-frame angular velocity: log(R(q + dq) R(q - dq)^T) / (2 dq).
            numeric[3:, i] = pin.log3(plus[:3, :3] @ minus[:3, :3].T) / (2 * eps)
        analytic = model.jacobian(q)
        np.testing.assert_allclose(analytic, numeric, atol=1e-7)
        T_again, J_again = model.kinematics(q)
        np.testing.assert_allclose(T_again, T, atol=1e-12)
        np.testing.assert_allclose(J_again, analytic, atol=1e-12)


def _potential_energy(model: RobotModel, q: Vector) -> float:
    pinocchio_model = model.pinocchio_model
    data = pinocchio_model.createData()
    return float(pin.computePotentialEnergy(pinocchio_model, data, q))


def test_gravity_is_the_gradient_of_the_potential_energy(model: RobotModel) -> None:
    rng = np.random.default_rng(3)
    eps = 1e-6
    for _ in range(5):
        q = _random_q(rng)
        numeric = np.array(
            [
                (
                    _potential_energy(model, q + eps * np.eye(NUM_JOINTS)[i])
                    - _potential_energy(model, q - eps * np.eye(NUM_JOINTS)[i])
                )
                / (2 * eps)
                for i in range(NUM_JOINTS)
            ]
        )
        np.testing.assert_allclose(model.gravity(q), numeric, atol=1e-6)


def test_the_mass_matrix_is_symmetric_positive_definite(model: RobotModel) -> None:
    rng = np.random.default_rng(4)
    for _ in range(5):
        q = _random_q(rng)
        mass = model.mass(q)
        np.testing.assert_allclose(mass, mass.T)
        assert np.min(np.linalg.eigvalsh(mass)) > 0
        # M ddq + h = tau inverts aba.
        dq, tau = rng.normal(size=NUM_JOINTS), rng.normal(size=NUM_JOINTS)
        ddq = model.forward_dynamics(q, dq, tau)
        np.testing.assert_allclose(mass @ ddq + model.nonlinear_effects(q, dq), tau, atol=1e-9)
        # The kinetic energy of the forward pass is the mass matrix's quadratic form.
        assert model.kinetic_energy(q, dq) == pytest.approx(0.5 * dq @ mass @ dq, rel=1e-12)


def test_a_payload_adds_the_gravity_of_a_point_mass_at_its_com(model: RobotModel) -> None:
    rng = np.random.default_rng(5)
    mass, com_in_tcp = 0.05, np.array([0.0, 0.0, 0.035])
    loaded = model.with_payload(mass, com_in_tcp)
    assert loaded.payload_mass == mass
    assert model.payload_mass == 0.0  # with_payload leaves the original alone
    for _ in range(5):
        q = _random_q(rng)
        T, J = model.kinematics(q)
        r = T[:3, :3] @ com_in_tcp
        # The weight m g at the com, as a [f; tau] about the TCP, held by -J^T of it.
        weight = mass * GRAVITY
        expected = -J.T @ np.concatenate((weight, np.cross(r, weight)))
        np.testing.assert_allclose(loaded.gravity(q) - model.gravity(q), expected, atol=1e-12)
        np.testing.assert_allclose(loaded.t_world_tcp(q), T)
    np.testing.assert_allclose(loaded.with_payload(0.0, (0, 0, 0)).gravity(q), model.gravity(q))


def test_bad_payloads_are_refused(model: RobotModel) -> None:
    with pytest.raises(ControlError, match="mass"):
        model.with_payload(-1.0, (0, 0, 0))
    with pytest.raises(ControlError, match="com_in_tcp"):
        model.with_payload(1.0, np.zeros(2))


def test_ik_round_trips_random_reachable_poses(model: RobotModel) -> None:
    rng = np.random.default_rng(11)
    for _ in range(30):
        q = _random_q(rng)
        target = model.t_world_tcp(q)
        seed = np.clip(q + rng.normal(0.0, 0.3, NUM_JOINTS), Q_MIN, Q_MAX)
        solution = model.solve_ik(target, seed)
        assert np.all(solution >= Q_MIN)
        assert np.all(solution <= Q_MAX)
        reached = model.t_world_tcp(solution)
        np.testing.assert_allclose(reached[:3, 3], target[:3, 3], atol=1e-6)
        assert np.linalg.norm(pin.log3(reached[:3, :3].T @ target[:3, :3])) < 1e-5


def test_ik_reaches_the_task_workspace_from_q_start(model: RobotModel) -> None:
    target = model.t_world_tcp(np.array(Q_START))
    target[:3, 3] = [0.45, 0.15, 0.345]
    solution = model.solve_ik(target, np.array(Q_START))
    np.testing.assert_allclose(model.t_world_tcp(solution), target, atol=1e-6)


def test_a_pose_2_m_away_is_unreachable(model: RobotModel) -> None:
    target = model.t_world_tcp(np.array(Q_START))
    target[0, 3] += 2.0
    with pytest.raises(UnreachablePoseError, match=r"misses it by"):
        model.solve_ik(target, np.array(Q_START))


def test_ik_refuses_a_matrix_that_is_not_a_pose(model: RobotModel) -> None:
    with pytest.raises(ControlError, match="orthonormal"):
        model.solve_ik(np.diag([2.0, 1.0, 1.0, 1.0]), np.array(Q_START))
