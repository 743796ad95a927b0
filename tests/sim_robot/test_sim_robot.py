"""SimRobot: FCI torque-control semantics on real MuJoCo physics, seeded, no mocks."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np
import pytest

from tankguard.protocol import codec
from tankguard.protocol.messages import CollisionBehavior, RobotMode, RobotState, TorqueCommand
from tankguard.protocol.robot import (
    CONTROL_PERIOD_NS,
    DQ_MAX,
    LOST_COMMANDS_LIMIT,
    Q_MAX,
    Q_START,
    TAU_MAX,
)
from tankguard.sim_robot.config import DEFAULT_PROFILE, IDEAL_PROFILE, SimConfig
from tankguard.sim_robot.errors import (
    CollisionBehaviorError,
    CommandRefusedError,
    CommandSizeError,
    NonFiniteCommandError,
    StaleCommandError,
    UnknownBodyError,
)
from tankguard.sim_robot.internal_model import InternalModel
from tankguard.sim_robot.limits import TAU_J_RANGE
from tankguard.sim_robot.mujoco_panda import Table
from tankguard.sim_robot.robot import SimRobot

HOLD_K = np.array([600.0, 600.0, 600.0, 600.0, 250.0, 150.0, 50.0])  # [N m/rad]
HOLD_D = np.array([50.0, 50.0, 50.0, 20.0, 20.0, 20.0, 10.0])  # [N m s/rad]
QUIET = {  # thresholds no test push reaches
    "lower_torque_thresholds": (500.0,) * 7,
    "upper_torque_thresholds": (500.0,) * 7,
    "lower_force_thresholds": (500.0,) * 6,
    "upper_force_thresholds": (500.0,) * 6,
}
ZERO = np.zeros(7)

Controller = Callable[[RobotState], np.ndarray]


def hold(state: RobotState) -> np.ndarray:
    """A user joint PD holding Q_START (the robot adds gravity)."""
    return HOLD_K * (Q_START - state.q) - HOLD_D * state.dq


def zero(state: RobotState) -> np.ndarray:
    return ZERO


def run(robot: SimRobot, ticks: int, controller: Controller = hold) -> RobotState:
    state = robot.state
    for _ in range(ticks):
        state = robot.step(TorqueCommand(state.seq, controller(state)))
    return state


def ideal(**values: object) -> SimRobot:
    return SimRobot(SimConfig(mismatch=IDEAL_PROFILE, **values))  # type: ignore[arg-type]


# ---------------------------------------------------------------- state and torque semantics


def test_first_state_and_fields() -> None:
    robot = SimRobot(SimConfig())
    state = robot.state
    assert state.seq == 0
    assert state.time == 0
    assert state.mode is RobotMode.MOVE
    assert state.control_command_success_rate == 0.0  # no command has arrived yet
    assert not state.current_errors.any()
    state = run(robot, 3)
    assert state.seq == 3
    assert state.time == 3 * CONTROL_PERIOD_NS
    np.testing.assert_array_equal(state.q_d, state.q)
    np.testing.assert_array_equal(state.theta, state.q)
    np.testing.assert_array_equal(state.dtheta, state.dq)
    np.testing.assert_allclose(state.t_world_ee(), robot.model.pose(state.q), atol=1e-12)
    np.testing.assert_allclose(
        state.f_t_ee.reshape(4, 4, order="F"), robot.model.flange_t_tcp, atol=1e-12
    )
    np.testing.assert_array_equal(state.ee_t_k, np.eye(4).reshape(16, order="F"))
    assert state.m_ee == pytest.approx(0.76)
    assert state.m_total == pytest.approx(state.m_ee + state.m_load)
    assert state.control_command_success_rate == 1.0
    decoded = codec.decode(codec.encode(state), RobotState)
    np.testing.assert_array_equal(decoded.tau_ext_hat_filtered, state.tau_ext_hat_filtered)
    assert decoded.seq == state.seq


def test_applied_torque_is_command_plus_the_robots_gravity() -> None:
    """Ideal plant: tau_J of the next tick is exactly tau_J_d + g_model(q) of this one."""
    robot = ideal(rate_limit=False, lowpass_cutoff_hz=None)
    state = robot.state
    command = np.array([1.0, -2.0, 3.0, -4.0, 0.5, -0.5, 0.25])
    gravity = robot.model.gravity_torque(state.q)
    new = robot.step(TorqueCommand(state.seq, command))
    np.testing.assert_array_equal(new.tau_j_d, command)
    np.testing.assert_allclose(new.tau_j, command + gravity, rtol=0, atol=1e-12)


@pytest.mark.parametrize("profile", ["ideal", "default"])
def test_zero_command_holds_the_arm(profile: str) -> None:
    robot = SimRobot(SimConfig.from_mapping({"mismatch": profile, "seed": 5}))
    worst_contact = 0.0
    state = robot.state
    for _ in range(2000):
        state = robot.step(TorqueCommand(state.seq, ZERO))
        worst_contact = max(worst_contact, state.joint_contact.max(), state.cartesian_contact.max())
    drift = np.abs(robot.plant_q - Q_START).max()
    if profile == "ideal":
        assert drift < 1e-12
        assert np.abs(state.tau_ext_hat_filtered).max() < 1e-9
    else:
        assert drift < 2e-3  # [rad] over 2 s: noise through the compensation, no bias
    assert worst_contact == 0.0  # franka_ros thresholds: no contact at rest
    assert state.mode is RobotMode.MOVE


def test_saturation_to_tau_max() -> None:
    robot = ideal(rate_limit=False, lowpass_cutoff_hz=None)
    state = robot.state
    command = np.array([200.0, -200.0, 100.0, -90.0, 50.0, -13.0, 11.0])
    state = robot.step(TorqueCommand(state.seq, command))
    np.testing.assert_array_equal(state.tau_j_d, np.clip(command, -TAU_MAX, TAU_MAX))


@pytest.mark.parametrize("rate_limit", [True, False])
def test_rate_limit_and_its_off_switch(rate_limit: bool) -> None:
    robot = ideal(rate_limit=rate_limit, lowpass_cutoff_hz=None)
    target = np.array([5.0, 5.0, 5.0, 5.0, 2.0, 2.0, -2.0])
    state = robot.state
    for tick in range(1, 8):
        state = robot.step(TorqueCommand(state.seq, target))
        # 1000 N m/s = 1 N m per tick
        expected = np.sign(target) * np.minimum(np.abs(target), tick) if rate_limit else target
        np.testing.assert_allclose(state.tau_j_d, expected, atol=1e-12)


def test_lowpass_filter_default_100_hz() -> None:
    robot = ideal(rate_limit=False)  # lowpass_cutoff_hz defaults to 100
    state = robot.step(TorqueCommand(0, np.full(7, 1.0)))
    wdt = 2 * math.pi * 100 * 1e-3
    np.testing.assert_allclose(state.tau_j_d, np.full(7, wdt / (wdt + 1)))


# ---------------------------------------------------------------- refused commands


def _moving_robot() -> tuple[SimRobot, RobotState]:
    """An arm swinging joint 1 (up to ~1 rad/s, inside DQ_MAX) under a user PD."""
    robot = ideal()
    target = Q_START + np.array([0.1, 0, 0, 0, 0, 0, 0])
    state = run(robot, 150, lambda s: HOLD_K * (target - s.q) - HOLD_D * s.dq)
    assert np.abs(robot.plant_dq).max() > 0.2
    return robot, state


@pytest.mark.parametrize(
    ("tau_d", "error"),
    [
        (np.array([0.0, 0.0, math.nan, 0.0, 0.0, 0.0, 0.0]), NonFiniteCommandError),
        (np.array([math.inf, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]), NonFiniteCommandError),
        (np.zeros(6), CommandSizeError),
        (np.zeros(8), CommandSizeError),
    ],
)
def test_bad_command_is_refused_with_a_safe_stop(
    tau_d: np.ndarray, error: type[CommandRefusedError]
) -> None:
    robot, state = _moving_robot()
    with pytest.raises(error) as info:
        robot.step(TorqueCommand(state.seq, tau_d))
    # The tick advanced anyway, and the error carries the state it produced.
    assert robot.state.seq == state.seq + 1
    assert info.value.state is robot.state
    assert info.value.seq == state.seq
    assert robot.state.mode is RobotMode.IDLE
    # Commands are no longer applied: the robot brakes and holds where it stopped.
    push = np.full(7, 3.0)
    state = run(robot, 200, lambda s: push)
    assert np.abs(robot.plant_dq).max() < 5e-3
    np.testing.assert_array_equal(state.tau_j_d, ZERO)
    stopped = robot.plant_q
    state = run(robot, 300, lambda s: push)
    assert np.abs(robot.plant_q - stopped).max() < 1e-3
    assert state.mode is RobotMode.IDLE
    # Recovery resumes torque control: the same command now acts.
    robot.automatic_error_recovery()
    assert robot.state.robot_mode == RobotMode.MOVE
    state = run(robot, 5, lambda s: push)
    assert state.mode is RobotMode.MOVE
    assert (state.tau_j_d > 0).all()


def test_step_checked_never_raises_and_keeps_time_running() -> None:
    robot = ideal()
    result = robot.step_checked(TorqueCommand(0, np.array([math.nan] * 7)))
    assert isinstance(result.error, NonFiniteCommandError)
    assert result.state is robot.state
    assert result.state.seq == 1
    for _ in range(5):
        result = robot.step_checked(None)
        assert result.error is None
    assert robot.state.seq == 6


def test_stale_seq_is_refused_and_treated_as_lost() -> None:
    robot = ideal(lowpass_cutoff_hz=None)
    state = robot.step(TorqueCommand(0, np.full(7, 0.5)))
    for stale in (state.seq - 1, state.seq + 3):
        with pytest.raises(StaleCommandError, match=f"current state is seq {robot.state.seq}"):
            robot.step(TorqueCommand(stale, np.full(7, -5.0)))
        assert robot.state.mode is RobotMode.MOVE
        np.testing.assert_array_equal(robot.state.tau_j_d, np.full(7, 0.5))  # held
    assert robot.state.seq == 3
    assert robot.state.control_command_success_rate == pytest.approx(1 / 3)


# ---------------------------------------------------------------- lost packets


def test_nineteen_lost_packets_are_extrapolated_twenty_abort() -> None:
    robot = ideal(lowpass_cutoff_hz=None)
    command = np.full(7, 0.1)  # 0.5 N m would spin the wrist past DQ_MAX within the 40 ticks
    state = robot.step(TorqueCommand(0, command))
    for _ in range(LOST_COMMANDS_LIMIT - 1):
        state = robot.step(None)
        assert state.mode is RobotMode.MOVE
        np.testing.assert_array_equal(state.tau_j_d, command)
    assert not state.current_errors.any()
    state = robot.step(TorqueCommand(state.seq, command))
    for lost in range(1, LOST_COMMANDS_LIMIT + 1):
        state = robot.step(None)
        if lost < LOST_COMMANDS_LIMIT:
            assert state.mode is RobotMode.MOVE
    assert state.mode is RobotMode.REFLEX
    assert state.current_errors.active() == ("communication_constraints_violation",)
    assert state.last_motion_errors.communication_constraints_violation
    robot.automatic_error_recovery()
    assert not robot.state.current_errors.any()
    assert robot.state.last_motion_errors.communication_constraints_violation
    state = run(robot, 10, zero)
    assert state.mode is RobotMode.MOVE


def test_a_lost_controller_is_a_reflex_at_once_and_the_arm_stops_and_holds() -> None:
    robot, state = _moving_robot()
    robot.end_motion(lost=True)
    # The current tick shows it, before any further step.
    assert robot.state.seq == state.seq
    assert robot.state.mode is RobotMode.REFLEX
    assert robot.state.current_errors.active() == ("communication_constraints_violation",)
    push = np.full(7, 3.0)
    state = run(robot, 300, lambda s: push)  # nobody's commands act now
    assert np.abs(robot.plant_dq).max() < 5e-3
    assert state.mode is RobotMode.REFLEX
    robot.begin_motion()  # a new holder: the reflex stays until it recovers
    assert robot.state.mode is RobotMode.REFLEX
    robot.automatic_error_recovery()
    assert run(robot, 3, zero).mode is RobotMode.MOVE


def test_a_released_robot_stops_safely_and_a_new_holder_starts_afresh() -> None:
    robot, state = _moving_robot()
    robot.end_motion(lost=False)
    assert robot.state.mode is RobotMode.IDLE
    assert not robot.state.current_errors.any()
    state = run(robot, 300, lambda s: np.full(7, 3.0))
    assert np.abs(robot.plant_dq).max() < 5e-3
    robot.end_motion(lost=True)  # no motion runs: nothing to abort
    assert robot.state.mode is RobotMode.IDLE
    robot.begin_motion()
    assert robot.state.mode is RobotMode.MOVE
    assert robot.state.control_command_success_rate == 0.0
    state = run(robot, 5, lambda s: np.full(7, 0.1))
    assert state.mode is RobotMode.MOVE
    assert (state.tau_j_d > 0).all()


def test_success_rate_over_the_last_hundred() -> None:
    robot = ideal()
    state = robot.state
    for tick in range(250):
        lost = tick % 10 == 9 if tick < 150 else tick % 4 == 3
        state = robot.step(None if lost else TorqueCommand(state.seq, ZERO))
        if tick == 49:
            assert state.control_command_success_rate == pytest.approx(45 / 50)
        if tick == 149:
            assert state.control_command_success_rate == pytest.approx(0.9)
    assert state.control_command_success_rate == pytest.approx(0.75)


# ---------------------------------------------------------------- external torque estimate


def test_estimate_is_zero_at_rest_and_tracks_an_applied_wrench_ideal() -> None:
    robot = ideal(**QUIET)
    state = run(robot, 100)
    assert np.abs(state.tau_ext_hat_filtered).max() < 1e-9
    assert np.abs(robot.ground_truth().tau_ext).max() == 0.0
    force = np.array([10.0, 0.0, -15.0])
    robot.apply_external_wrench("panda_hand", [*force, 0.0, 0.0, 0.5])
    state = run(robot, 400)
    truth = robot.ground_truth()
    assert np.abs(truth.tau_ext).max() > 5.0
    np.testing.assert_allclose(state.tau_ext_hat_filtered, truth.tau_ext, atol=1e-3)
    np.testing.assert_allclose(state.o_f_ext_hat_k[:3], force, atol=0.05)
    np.testing.assert_allclose(truth.f_ext_tcp, force)
    rotation = state.t_world_ee()[:3, :3]
    np.testing.assert_allclose(state.k_f_ext_hat_k[:3], rotation.T @ state.o_f_ext_hat_k[:3])
    np.testing.assert_allclose(state.k_f_ext_hat_k[3:], rotation.T @ state.o_f_ext_hat_k[3:])
    robot.clear_external_wrenches()
    state = run(robot, 400)
    assert np.abs(state.tau_ext_hat_filtered).max() < 1e-3


def test_estimate_tracks_a_push_on_the_elbow_with_default_mismatch() -> None:
    robot = SimRobot(SimConfig(seed=11, mismatch=DEFAULT_PROFILE, **QUIET))  # type: ignore[arg-type]
    state = run(robot, 200)
    assert np.abs(state.tau_ext_hat_filtered).max() < 0.5
    robot.apply_external_wrench("panda_link4", [0.0, 40.0, 0.0, 0.0, 0.0, 0.0])
    state = run(robot, 400)
    truth = robot.ground_truth()
    assert np.abs(truth.tau_ext).max() > 5.0
    np.testing.assert_allclose(state.tau_ext_hat_filtered, truth.tau_ext, atol=0.4)
    assert truth.f_ext_tcp.tolist() == [0.0, 0.0, 0.0]  # not on the hand


# ---------------------------------------------------------------- limits


def run_until_reflex(robot: SimRobot, ticks: int, controller: Controller) -> RobotState:
    state = robot.state
    for _ in range(ticks):
        state = robot.step(TorqueCommand(state.seq, controller(state)))
        if state.mode is RobotMode.REFLEX:
            break
    return state


def test_a_joint_stops_at_its_limit_with_a_reflex_until_recovery() -> None:
    start = Q_START.copy()
    start[6] = 2.7
    robot = ideal(q_init=tuple(start), **QUIET)

    def towards(target: float) -> Controller:
        # Joint 7 slowly (< 1 rad/s) towards target, the others held.
        return lambda s: np.r_[hold(s)[:6], 5.0 * (target - s.q[6]) - 2.0 * s.dq[6]]

    past = towards(float(Q_MAX[6]) + 0.3)
    state = run_until_reflex(robot, 2000, past)
    assert state.mode is RobotMode.REFLEX
    assert state.current_errors.active() == ("joint_position_limits_violation",)
    assert state.last_motion_errors.joint_position_limits_violation
    # Stopped at the limit: the plant's hard end stop, then the robot's hold.
    state = run(robot, 500, past)
    assert abs(robot.plant_q[6] - Q_MAX[6]) < 2e-3
    assert state.mode is RobotMode.REFLEX
    robot.automatic_error_recovery()
    assert robot.state.mode is RobotMode.MOVE
    assert not robot.state.current_errors.any()
    assert robot.state.last_motion_errors.joint_position_limits_violation
    # Still at the stop after the recovery: driving the joint away is allowed ...
    state = run(robot, 500, towards(2.7))
    assert state.mode is RobotMode.MOVE
    assert not state.current_errors.any()
    assert robot.plant_q[6] < Q_MAX[6] - 0.1
    # ... and back past the limit trips again.
    state = run_until_reflex(robot, 2000, past)
    assert state.current_errors.active() == ("joint_position_limits_violation",)
    assert abs(robot.plant_q[6] - Q_MAX[6]) < 2e-2


def test_a_joint_faster_than_dq_max_trips_the_velocity_reflex() -> None:
    robot = ideal(**QUIET)

    def spin(state: RobotState) -> np.ndarray:
        return np.r_[hold(state)[:6], 12.0]  # the wrist's full torque

    state = run_until_reflex(robot, 200, spin)
    assert state.current_errors.active() == ("joint_velocity_violation",)
    assert abs(state.dq[6]) > DQ_MAX[6]
    assert state.last_motion_errors.joint_velocity_violation
    state = run(robot, 500, spin)  # braked: commands are not applied
    assert np.abs(robot.plant_dq).max() < 0.01
    robot.automatic_error_recovery()
    state = run(robot, 200)
    assert state.mode is RobotMode.MOVE
    assert not state.current_errors.any()


def test_a_tau_j_beyond_its_range_trips_a_reflex() -> None:
    # Joint 6 at 0: the hand's gravity loads it -1.7 N m, which the robot adds to the command.
    start = Q_START.copy()
    start[5] = 0.0
    robot = ideal(q_init=tuple(start), rate_limit=False, lowpass_cutoff_hz=None, **QUIET)
    command = np.r_[hold(robot.state)[:5], -TAU_MAX[5], 0.0]
    state = robot.step(TorqueCommand(0, command))
    assert abs(state.tau_j[5]) > TAU_J_RANGE[5] > TAU_MAX[5]
    assert state.mode is RobotMode.REFLEX
    assert state.current_errors.active() == ("tau_j_range_violation",)
    run(robot, 300, zero)  # the brake stops the wrist 17 mrad short of joint 6's lower limit
    robot.automatic_error_recovery()
    state = run(robot, 300, zero)
    assert state.mode is RobotMode.MOVE
    assert not state.current_errors.any()


# ---------------------------------------------------------------- contact and collision


def test_threshold_collision_latches_a_reflex_until_recovery() -> None:
    # franka_ros torque thresholds; Cartesian ones out of the way (tested separately).
    robot = SimRobot(
        SimConfig(seed=2, lower_force_thresholds=(500.0,) * 6, upper_force_thresholds=(500.0,) * 6)
    )
    state = run(robot, 200)
    assert not state.joint_contact.any()
    robot.apply_external_wrench("panda_hand", [0.0, 0.0, -80.0, 0.0, 0.0, 0.0])
    for _ in range(100):
        state = robot.step(TorqueCommand(state.seq, hold(state)))
        if state.mode is RobotMode.REFLEX:
            break
    assert state.mode is RobotMode.REFLEX
    assert state.joint_collision[3] == 1.0  # joint 4 carries the most, ~36 N m > 18 N m
    assert state.current_errors.active() == ("joint_reflex",)
    assert state.last_motion_errors.joint_reflex
    robot.clear_external_wrenches()
    # Commands are not applied in the reflex; the robot stops and holds, flags stay latched.
    push = np.full(7, 4.0)
    state = run(robot, 300, lambda s: push)
    assert np.abs(robot.plant_dq).max() < 0.01
    stopped = robot.plant_q
    state = run(robot, 200, lambda s: push)
    assert np.abs(robot.plant_q - stopped).max() < 1e-3
    assert state.mode is RobotMode.REFLEX
    assert state.joint_collision[3] == 1.0
    assert state.current_errors.joint_reflex
    np.testing.assert_array_equal(state.tau_j_d, ZERO)
    assert not state.joint_contact.any()  # the contact flag follows the signal
    robot.automatic_error_recovery()
    state = robot.state
    assert state.mode is RobotMode.MOVE
    assert not state.joint_collision.any()
    assert not state.current_errors.any()
    assert state.last_motion_errors.joint_reflex  # kept, as libfranka does
    state = run(robot, 300)
    assert state.mode is RobotMode.MOVE
    assert not state.current_errors.any()


def test_contact_between_thresholds_clears_when_the_push_ends() -> None:
    robot = SimRobot(SimConfig(seed=3))
    robot.set_collision_behavior(
        CollisionBehavior(np.full(7, 3.0), np.full(7, 100.0), np.full(6, 5.0), np.full(6, 100.0))
    )
    state = run(robot, 100)
    assert not state.joint_contact.any()
    assert not state.cartesian_contact.any()
    robot.apply_external_wrench("panda_hand", [0.0, 0.0, -15.0, 0.0, 0.0, 0.0])
    state = run(robot, 200)
    assert state.joint_contact[3] == 1.0
    assert state.cartesian_contact[2] == 1.0
    assert not state.joint_collision.any()
    assert state.mode is RobotMode.MOVE
    robot.clear_external_wrenches()
    state = run(robot, 200)
    assert not state.joint_contact.any()
    assert not state.cartesian_contact.any()
    assert state.mode is RobotMode.MOVE
    assert not state.current_errors.any()


def test_cartesian_threshold_gives_cartesian_reflex() -> None:
    robot = SimRobot(SimConfig(seed=4))
    robot.set_collision_behavior(
        CollisionBehavior(np.full(7, 100.0), np.full(7, 100.0), np.full(6, 10.0), np.full(6, 10.0))
    )
    run(robot, 100)
    robot.apply_external_wrench("panda_hand", [0.0, 0.0, -25.0, 0.0, 0.0, 0.0])
    state = run(robot, 100)
    assert state.mode is RobotMode.REFLEX
    assert state.cartesian_collision[2] == 1.0
    assert state.current_errors.active() == ("cartesian_reflex",)
    assert not state.joint_collision.any()


def test_set_collision_behavior_rejects_invalid_and_keeps_the_old() -> None:
    robot = ideal()
    before = robot.collision_behavior
    bad = [
        CollisionBehavior(np.full(7, -1.0), np.full(7, 1.0), np.full(6, 1.0), np.full(6, 1.0)),
        CollisionBehavior(np.full(7, 2.0), np.full(7, 1.0), np.full(6, 1.0), np.full(6, 1.0)),
        CollisionBehavior(np.full(6, 1.0), np.full(7, 1.0), np.full(6, 1.0), np.full(6, 1.0)),
        CollisionBehavior(np.full(7, 1.0), np.full(7, 1.0), np.full(6, math.nan), np.full(6, 1.0)),
    ]
    for behavior in bad:
        with pytest.raises(CollisionBehaviorError):
            robot.set_collision_behavior(behavior)
    after = robot.collision_behavior
    for name in (f.name for f in dataclasses.fields(CollisionBehavior)):
        np.testing.assert_array_equal(getattr(after, name), getattr(before, name))


def test_apply_external_wrench_names_valid_bodies() -> None:
    robot = ideal()
    with pytest.raises(UnknownBodyError, match="valid: panda_link0, panda_link1"):
        robot.apply_external_wrench("table", [0.0] * 6)
    with pytest.raises(ValueError, match="6 finite numbers"):
        robot.apply_external_wrench("panda_hand", [0.0] * 5)


# ---------------------------------------------------------------- determinism and ground truth


def _trajectory(seed: int) -> list[RobotState]:
    robot = SimRobot(SimConfig(seed=seed))
    states = [robot.state]
    for _ in range(300):
        states.append(robot.step(TorqueCommand(states[-1].seq, hold(states[-1]))))
    return states


def test_same_seed_is_bit_identical_and_another_seed_differs() -> None:
    first, second, other = _trajectory(9), _trajectory(9), _trajectory(10)
    for a, b in zip(first, second, strict=True):
        for name in ("q", "dq", "tau_j", "tau_ext_hat_filtered", "o_f_ext_hat_k", "o_t_ee"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(first[-1].q, other[-1].q)
    assert not np.array_equal(first[5].tau_j, other[5].tau_j)


def test_ground_truth_sees_the_hand_on_the_table() -> None:
    # Fingertips ~1.7 cm above the table at Q_START; the user PD lowers the TCP by 4 cm.
    table = Table(center=(0.4, 0.0), size=(0.4, 0.6), height=0.46)
    # The model exact, so that the estimate is the truth but for the observer's lag.
    robot = SimRobot(SimConfig(seed=6, table=table, mismatch=DEFAULT_PROFILE, **QUIET))  # type: ignore[arg-type]
    truth = robot.ground_truth()
    assert truth.n_contacts == 0
    assert truth.tau_ext.tolist() == [0.0] * 7
    jacobian = robot.model.zero_jacobian(Q_START)
    lowered = Q_START + np.linalg.pinv(jacobian) @ np.array([0, 0, -0.04, 0, 0, 0])
    state = robot.state
    for tick in range(1200):
        target = Q_START + (lowered - Q_START) * min(1.0, tick / 400)
        state = robot.step(
            TorqueCommand(state.seq, HOLD_K * (target - state.q) - HOLD_D * state.dq)
        )
    truth = robot.ground_truth()
    assert truth.seq == state.seq
    assert truth.n_contacts > 0
    assert truth.f_ext_tcp[2] > 10.0  # the table pushes up on the fingers
    np.testing.assert_allclose(state.tau_ext_hat_filtered, truth.tau_ext, atol=0.5)
    assert state.o_f_ext_hat_k[2] == pytest.approx(truth.f_ext_tcp[2], abs=2.0)


def test_unmodelled_payload_shows_as_external_torque() -> None:
    """The plant carries 0.5 kg the robot does not know about: the estimate sees its weight."""
    mismatch = dataclasses.replace(IDEAL_PROFILE, payload_mass=0.5, believed_payload_mass=0.0)
    robot = SimRobot(SimConfig(mismatch=mismatch, **QUIET))  # type: ignore[arg-type]
    state = run(robot, 600)
    assert state.m_load == 0.0
    with_payload = InternalModel(payload_mass=0.5, payload_com=mismatch.payload_com)
    weight = with_payload.gravity_torque(state.q) - robot.model.gravity_torque(state.q)
    assert np.abs(weight).max() > 1.0
    np.testing.assert_allclose(state.tau_ext_hat_filtered, -weight, atol=1e-3)
    believed = dataclasses.replace(mismatch, believed_payload_mass=0.5)
    robot = SimRobot(SimConfig(mismatch=believed, **QUIET))  # type: ignore[arg-type]
    state = run(robot, 600)
    assert state.m_load == 0.5
    assert state.m_total == pytest.approx(state.m_ee + 0.5)
    assert np.abs(state.tau_ext_hat_filtered).max() < 1e-6
