"""The panda profile: a plant whose links differ from the robot's model, drifting sensor offsets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tankguard.control.joint_impedance import HoldPose
from tankguard.protocol.messages import TorqueCommand
from tankguard.sim_robot.config import (
    DEFAULT_PROFILE,
    PANDA_PROFILE,
    MismatchProfile,
    SimConfig,
)
from tankguard.sim_robot.errors import SimConfigError
from tankguard.sim_robot.inertial_errors import PERTURBED_BODIES, draw_inertial_errors
from tankguard.sim_robot.mujoco_panda import build_panda
from tankguard.sim_robot.robot import SimRobot
from tankguard.sim_robot.sensor_offsets import DriftingOffsets


def body_masses(robot_seed: int | None) -> list[float]:
    """The plant's masses for that arm (None: the URDF's)."""
    errors = None if robot_seed is None else draw_inertial_errors(robot_seed, 0.05, 0.005, 0.1)
    model = build_panda(inertial_errors=errors).model
    return [float(model.body_mass[model.body(name).id]) for name in PERTURBED_BODIES]


def held_estimate(config: SimConfig, ticks: int = 600) -> np.ndarray:
    """The estimate averaged over the second half of ticks, the arm held where it starts."""
    robot = SimRobot(config)
    hold = HoldPose()
    state = robot.state
    estimates = []
    for _ in range(ticks):
        state = robot.step(TorqueCommand(seq=state.seq, tau_d=hold.tick(state)))
        estimates.append(state.tau_ext_hat_filtered)
    return np.mean(estimates[ticks // 2 :], axis=0)


def test_a_robot_seed_is_one_arm_and_another_seed_another() -> None:
    urdf = body_masses(None)
    assert body_masses(0) == body_masses(0)
    assert body_masses(0) != body_masses(1)
    relative = np.array(body_masses(0)) / np.array(urdf) - 1.0
    assert 0.0 < np.abs(relative).max() < 4 * 0.05


def test_the_robots_model_of_itself_stays_on_the_urdf() -> None:
    exact = SimRobot(SimConfig(mismatch=DEFAULT_PROFILE))
    panda = SimRobot(SimConfig())
    np.testing.assert_array_equal(panda.model.gravity, exact.model.gravity)
    # Without sensor offsets the estimate at rest is the plant's gravity the model lacks.
    links = dataclasses.replace(PANDA_PROFILE, tau_j_offset=0.0, tau_j_noise=0.0)
    first = held_estimate(SimConfig(mismatch=links, table=None))
    again = held_estimate(SimConfig(seed=4, mismatch=links, table=None))
    other = held_estimate(SimConfig(mismatch=dataclasses.replace(links, robot_seed=1), table=None))
    assert np.abs(first).max() > 0.1
    np.testing.assert_allclose(first, again, atol=0.02)  # another run, the same arm
    assert np.abs(first - other).max() > 0.1


def test_the_link_errors_are_drawn_at_the_stated_sizes() -> None:
    scales = [
        np.log(error.mass_scale)
        for seed in range(200)
        for error in draw_inertial_errors(seed, 0.05, 0.005, 0.1).values()
    ]
    assert np.std(scales) == pytest.approx(0.05, rel=0.1)
    shifts = [error.com_shift for error in draw_inertial_errors(3, 0.05, 0.005, 0.1).values()]
    assert 0.0 < np.abs(shifts).max() < 0.03


def test_the_offsets_drift_within_their_spread() -> None:
    # A time constant of 100 ticks: 20,000 ticks are many of them.
    offsets = DriftingOffsets(0.2, time_constant=0.1, robot_seed=0, run_seed=5, dt=1e-3)
    series = np.array([offsets.advance().copy() for _ in range(20_000)])
    assert np.std(series, axis=0) == pytest.approx(np.full(7, 0.2), rel=0.25)
    steps = np.abs(np.diff(series, axis=0)).max()
    assert steps < 0.2 * 6 * np.sqrt(1 - np.exp(-0.02))  # one tick moves them little
    replay = DriftingOffsets(0.2, time_constant=0.1, robot_seed=0, run_seed=5, dt=1e-3)
    np.testing.assert_array_equal(replay.advance(), series[0])


def test_the_offsets_reach_tau_j_and_the_estimate() -> None:
    sensors = dataclasses.replace(DEFAULT_PROFILE, tau_j_noise=0.0, tau_j_offset=0.2)
    offset = held_estimate(SimConfig(seed=3, mismatch=sensors, table=None), 300)
    exact = dataclasses.replace(sensors, tau_j_offset=0.0)
    offset -= held_estimate(SimConfig(seed=3, mismatch=exact, table=None), 300)
    assert 0.05 < np.abs(offset).max() < 1.0


@pytest.mark.parametrize(
    ("key", "value"),
    [("link_mass_error", 0.8), ("link_com_error", -0.01), ("tau_j_offset_time", 0.0)],
)
def test_a_wrong_size_is_refused_by_name(key: str, value: float) -> None:
    with pytest.raises(SimConfigError, match=key):
        MismatchProfile.from_mapping({key: value})
