"""SimConfig: defaults, TOML-style construction, named validation errors."""

from __future__ import annotations

import dataclasses
import tomllib

import pytest

from tankguard.protocol.body_regions import BodyRegion
from tankguard.protocol.environment import PegInHole
from tankguard.protocol.robot import DEFAULT_LOWER_TORQUE_THRESHOLDS, Q_START
from tankguard.sim_robot.config import (
    DEFAULT_PROFILE,
    IDEAL_PROFILE,
    PANDA_PROFILE,
    MismatchProfile,
    SimConfig,
)
from tankguard.sim_robot.errors import SimConfigError, SimRobotError
from tankguard.sim_robot.human import HumanContact
from tankguard.sim_robot.mujoco_panda import Table


def test_defaults_are_the_documented_ones() -> None:
    config = SimConfig()
    assert config.q_init == tuple(Q_START)
    assert config.rate_limit is True
    assert config.lowpass_cutoff_hz == 100.0
    assert config.lower_torque_thresholds == tuple(DEFAULT_LOWER_TORQUE_THRESHOLDS)
    assert config.mismatch == PANDA_PROFILE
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
    with pytest.raises(SimConfigError, match="valid profiles: panda, default, ideal"):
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


_HUMAN = {
    "region": "chest",
    "position": [0.45, 0.05, 0.4],
    "direction": [0.3, -0.2, 0.7],
    "arrive_s": 2.0,
    "appear_s": 1.2,
    "constrained": True,
}


def _toml_values(value: object) -> bool:
    """Only what TOML can hold (no None, no tuples, no enums): tables, arrays and scalars."""
    if isinstance(value, dict):
        return all(isinstance(k, str) and _toml_values(v) for k, v in value.items())
    if isinstance(value, list):
        return all(_toml_values(v) for v in value)
    return type(value) in (bool, int, float, str)


def test_human_from_a_table() -> None:
    config = SimConfig.from_mapping({"human": _HUMAN})
    assert config.human == HumanContact(
        BodyRegion.CHEST, (0.45, 0.05, 0.4), (0.3, -0.2, 0.7), 2.0, 1.2, constrained=True
    )
    assert config.human.speed == 0.0
    assert SimConfig.from_mapping({"human": False}).human is None


@pytest.mark.parametrize(
    "config",
    [
        SimConfig(),
        SimConfig(
            seed=7,
            mismatch=dataclasses.replace(DEFAULT_PROFILE, payload_mass=0.2, payload_com=(0, 0, 1)),
            world=PegInHole(peg_radius=0.012),
            human=SimConfig.from_mapping({"human": _HUMAN}).human,
        ),
        SimConfig(mismatch=IDEAL_PROFILE, table=None, lowpass_cutoff_hz=None, floor=False),
        SimConfig(
            human=HumanContact(BodyRegion.HAND, (0.3, 0.0, 0.5), (0, -1, 0), 0.5, 0.1, speed=0.3)
        ),
    ],
)
def test_to_mapping_is_a_toml_table_that_reads_back_equal(config: SimConfig) -> None:
    table = config.to_mapping()
    assert _toml_values(table)
    assert SimConfig.from_mapping(table) == config


@pytest.mark.parametrize(
    ("human", "message"),
    [
        ({**_HUMAN, "regio": "chest"}, r"unknown HumanContact keys \['regio'\]; valid keys: re"),
        ({"region": "chest"}, r"HumanContact needs the keys \['position', 'direction', 'arr"),
        ({**_HUMAN, "region": "elbow"}, "HumanContact.region: unknown body region 'elbow'"),
        ({**_HUMAN, "position": [0.4, 0.0]}, "HumanContact.position must have 3 entries"),
        ({**_HUMAN, "direction": ["x", 0, 0]}, "HumanContact.direction must be 3 numbers"),
        ({**_HUMAN, "direction": [0, 0, 0]}, "HumanContact.direction must not be zero"),
        ({**_HUMAN, "arrive_s": "soon"}, "HumanContact.arrive_s must be a finite number >= 0"),
        ({**_HUMAN, "appear_s": 3.0}, r"appear_s \(3.0\) must not be after arrive_s"),
        ({**_HUMAN, "speed": True}, "HumanContact.speed must be a finite number >= 0"),
        ({**_HUMAN, "constrained": "yes"}, "HumanContact.constrained must be a bool"),
        ({**_HUMAN, "speed": 0.2}, "a constrained body part stands still"),
        ("chest", "SimConfig.human must be a HumanContact or None"),
    ],
)
def test_invalid_humans_are_named(human: object, message: str) -> None:
    with pytest.raises(SimConfigError, match=message):
        SimConfig.from_mapping({"human": human})
