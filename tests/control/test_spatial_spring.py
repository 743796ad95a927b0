"""The geometric spring, eqs. (2)-(6): its wrench is minus the gradient of its potential."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from tankguard.control.errors import ControlError
from tankguard.control.spatial_spring import SpatialSpring, co_stiffness
from tankguard.protocol.robot import Vector


def _body_twist_exp(twist_w_v: Vector) -> Vector:
    """exp of a twist in the thesis's order [w; v] (pinocchio's Motion takes (v, w))."""
    return np.array(pin.exp6(pin.Motion(twist_w_v[3:], twist_w_v[:3])).homogeneous)


def _numeric_wrench(spring: SpatialSpring, T_v_n: Vector, eps: float = 1e-6) -> Vector:
    """-dV/d(delta) along n's body twist delta = [w; v]: the wrench on n, in n."""
    wrench = np.zeros(6)
    for i in range(6):
        delta = np.zeros(6)
        delta[i] = eps
        plus = spring.potential(T_v_n @ _body_twist_exp(delta))
        minus = spring.potential(T_v_n @ _body_twist_exp(-delta))
        wrench[i] = -(plus - minus) / (2 * eps)
    return wrench


def _random_pose(rng: np.random.Generator, reach: float = 0.3) -> Vector:
    rotation = np.array(pin.exp3(rng.normal(0.0, 1.0, 3)))
    T = np.eye(4)
    T[:3, :3] = rotation
    T[:3, 3] = rng.uniform(-reach, reach, 3)
    return T


def _random_spring(rng: np.random.Generator) -> SpatialSpring:
    def symmetric(scale: float) -> Vector:
        A = rng.normal(size=(3, 3))
        return scale * (A + A.T) / 2

    return SpatialSpring(
        symmetric(5.0) + 30.0 * np.eye(3),
        symmetric(100.0) + 1000.0 * np.eye(3),
        symmetric(2.0),
    )


def test_co_stiffness_is_eq_6() -> None:
    K = np.diag([1.0, 2.0, 3.0])
    np.testing.assert_allclose(co_stiffness(K), np.diag([2.0, 1.0, 0.0]))


def test_the_wrench_of_a_general_spring_is_minus_the_potentials_gradient() -> None:
    rng = np.random.default_rng(0)
    for _ in range(20):
        spring = _random_spring(rng)
        T_v_n = _random_pose(rng)
        np.testing.assert_allclose(
            spring.wrench(T_v_n), _numeric_wrench(spring, T_v_n), rtol=1e-6, atol=1e-5
        )


def test_the_wrench_of_the_diagonal_spring_is_minus_the_potentials_gradient() -> None:
    rng = np.random.default_rng(1)
    spring = SpatialSpring.diagonal(rotational=30.0, translational=1000.0)
    for _ in range(20):
        T_v_n = _random_pose(rng)
        wrench = spring.wrench(T_v_n)
        np.testing.assert_allclose(wrench, _numeric_wrench(spring, T_v_n), rtol=1e-6, atol=1e-5)
        # The shortcut for K = diag(k_o I, k_t I) is eqs. (4)-(5) term by term.
        np.testing.assert_allclose(wrench, spring.general_wrench(T_v_n), atol=1e-10)


def test_the_diagonal_spring_is_k_t_p_and_k_o_sin_theta() -> None:
    spring = SpatialSpring.diagonal(rotational=30.0, translational=1000.0)
    T_v_n = np.eye(4)
    T_v_n[:3, 3] = [0.01, -0.02, 0.0]
    np.testing.assert_allclose(spring.wrench(T_v_n), [0, 0, 0, -10.0, 20.0, 0.0], atol=1e-12)
    assert spring.potential(T_v_n) == pytest.approx(0.5 * 1000.0 * 0.0005)
    theta = 0.3
    T_v_n = np.eye(4)
    T_v_n[:3, :3] = pin.exp3(np.array([0.0, 0.0, theta]))
    # Pulls back about -z with k_o sin(theta); V = k_o (1 - cos(theta)).
    np.testing.assert_allclose(
        spring.wrench(T_v_n), [0, 0, -30.0 * np.sin(theta), 0, 0, 0], atol=1e-12
    )
    assert spring.potential(T_v_n) == pytest.approx(30.0 * (1 - np.cos(theta)))


def test_the_potential_is_zero_at_rest_and_its_hessian_there_is_k() -> None:
    spring = _random_spring(np.random.default_rng(2))
    assert spring.potential(np.eye(4)) == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(spring.wrench(np.eye(4)), np.zeros(6), atol=1e-12)
    eps = 1e-4
    hessian = np.zeros((6, 6))
    basis = np.eye(6) * eps
    for i in range(6):
        for j in range(6):

            def v(d: Vector) -> float:
                return spring.potential(_body_twist_exp(d))

            hessian[i, j] = (
                v(basis[i] + basis[j])
                - v(basis[i] - basis[j])
                - v(-basis[i] + basis[j])
                + v(-basis[i] - basis[j])
            ) / (4 * eps * eps)
    np.testing.assert_allclose(hessian, spring.stiffness, rtol=1e-5, atol=1e-3)


def test_a_spring_that_is_not_positive_definite_is_refused() -> None:
    with pytest.raises(ControlError, match="positive definite"):
        SpatialSpring(np.eye(3), -np.eye(3))
    with pytest.raises(ControlError, match="symmetric"):
        SpatialSpring(np.eye(3) + np.triu(np.ones((3, 3)), 1), np.eye(3))
    with pytest.raises(ControlError, match="> 0"):
        SpatialSpring.diagonal(0.0, 1000.0)
