"""The reflected mass of a point of interest, three ways: the arm's kinetic energy, a point mass on
a rigid link, and MuJoCo's answer to an impulse on the simulated Panda."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tankguard.control.errors import ControlError
from tankguard.control.points_of_interest import (
    PointOfInterest,
    anchors,
    panda_points_of_interest,
    poi_motion,
    reflected_mass,
)
from tankguard.control.robot_model import RobotModel
from tankguard.protocol.robot import Q_START
from tankguard.sim_robot.mujoco_panda import build_panda

_POSTURES = (
    np.array(Q_START),
    np.array([0.3, -0.4, -0.2, -2.2, 0.1, 1.9, 0.6]),
    np.array([-0.5, 0.2, 0.4, -1.6, -0.3, 2.4, -0.2]),
)


def _point_jacobian(model: RobotModel, q: np.ndarray, poi: PointOfInterest) -> np.ndarray:
    """The POI's linear Jacobian by pinocchio's frame Jacobian of a frame placed there."""
    pin_model = pin.Model(model.pinocchio_model)
    parent = pin_model.frames[pin_model.getFrameId(poi.frame)]
    placement = parent.placement * pin.SE3(np.eye(3), np.array(poi.offset))
    frame = pin_model.addFrame(
        pin.Frame("poi", parent.parentJoint, 0, placement, pin.FrameType.OP_FRAME)
    )
    data = pin_model.createData()
    pin.computeJointJacobians(pin_model, data, q)
    pin.updateFramePlacements(pin_model, data)
    return np.array(pin.getFrameJacobian(pin_model, data, frame, pin.LOCAL_WORLD_ALIGNED)[:3])


@settings(max_examples=30, deadline=None)
@given(
    posture=st.sampled_from(range(len(_POSTURES))),
    poi=st.sampled_from(range(6)),
    direction=st.tuples(*(st.floats(-1.0, 1.0) for _ in range(3))).filter(
        lambda d: float(np.linalg.norm(d)) > 0.1
    ),
    seed=st.integers(0, 2**16),
)
def test_the_reflected_mass_is_twice_the_least_kinetic_energy_of_a_unit_speed(
    model: RobotModel, posture: int, poi: int, direction: tuple[float, ...], seed: int
) -> None:
    # Of all joint velocities that move the POI at 1 m/s along n, the one of least kinetic
    # energy 1/2 dq^T M dq has exactly 1/2 m_u (Gauss): m_u is what the arm throws into n.
    q = _POSTURES[posture]
    point = panda_points_of_interest((0.0, 0.0, 0.085))[poi]
    n = np.array(direction) / np.linalg.norm(direction)
    J = _point_jacobian(model, q, point)
    M = model.mass(q)
    m_u = reflected_mass(J, M, n)
    least = np.linalg.solve(M, J.T @ n) * m_u
    assert n @ J @ least == pytest.approx(1.0, rel=1e-9)
    assert 0.5 * least @ M @ least == pytest.approx(0.5 * m_u, rel=1e-9)
    # Any other such velocity (plus a motion that does not move the POI along n) costs more.
    rng = np.random.default_rng(seed)
    other = rng.normal(size=7)
    other -= least * (n @ J @ other)
    assert n @ J @ (least + other) == pytest.approx(1.0, rel=1e-9)
    assert 0.5 * (least + other) @ M @ (least + other) >= 0.5 * m_u * (1 - 1e-12)


def _rod(mass: float, length: float) -> pin.Model:
    """One revolute joint about z and a point mass at length along x on a massless link."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), "joint")
    model.appendBodyToJoint(
        joint, pin.Inertia(mass, np.array([length, 0.0, 0.0]), np.zeros((3, 3))), pin.SE3.Identity()
    )
    model.addFrame(pin.Frame("link", joint, 0, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    return model


@pytest.mark.parametrize("radius", [0.25, 0.5, 1.0, 1.5])
def test_a_point_mass_on_a_rigid_link_reflects_m_l2_over_r2(radius: float) -> None:
    # At distance r along a link carrying m at L, tangentially: m_u = I / r^2 = m L^2 / r^2.
    mass, length = 2.0, 1.0
    rod = _rod(mass, length)
    point = PointOfInterest("p", "link", (radius, 0.0, 0.0))
    motion = poi_motion(rod, rod, (point,), np.zeros((1, 1)), np.ones((1, 1)), np.zeros(1))
    assert motion.speed[0, 0] == pytest.approx(radius)
    assert motion.mass[0, 0] == pytest.approx(mass * length**2 / radius**2, rel=1e-12)


def test_a_direction_the_point_cannot_move_in_has_no_reflected_mass() -> None:
    # The rod's tip at q = 0 moves along y only: along x it reflects no mass at all.
    rod = _rod(2.0, 1.0)
    point = anchors(rod, (PointOfInterest("tip", "link", (1.0, 0.0, 0.0)),))[0]
    data = rod.createData()
    pin.computeJointJacobians(rod, data, np.zeros(1))
    joint = np.array(pin.getJointJacobian(rod, data, point.joint, pin.LOCAL_WORLD_ALIGNED))
    joint = joint.reshape(6, 1)
    J = joint[:3] - pin.skew(point.point) @ joint[3:]
    assert reflected_mass(J, np.array([[2.0]]), np.array([0.0, 1.0, 0.0])) == pytest.approx(2.0)
    with pytest.raises(ControlError, match="cannot move along"):
        reflected_mass(J, np.array([[2.0]]), np.array([1.0, 0.0, 0.0]))


def test_a_still_point_has_a_speed_of_zero_and_no_mass(model: RobotModel) -> None:
    pois = panda_points_of_interest()
    bare = model.pinocchio_model
    q = np.array(Q_START)[None, :]
    motion = poi_motion(bare, bare, pois, q, np.zeros((1, 7)), np.zeros(1))
    assert np.all(motion.speed == 0.0)
    assert np.all(np.isnan(motion.mass))


def test_a_held_point_is_present_only_while_the_payload_is_held(model: RobotModel) -> None:
    bare = model.pinocchio_model
    pois = panda_points_of_interest((0.0, 0.0, 0.085))
    q = np.tile(np.array(Q_START), (3, 1))
    motion = poi_motion(bare, bare, pois, q, np.ones((3, 7)), np.array([0.0, 0.49, 0.5]))
    assert motion.names[-1] == "peg_tip"
    assert motion.present[:, -1].tolist() == [False, False, True]
    assert motion.present[:, :-1].all()


def test_an_unknown_frame_is_named(model: RobotModel) -> None:
    with pytest.raises(ControlError, match="no frame 'panda_link9'"):
        anchors(model.pinocchio_model, (PointOfInterest("x", "panda_link9"),))


@pytest.mark.parametrize("posture", range(len(_POSTURES)))
@pytest.mark.parametrize("poi", ["elbow", "forearm", "wrist", "flange"])
def test_mujoco_answers_an_impulse_at_the_point_with_the_reflected_mass(
    model: RobotModel, posture: int, poi: str
) -> None:
    # A short push F along n at the POI on the simulated arm (MuJoCo's plant, the same URDF)
    # changes the POI's speed along n by F dt / m_u, whatever else moves: the collision's
    # impulse response. Gravity and the rest cancel between a step with and one without it.
    panda = build_panda(floor=False)
    mj, ids = panda.model, panda.ids
    q = _POSTURES[posture]
    point = next(p for p in panda_points_of_interest() if p.name == poi)
    n = np.array([0.6, -0.48, 0.64])
    J = _point_jacobian(model, q, point)
    expected = reflected_mass(J, model.mass(q), n)
    velocities = []
    for force in (0.0, 20.0):
        data = panda.new_data()
        data.qpos[ids.arm_qpos : ids.arm_qpos + 7] = q
        mujoco.mj_forward(mj, data)
        body = mj.body(point.frame).id
        position = data.xpos[body] + data.xmat[body].reshape(3, 3) @ np.array(point.offset)
        jacobian = np.zeros((3, mj.nv))
        mujoco.mj_jac(mj, data, jacobian, None, position, body)
        mujoco.mj_applyFT(mj, data, force * n, np.zeros(3), position, body, data.qfrc_applied)
        mujoco.mj_step(mj, data)
        velocities.append(jacobian @ data.qvel)
    dv = float(n @ (velocities[1] - velocities[0]))
    measured = 20.0 * mj.opt.timestep / dv
    # The fingers are free dofs in MuJoCo (30 g on slides) and locked in pinocchio.
    assert measured == pytest.approx(expected, rel=0.02)
