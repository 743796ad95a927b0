"""Key expressions and zenoh configurations: loopback, no scouting, unless told otherwise."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import zenoh

from tankguard.protocol.errors import ConfigError
from tankguard.protocol.keys import ALL, RobotKeys
from tankguard.protocol.transport import Role, TransportConfig, zenoh_config


def test_keys_live_under_the_robots_name() -> None:
    keys = RobotKeys("panda_left")
    assert keys.state == "tankguard/panda_left/state"
    assert keys.command == "tankguard/panda_left/command"
    assert keys.sim_ground_truth.startswith(keys.sim_prefix + "/")
    assert keys.alive("controller") == "tankguard/panda_left/alive/controller"
    assert ALL == "tankguard/**"


def test_the_loops_keys_are_heard_only_by_name_never_by_a_recorders_wildcard() -> None:
    keys = RobotKeys("panda")
    for loop in (keys.loop_state, keys.loop_command):
        key = zenoh.KeyExpr(loop)
        assert key.intersects(zenoh.KeyExpr(loop))
        for wildcard in (ALL, keys.all, "tankguard/panda/*/*"):
            assert not zenoh.KeyExpr(wildcard).intersects(key), wildcard
    # The record of the loop is where a recording has it, and every wildcard hears it.
    assert zenoh.KeyExpr(ALL).intersects(zenoh.KeyExpr(keys.state))


@pytest.mark.parametrize("name", ["", "a/b", "pan*da", "x y", "$robot"])
def test_a_bad_robot_name_is_refused(name: str) -> None:
    with pytest.raises(ConfigError, match="letters, digits"):
        RobotKeys(name)


def _as_dict(transport: TransportConfig) -> dict[str, object]:
    parsed: dict[str, object] = json.loads(str(zenoh_config(transport)))
    return parsed


@pytest.mark.parametrize("role", list(Role))
def test_default_sessions_never_scout_and_stay_on_loopback(role: Role) -> None:
    config = _as_dict(TransportConfig(role=role))
    scouting = config["scouting"]
    assert isinstance(scouting, dict)
    assert scouting["multicast"]["enabled"] is False
    assert scouting["gossip"]["enabled"] is False
    endpoints = config["listen" if role is Role.HUB else "connect"]
    assert isinstance(endpoints, dict)
    assert endpoints["endpoints"] == ["tcp/127.0.0.1:7447"]


def test_flags_override_the_endpoints() -> None:
    config = _as_dict(TransportConfig(role=Role.CLIENT, connect=("tcp/127.0.0.1:9000",)))
    connect = config["connect"]
    assert isinstance(connect, dict)
    assert connect["endpoints"] == ["tcp/127.0.0.1:9000"]


def test_a_users_file_is_taken_as_it_is(tmp_path: Path) -> None:
    path = tmp_path / "zenoh.json5"
    path.write_text(
        '{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:9100"] },'
        " scouting: { multicast: { enabled: false } } }"
    )
    config = _as_dict(TransportConfig(config_file=path))
    assert config["mode"] == "client"


def test_bad_endpoint_and_missing_file_are_named(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="endpoint"):
        TransportConfig(connect=("127.0.0.1",))
    with pytest.raises(ConfigError, match="does not exist"):
        TransportConfig(config_file=tmp_path / "missing.json5")
