"""SimConfig: defaults, TOML-style construction, named validation errors."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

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
