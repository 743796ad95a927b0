"""The MuJoCo Panda against pinocchio on the same URDF, and the model's scene and hand."""

from __future__ import annotations

from typing import Any

import mujoco  # type: ignore[import-untyped]
import numpy as np
import pinocchio as pin
import pytest

from tankguard.protocol.description import panda_urdf_path
from tankguard.protocol.environment import PegInHole
from tankguard.protocol.messages import TorqueCommand
from tankguard.protocol.robot import HAND_MAX_WIDTH, Q_MAX, Q_MIN, Q_START, TAU_MAX, TCP_FRAME
from tankguard.sim_robot.config import DEFAULT_PROFILE, IDEAL_PROFILE, SimConfig
from tankguard.sim_robot.errors import FingerWidthError
from tankguard.sim_robot.internal_model import InternalModel
from tankguard.sim_robot.mujoco_panda import TCP_OFFSET, Table, build_panda
from tankguard.sim_robot.robot import SimRobot

# MuJoCo and pinocchio run the same rigid-body algorithms on the same numbers: they agree to
# rounding (~1e-14 measured); 1e-9 leaves room for other BLAS builds without hiding a wrong
# inertia (the smallest URDF inertia entries are ~1e-6).
TOLERANCE = 1e-9
N_CONFIGURATIONS = 25


@pytest.fixture(scope="module")
def pinocchio_model() -> Any:
    return pin.buildModelFromUrdf(str(panda_urdf_path()))


def _random_configurations(model: Any) -> np.ndarray:
    rng = np.random.default_rng(20240611)
    return rng.uniform(
        model.lowerPositionLimit, model.upperPositionLimit, (N_CONFIGURATIONS, model.nq)
    )


def test_mass_matrix_and_gravity_equal_pinocchio_all_nine_dofs(pinocchio_model: Any) -> None:
    panda = build_panda(table=None)
    model = panda.model
    data = panda.new_data()
    pdata = pinocchio_model.createData()
    assert model.nv == pinocchio_model.nv == 9
    mass = np.zeros((9, 9))
    gravity = np.zeros(9)
    for q in _random_configurations(pinocchio_model):
        data.qpos[:] = q
        data.qvel[:] = 0.0
        mujoco.mj_forward(model, data)
        mujoco.mj_fullM(model, data, mass)
        mujoco.mj_rne(model, data, 0, gravity)
        expected_mass = pin.crba(pinocchio_model, pdata, q)
        expected_mass = np.triu(expected_mass) + np.triu(expected_mass, 1).T
        expected_gravity = pin.computeGeneralizedGravity(pinocchio_model, pdata, q)
        np.testing.assert_allclose(mass, expected_mass, rtol=0, atol=TOLERANCE)
        np.testing.assert_allclose(gravity, expected_gravity, rtol=0, atol=TOLERANCE)


def test_robot_model_arm_dynamics_and_tcp_equal_pinocchio(pinocchio_model: Any) -> None:
    """The robot's own model: 7x7 M, g, C dq and the TCP pose, fingers fixed at 0.04 each."""
    robot_model = InternalModel(finger_width=0.08)
    pdata = pinocchio_model.createData()
    tcp = pinocchio_model.getFrameId(TCP_FRAME)
    rng = np.random.default_rng(7)
    for q9 in _random_configurations(pinocchio_model):
        q9[7:] = 0.04
        q = q9[:7]
        dq = rng.normal(0.0, 1.0, 7)
        dq9 = np.concatenate((dq, np.zeros(2)))
        mass = pin.crba(pinocchio_model, pdata, q9)
        mass = np.triu(mass) + np.triu(mass, 1).T
        gravity = pin.computeGeneralizedGravity(pinocchio_model, pdata, q9)
        coriolis = pin.nonLinearEffects(pinocchio_model, pdata, q9, dq9) - gravity
        np.testing.assert_allclose(robot_model.mass_matrix(q), mass[:7, :7], atol=TOLERANCE)
        np.testing.assert_allclose(robot_model.gravity_torque(q), gravity[:7], atol=TOLERANCE)
        np.testing.assert_allclose(robot_model.coriolis(q, dq), coriolis[:7], atol=TOLERANCE)
        pin.framesForwardKinematics(pinocchio_model, pdata, q9)
        np.testing.assert_allclose(robot_model.pose(q), pdata.oMf[tcp].homogeneous, atol=TOLERANCE)
        pin.computeJointJacobians(pinocchio_model, pdata, q9)
        jacobian = pin.getFrameJacobian(
            pinocchio_model, pdata, tcp, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        np.testing.assert_allclose(robot_model.zero_jacobian(q), jacobian[:, :7], atol=TOLERANCE)
        # The 1 kHz path gives the same numbers as the helpers.
        robot_model.update(q, dq)
        np.testing.assert_allclose(robot_model.mass, mass[:7, :7], atol=TOLERANCE)
        np.testing.assert_allclose(robot_model.gravity, gravity[:7], atol=TOLERANCE)
        np.testing.assert_allclose(robot_model.bias, gravity[:7] + coriolis[:7], atol=TOLERANCE)
        np.testing.assert_allclose(robot_model.jacobian, jacobian[:, :7], atol=TOLERANCE)


def test_flange_to_tcp_is_frankas_hand_transform() -> None:
    robot_model = InternalModel()
    c = np.cos(-np.pi / 4)
    s = np.sin(-np.pi / 4)
    expected = np.array(
        [[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, TCP_OFFSET], [0, 0, 0, 1]], dtype=float
    )
    np.testing.assert_allclose(robot_model.flange_t_tcp, expected, atol=1e-12)
    assert robot_model.hand_mass == pytest.approx(0.73 + 2 * 0.015)


@pytest.mark.parametrize("world", [None, PegInHole()], ids=["bare", "world"])
def test_actuation_is_exact_and_self_collision_is_off(world: PegInHole | None) -> None:
    """Also with the peg-in-hole world: all of it is environment the robot can touch."""
    panda = build_panda(table=Table(), world=world)
    model = panda.model
    ids = panda.ids
    arm = slice(ids.arm_actuator, ids.arm_actuator + 7)
    assert (model.actuator_gear[arm, 0] == 1.0).all()
    assert not model.actuator_ctrllimited[arm].any()
    assert not model.actuator_forcelimited[arm].any()
    assert (model.dof_damping[:7] == 0).all()
    assert (model.dof_frictionloss[:7] == 0).all()
    assert (model.dof_armature[:7] == 0).all()
    assert model.opt.timestep == pytest.approx(1e-3)
    robot = ids.robot_body_mask[model.geom_bodyid]
    contype = model.geom_contype
    conaffinity = model.geom_conaffinity
    # No robot geom pair can collide; every robot geom can collide with every scene geom.
    for i in np.flatnonzero(robot):
        for j in np.flatnonzero(robot):
            assert not (contype[i] & conaffinity[j])
            assert not (contype[j] & conaffinity[i])
        for j in np.flatnonzero(~robot):
            assert (contype[i] & conaffinity[j]) or (contype[j] & conaffinity[i])


def test_the_arm_stops_hard_at_the_urdfs_joint_ranges() -> None:
    """Each joint driven into both end stops by a fifth of its torque (no gravity) stops there:
    within 0.5 mrad, where MuJoCo's default soft limit let joints settle up to 17 mrad beyond."""
    panda = build_panda(floor=False)
    model = panda.model
    np.testing.assert_array_equal(model.jnt_range[:7], np.column_stack([Q_MIN, Q_MAX]))
    assert model.jnt_limited[:7].all()
    model.opt.gravity[:] = 0.0
    data = panda.new_data()
    for joint in range(7):
        for side, limit in ((-1.0, Q_MIN[joint]), (1.0, Q_MAX[joint])):
            mujoco.mj_resetData(model, data)
            data.qpos[:7] = Q_START
            data.qpos[joint] = limit - side * 0.05
            data.ctrl[:7] = 0.0
            data.ctrl[joint] = side * TAU_MAX[joint] * 0.2
            mujoco.mj_step(model, data, 1000)
            assert side * (data.qpos[joint] - limit) < 5e-4, (joint, side)


def test_default_scene_does_not_touch_the_robot_at_q_start() -> None:
    # The model exact: under a zero command the arm stays where it is (a panda's drifts).
    robot = SimRobot(SimConfig(mismatch=DEFAULT_PROFILE))
    assert robot.ground_truth().n_contacts == 0
    state = robot.state
    for _ in range(200):
        state = robot.step(TorqueCommand(state.seq, np.zeros(7)))
        assert robot.ground_truth().n_contacts == 0
    np.testing.assert_allclose(robot.plant_q, Q_START, atol=2e-3)


def test_finger_width_servo_and_validation() -> None:
    robot = SimRobot(SimConfig(mismatch=IDEAL_PROFILE))
    assert robot.finger_width == pytest.approx(HAND_MAX_WIDTH)
    robot.set_finger_width(0.02)
    state = robot.state
    for _ in range(500):
        state = robot.step(TorqueCommand(state.seq, np.zeros(7)))
    assert robot.finger_width == pytest.approx(0.02, abs=2e-4)
    # The fingers stay symmetric (the URDF's mimic as an equality).
    left, right = robot.plant_fingers
    assert left == pytest.approx(right, abs=1e-5)
    with pytest.raises(FingerWidthError, match=r"\[0, 0.08\]"):
        robot.set_finger_width(0.09)
    with pytest.raises(FingerWidthError):
        robot.set_finger_width(float("nan"))
