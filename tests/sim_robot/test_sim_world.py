"""The peg-in-hole world in the plant: geometry, the spring, grasping the peg, inserting it.

Real physics, seeded. The arm is placed at the grasp pose by SimConfig.q_init (a numeric IK on
the sim's own InternalModel) and moved by a test-only Cartesian impedance on that model (the robot
adds gravity): a joint-space PD would let the spring's 52 N push the TCP sideways by
millimetres, into the hole's walls, with a 0.5 mm clearance.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass

import mujoco  # type: ignore[import-untyped]
import numpy as np
import pytest

from tankguard.protocol.environment import PegInHole
from tankguard.protocol.messages import RobotState, TorqueCommand
from tankguard.protocol.robot import Q_START
from tankguard.sim_robot.config import DEFAULT_PROFILE, SimConfig
from tankguard.sim_robot.gripper import GripperResult, HandMotion
from tankguard.sim_robot.internal_model import InternalModel
from tankguard.sim_robot.mujoco_panda import Table, build_panda
from tankguard.sim_robot.robot import SimRobot
from tankguard.sim_robot.world import BLOCK_WALL_NAMES, PLATE_BODY_NAME, PLATE_THICKNESS
from tankguard.sim_robot.world_truth import WorldProbe, WorldTruth

WORLD = PegInHole()
QUIET = {  # the robot's reflex would stop every press: thresholds no test reaches
    "lower_torque_thresholds": (500.0,) * 7,
    "upper_torque_thresholds": (500.0,) * 7,
    "lower_force_thresholds": (500.0,) * 6,
    "upper_force_thresholds": (500.0,) * 6,
    # The world's physics, not the arm's: the model exact, so that the test's own controller
    # puts the peg where it means to.
    "mismatch": DEFAULT_PROFILE,
}
R_DOWN = np.diag([1.0, -1.0, -1.0])  # the TCP's orientation at Q_START: z down, x forward
PEG_TOP = WORLD.peg_base[2] + WORLD.peg_length
GRASP_TCP = np.array([*WORLD.stand_xy, PEG_TOP - 0.015])  # pads 15 mm below the peg's top
TCP_OVER_BASE = GRASP_TCP[2] - WORLD.peg_base[2]  # TCP height above the held peg's bottom
GRASP_FORCE = 60.0  # [N]
PUSH_LIMIT = 60.0  # [N] the descent stops pushing beyond this (10 mm of spring need 52.4 N)
K_SPRING = WORLD.spring_stiffness
PEG_WEIGHT = WORLD.peg_mass * 9.81  # [N]


# ---------------------------------------------------------------- test-only arm control


def _orientation_error(rotation: np.ndarray, desired: np.ndarray) -> np.ndarray:
    return 0.5 * sum(np.cross(rotation[:, i], desired[:, i]) for i in range(3))


def _ik(model: InternalModel, position: np.ndarray, q0: np.ndarray = Q_START) -> np.ndarray:
    """q with the TCP at position, pointing down; damped least squares, pulled to Q_START."""
    q = np.array(q0, dtype=float)
    for iteration in range(200):
        pose = model.pose(q)
        error = np.concatenate((position - pose[:3, 3], _orientation_error(pose[:3, :3], R_DOWN)))
        if np.linalg.norm(error) < 1e-10:
            return q
        jacobian = model.zero_jacobian(q)
        pinv = jacobian.T @ np.linalg.inv(jacobian @ jacobian.T + 1e-9 * np.eye(6))
        # The null-space pull picks the elbow; the last iterations converge without it.
        pull = 0.1 * (Q_START - q) if iteration < 100 else np.zeros(7)
        q = q + pinv @ error + (np.eye(7) - pinv @ jacobian) @ pull
    raise AssertionError(f"IK did not converge to {position}")


KX = np.array([4000.0, 4000.0, 4000.0, 150.0, 150.0, 150.0])  # [N/m], [N m/rad]
DX = np.array([120.0, 120.0, 120.0, 6.0, 6.0, 6.0])  # [N s/m], [N m s/rad]


class Impedance:
    """tau = J^T (K e - D v) + a null-space pull to the initial q, on the robot's own model."""

    def __init__(self, robot: SimRobot) -> None:
        self.robot = robot
        self.q_rest = robot.state.q.copy()

    def __call__(self, state: RobotState, target: np.ndarray) -> np.ndarray:
        model = self.robot.model
        jacobian = model.jacobian
        rotation = model.tcp_rotation_flat.reshape(3, 3)
        error = np.concatenate((target - model.tcp_position, _orientation_error(rotation, R_DOWN)))
        wrench = KX * error - DX * (jacobian @ state.dq)
        null = np.eye(7) - np.linalg.pinv(jacobian) @ jacobian
        tau: np.ndarray = jacobian.T @ wrench + null @ (
            20.0 * (self.q_rest - state.q) - 2.0 * state.dq
        )
        return tau


def _move(
    robot: SimRobot,
    control: Impedance,
    start: np.ndarray,
    goal: np.ndarray,
    speed: float = 0.08,
    hold: int = 300,
    stop: Callable[[], bool] | None = None,
) -> np.ndarray:
    """The TCP target along a straight line at speed [m/s], then held; returns the last target."""
    ticks = max(1, round(float(np.linalg.norm(goal - start)) / speed * 1000))
    target = start
    state = robot.state
    for tick in range(1, ticks + hold + 1):
        target = start + (goal - start) * min(1.0, tick / ticks)
        state = robot.step(TorqueCommand(state.seq, control(state, target)))
        if stop is not None and stop():
            break
    return target


def _grasping_robot() -> tuple[SimRobot, Impedance, GripperResult]:
    q_grasp = _ik(InternalModel(), GRASP_TCP)
    robot = SimRobot(SimConfig(seed=7, world=WORLD, q_init=tuple(q_grasp), **QUIET))  # type: ignore[arg-type]
    control = Impedance(robot)
    robot.gripper.start_grasp(2 * WORLD.peg_radius, 0.1, GRASP_FORCE)
    state = robot.state
    while (result := robot.gripper.poll()) is None:
        state = robot.step(TorqueCommand(state.seq, control(state, GRASP_TCP)))
    return robot, control, result


def _bottom(truth: WorldTruth) -> np.ndarray:
    """The peg's bottom centre [m]."""
    w, x, y, z = truth.peg_quaternion
    axis = np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])
    bottom: np.ndarray = truth.peg_position - axis * WORLD.peg_length / 2
    return bottom


@dataclass
class Insertion:
    """A peg picked from the stand and pressed into the hole, off the axis by offset."""

    robot: SimRobot
    control: Impedance
    grasp: GripperResult
    above: WorldTruth  # held over the hole, before the descent
    end: WorldTruth  # where the descent stopped
    push: float  # the true force on the hand when it stopped [N]
    target: np.ndarray  # the TCP target there


def _insert(offset: float) -> Insertion:
    robot, control, grasp = _grasping_robot()
    assert grasp.success
    lifted = GRASP_TCP + np.array([0.0, 0.0, 0.06])
    _move(robot, control, GRASP_TCP, lifted)
    hole = np.array(WORLD.hole_top)
    above = hole + np.array([offset, 0.0, 0.01 + TCP_OVER_BASE])
    _move(robot, control, lifted, above)
    # Where the fingers hold the peg is the truth's business: centre the peg itself (TCP frame
    # x is the base's x, its y the base's -y at this orientation).
    held = robot.world_truth().peg_in_tcp
    above = above - np.array([held[0], -held[1], 0.0])
    target = _move(robot, control, above, above, hold=300)
    before = robot.world_truth()

    def pushed() -> bool:
        return bool(
            robot.world_truth().spring_compression >= 0.010
            or robot.ground_truth().f_ext_tcp[2] > PUSH_LIMIT
        )

    target = _move(robot, control, above, above - np.array([0.0, 0.0, 0.1]), 0.02, 0, pushed)
    return Insertion(
        robot,
        control,
        grasp,
        before,
        robot.world_truth(),
        float(robot.ground_truth().f_ext_tcp[2]),
        target,
    )


@pytest.fixture(scope="module")
def centred() -> Insertion:
    return _insert(0.0)


# ---------------------------------------------------------------- the scene


def test_the_scene_is_built_as_the_world_says() -> None:
    panda = build_panda(table=Table(height=WORLD.table_height), world=WORLD)
    model = panda.model
    half = WORLD.peg_radius + WORLD.hole_clearance
    cx, cy = WORLD.block_xy
    inner = []
    for name in BLOCK_WALL_NAMES:
        geom = model.geom(name)
        low = geom.pos - geom.size
        high = geom.pos + geom.size
        assert low[2] == pytest.approx(WORLD.table_height)
        assert high[2] == pytest.approx(WORLD.hole_top[2])
        inner.append((low, high))
    # x-, x+, y-, y+: each wall's inner face is half a hole width from the block's centre.
    assert inner[0][1][0] == pytest.approx(cx - half)
    assert inner[1][0][0] == pytest.approx(cx + half)
    assert inner[2][1][1] == pytest.approx(cy - half)
    assert inner[3][0][1] == pytest.approx(cy + half)
    assert model.geom("peg").size[:2] == pytest.approx([WORLD.peg_radius, WORLD.peg_length / 2])
    data = panda.new_data()
    mujoco.mj_forward(model, data)
    plate = data.xpos[model.body(PLATE_BODY_NAME).id]
    assert plate[2] + PLATE_THICKNESS / 2 == pytest.approx(WORLD.plate_rest[2])
    truth = WorldProbe(panda, data).measure(0)
    np.testing.assert_allclose(_bottom(truth), WORLD.peg_base, atol=1e-12)
    assert truth.spring_compression == 0.0


def test_the_peg_stands_still_on_the_stand_for_two_seconds() -> None:
    robot = SimRobot(SimConfig(seed=3, world=WORLD))
    start = robot.world_truth()
    assert start.time == 0
    state = robot.state
    for _ in range(2000):
        state = robot.step(TorqueCommand(state.seq, np.zeros(7)))
    truth = robot.world_truth()
    assert truth.seq == state.seq == 2000
    # Settled into its contacts by a few micrometres, then still.
    np.testing.assert_allclose(truth.peg_position, start.peg_position, atol=1e-5)
    np.testing.assert_allclose(truth.peg_quaternion, [1.0, 0.0, 0.0, 0.0], atol=1e-6)
    assert abs(truth.spring_compression) < 1e-9
    assert robot.ground_truth().n_contacts == 0  # the arm at Q_START touches nothing


@pytest.mark.parametrize(("force", "energy"), [(52.4, 0.262), (30.0, 0.0859)])
def test_the_spring_plate_compresses_by_f_over_k(force: float, energy: float) -> None:
    """52.4 N on the plate: 10 mm and 0.262 J (Table II); any force F: F / k."""
    panda = build_panda(table=Table(height=WORLD.table_height), world=WORLD)
    data = panda.new_data()
    probe = WorldProbe(panda, data)
    plate = panda.model.body(PLATE_BODY_NAME).id
    data.xfrc_applied[plate, 2] = -force
    for _ in range(1500):
        mujoco.mj_step(panda.model, data)
    truth = probe.measure(1500)
    assert truth.spring_compression == pytest.approx(force / K_SPRING, rel=0.05)
    assert truth.spring_energy == pytest.approx(energy, rel=0.1)
    # Released, it returns to rest; overloaded, the joint range stops it at its travel.
    data.xfrc_applied[plate, 2] = 0.0
    for _ in range(1500):
        mujoco.mj_step(panda.model, data)
    assert abs(probe.measure(3000).spring_compression) < 1e-4
    data.xfrc_applied[plate, 2] = -300.0
    for _ in range(1500):
        mujoco.mj_step(panda.model, data)
    assert probe.measure(4500).spring_compression == pytest.approx(WORLD.spring_travel, abs=5e-4)


# ---------------------------------------------------------------- grasping the peg


def test_a_grasp_on_the_peg_reports_its_width_and_holds_it() -> None:
    robot, control, result = _grasping_robot()
    assert result == GripperResult(HandMotion.GRASP, True, "")
    gripper = robot.gripper
    assert gripper.width == pytest.approx(2 * WORLD.peg_radius, abs=1e-3)
    assert gripper.is_grasped
    assert robot.gripper.state(robot.state.time).is_grasped
    # The peg is between the pads: centred on the TCP's axis, its top 15 mm above the TCP.
    held = robot.world_truth().peg_in_tcp
    np.testing.assert_allclose(held[:2], [0.0, 0.0], atol=5e-4)
    assert held[2] == pytest.approx(-(0.015 - WORLD.peg_length / 2), abs=5e-4)
    _move(robot, control, GRASP_TCP, GRASP_TCP + np.array([0.0, 0.0, 0.06]))
    lifted = robot.world_truth()
    assert _bottom(lifted)[2] > WORLD.peg_base[2] + 0.05  # it left the stand
    np.testing.assert_allclose(lifted.peg_in_tcp, held, atol=2e-4)
    assert gripper.is_grasped
    # Opening releases it: the grasp no longer holds inside its bounds.
    gripper.start_move(0.08, 0.1)
    assert not gripper.is_grasped


def test_a_grasp_with_the_wrong_width_fails_and_lets_go() -> None:
    q_grasp = _ik(InternalModel(), GRASP_TCP)
    robot = SimRobot(SimConfig(seed=8, world=WORLD, q_init=tuple(q_grasp), **QUIET))  # type: ignore[arg-type]
    control = Impedance(robot)
    robot.gripper.start_grasp(0.04, 0.1, GRASP_FORCE, 0.005, 0.005)
    state = robot.state
    while (result := robot.gripper.poll()) is None:
        state = robot.step(TorqueCommand(state.seq, control(state, GRASP_TCP)))
    assert not result.success
    assert "stopped at 0.019" in result.error
    assert "outside [0.0350, 0.0450] m" in result.error
    assert not robot.gripper.is_grasped


def test_a_move_onto_the_peg_is_blocked_and_does_not_keep_squeezing() -> None:
    q_grasp = _ik(InternalModel(), GRASP_TCP)
    robot = SimRobot(SimConfig(seed=9, world=WORLD, q_init=tuple(q_grasp), **QUIET))  # type: ignore[arg-type]
    control = Impedance(robot)
    robot.gripper.start_move(0.0, 0.05)
    state = robot.state
    while (result := robot.gripper.poll()) is None:
        state = robot.step(TorqueCommand(state.seq, control(state, GRASP_TCP)))
    assert result.action is HandMotion.MOVE
    assert not result.success
    assert re.fullmatch(
        r"the fingers were blocked at 0\.0(19|20)\d m \(target 0\.0000 m\)", result.error
    )
    assert not robot.gripper.is_grasped
    # The hand holds where it was blocked, without force: lifting the arm leaves the peg behind.
    _move(robot, control, GRASP_TCP, GRASP_TCP + np.array([0.0, 0.0, 0.03]))
    truth = robot.world_truth()
    np.testing.assert_allclose(_bottom(truth), WORLD.peg_base, atol=5e-4)


# ---------------------------------------------------------------- inserting it


@pytest.mark.slow
def test_a_centred_insertion_reaches_the_plate_and_compresses_it_10_mm(
    centred: Insertion,
) -> None:
    end = centred.end
    assert end.spring_compression == pytest.approx(0.010, abs=2e-4)
    assert end.spring_energy == pytest.approx(0.262, rel=0.05)
    assert _bottom(end)[2] == pytest.approx(WORLD.plate_rest[2] - 0.010, abs=5e-4)
    # The hand carries the spring's force less the peg's weight.
    assert centred.push == pytest.approx(K_SPRING * end.spring_compression - PEG_WEIGHT, abs=1.5)
    assert centred.robot.gripper.is_grasped


@pytest.mark.slow
def test_the_held_peg_pressed_onto_the_spring_slips_less_than_a_millimetre(
    centred: Insertion,
) -> None:
    slip = np.linalg.norm(centred.end.peg_in_tcp - centred.above.peg_in_tcp)
    assert slip < 1e-3


@pytest.mark.slow
def test_a_sloppy_insertion_3_mm_off_the_axis_jams_on_the_rim() -> None:
    sloppy = _insert(0.003)
    assert sloppy.push > PUSH_LIMIT  # pushed as hard as allowed ...
    robot = sloppy.robot
    state = robot.state
    for _ in range(1000):  # ... and held there for a second
        state = robot.step(TorqueCommand(state.seq, sloppy.control(state, sloppy.target)))
        assert robot.world_truth().spring_compression < 1e-6  # never touching the plate
    assert robot.ground_truth().f_ext_tcp[2] > PUSH_LIMIT - 5.0
    bottom = _bottom(robot.world_truth())
    assert bottom[2] == pytest.approx(WORLD.hole_top[2], abs=5e-4)  # it sits on the block
    # The eccentric push leans the hand and the peg a little towards the hole, where static
    # friction at the rim holds them: the peg still overlaps the rim by millimetres.
    assert bottom[0] - WORLD.block_xy[0] > WORLD.hole_clearance + 1e-3
    assert robot.gripper.is_grasped


@pytest.mark.slow
def test_the_walls_hold_the_inserted_peg_against_a_sideways_push(centred: Insertion) -> None:
    robot = centred.robot
    hole = np.array(WORLD.hole_top)
    for direction in (np.array([1.0, 0.0, 0.0]), np.array([0.0, -1.0, 0.0])):
        # The TCP's target 5 mm sideways: the arm's 4000 N/m would push 20 N into the wall.
        pushed = centred.target + 0.005 * direction
        _move(robot, centred.control, centred.target, pushed, 0.02)
        truth = robot.world_truth()
        assert float(robot.ground_truth().f_ext_tcp @ direction) < -10.0  # the wall pushes back
        assert float((robot.model.tcp_position - centred.target) @ direction) < 1.5e-3
        for point in (_bottom(truth), truth.peg_position):
            offset = float(np.linalg.norm(point[:2] - hole[:2]))
            assert offset < WORLD.hole_clearance + 3e-4, (direction, point)
        assert robot.gripper.is_grasped
        _move(robot, centred.control, pushed, centred.target, 0.02)
