"""SimConfig: defaults, TOML-style construction, named validation errors."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from tankguard.protocol.environment import PegInHole
from tankguard.protocol.robot import DEFAULT_LOWER_TORQUE_THRESHOLDS, Q_START
from tankguard.sim_robot import (
    DEFAULT_PROFILE,
    IDEAL_PROFILE,
    MismatchProfile,
    SimConfig,
    SimConfigError,
    SimRobotError,
    Table,
)


def test_defaults_are_the_documented_ones() -> None:
    config = SimConfig()
    assert config.q_init == tuple(Q_START)
    assert config.rate_limit is True
    assert config.lowpass_cutoff_hz == 100.0
    assert config.lower_torque_thresholds == tuple(DEFAULT_LOWER_TORQUE_THRESHOLDS)
    assert config.mismatch == DEFAULT_PROFILE
    assert isinstance(config.table, Table)
    assert IDEAL_PROFILE.q_noise == IDEAL_PROFILE.tau_j_noise == 0.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.seed = 3  # type: ignore[misc]


def test_from_toml() -> None:
    text = """
    seed = 42
    rate_limit = false
    lowpass_cutoff_hz = 50.0
    q_init = [0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.7]
    lower_torque_thresholds = [5, 5, 5, 5, 5, 5, 5]
    upper_torque_thresholds = [30, 30, 30, 30, 30, 30, 30]
    table = { height = 0.3, center = [0.5, 0.1] }

    [mismatch]
    profile = "ideal"
    tau_j_noise = 0.1
    """
    config = SimConfig.from_mapping(tomllib.loads(text))
    assert config.seed == 42
    assert config.rate_limit is False
    assert config.q_init == (0.0, -0.5, 0.0, -2.0, 0.0, 1.5, 0.7)
    assert config.lower_torque_thresholds == (5.0,) * 7
    assert config.table == Table(center=(0.5, 0.1), height=0.3)
    assert config.mismatch == dataclasses.replace(IDEAL_PROFILE, tau_j_noise=0.1)
    assert SimConfig.from_mapping({"mismatch": "ideal", "table": False}).table is None
    assert SimConfig.from_mapping({"lowpass_cutoff_hz": None}).lowpass_cutoff_hz is None
    hash(config)  # frozen and made of tuples: usable as a key


def test_unknown_keys_list_the_valid_ones() -> None:
    with pytest.raises(SimConfigError, match=r"unknown SimConfig keys \['sed'\]") as info:
        SimConfig.from_mapping({"sed": 1})
    for name in SimConfig.field_names():
        assert name in str(info.value)
    with pytest.raises(SimConfigError, match="valid keys: profile, q_noise"):
        SimConfig.from_mapping({"mismatch": {"qnoise": 1.0}})
    with pytest.raises(SimConfigError, match="valid profiles: default, ideal"):
        SimConfig.from_mapping({"mismatch": "perfect"})
    with pytest.raises(SimConfigError, match="unknown Table keys"):
        SimConfig.from_mapping({"table": {"z": 0.2}})


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"seed": 1.5}, "seed must be an int"),
        ({"q_init": [0.0] * 7}, "outside the joint limits"),
        ({"q_init": [0.0] * 6}, "must have 7 entries"),
        ({"finger_width_init": 0.1}, r"finger_width_init must be in \[0, 0.08\]"),
        ({"rate_limit": "yes"}, "rate_limit must be a bool"),
        ({"lowpass_cutoff_hz": 0.0}, r"must be None or in \(0, 1000.0\]"),
        ({"observer_cutoff_hz": 5000.0}, r"must be None or in \(0, 1000.0\]"),
        ({"observer_gain": 1000.0}, r"observer_gain must be in \(0, 1000\)"),
        ({"lower_force_thresholds": [50.0] * 6}, "lower_force_thresholds must be <= upper"),
        ({"upper_torque_thresholds": [-1.0] * 7}, "must be >= 0"),
        ({"stop_damping": [-1.0] * 7}, "stop_damping must be >= 0"),
        ({"mismatch": {"q_noise": -1.0}}, "q_noise must be finite and >= 0"),
        ({"mismatch": {"payload_com": [0.0, 0.0]}}, "payload_com must have 3 entries"),
        ({"table": {"size": [0.0, 1.0]}}, "Table.size must be > 0"),
        ({"table": {"height": "high"}}, "Table.height must be a number"),
    ],
)
def test_invalid_values_are_named(values: dict[str, object], message: str) -> None:
    with pytest.raises(SimConfigError, match=message):
        SimConfig.from_mapping(values)


def test_config_error_is_a_sim_robot_error() -> None:
    assert issubclass(SimConfigError, SimRobotError)
    with pytest.raises(SimRobotError):
        MismatchProfile(dq_noise=float("nan"))
    with pytest.raises(SimConfigError, match="mismatch must be a MismatchProfile"):
        SimConfig(mismatch="ideal")  # type: ignore[arg-type]


def test_world_from_toml_and_its_table() -> None:
    config = SimConfig.from_mapping({"world": True})
    assert config.world == PegInHole()
    assert SimConfig().world is None
    assert SimConfig.from_mapping({"world": False}).world is None
    text = """
    table = { height = 0.4 }

    [world]
    table_height = 0.3
    peg_radius = 0.012
    stand_xy = [0.5, -0.1]
    """
    config = SimConfig.from_mapping(tomllib.loads(text))
    assert config.world == PegInHole(table_height=0.3, peg_radius=0.012, stand_xy=(0.5, -0.1))
    # The world's table height wins over the table's own; the rest of the table is kept.
    assert config.table == Table(height=0.3)
    assert SimConfig(world=PegInHole(), table=None).table is None
    hash(config)


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"world": {"peg_radus": 0.01}}, r"SimConfig.world: .*unknown key\(s\) \['peg_radus'\]"),
        ({"world": {"peg_radius": -0.01}}, "SimConfig.world: environment.peg_radius must be > 0"),
        ({"world": "yes"}, "SimConfig.world must be a PegInHole or None"),
        (
            {"world": True, "table": {"center": [0.7, 0.0], "size": [0.3, 0.8]}},
            r"the stand at \[0.45, -0.15\] .* is off the table, whose top spans x 0.55..0.85",
        ),
        (
            {"world": {"block_xy": [0.45, 0.39]}},
            r"the block at \[0.45, 0.39\] .* is off the table",
        ),
    ],
)
def test_invalid_worlds_are_named(values: dict[str, object], message: str) -> None:
    with pytest.raises(SimConfigError, match=message):
        SimConfig.from_mapping(values)
