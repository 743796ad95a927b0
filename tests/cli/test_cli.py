"""The console script: wrong input ends with one named line and exit code 1, never a traceback;
its parser loads none of the services' heavy dependencies."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tankguard.backends.kind import BackendKind
from tankguard.cli.parser import main
from tankguard.services import robot_server
from tankguard.services.launcher import UNPINNED_POLL_US, StackConfig, cpu_plan, stack_services
from tests.support.stack import tankguard_command

# The services' heavy dependencies: building the parser (and any `--help`) loads none of them.
HEAVY_MODULES = {"mujoco", "pinocchio", "casadi", "zenoh", "matplotlib", "numpy"}


def _run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        tankguard_command(*args), capture_output=True, text=True, timeout=120, check=False
    )


@pytest.mark.parametrize(
    ("table", "expected"),
    [
        ('[robot_server]\nmode = "sometimes"\n', "sometimes"),
        ("[robot_server]\nticks = 0\n", "ticks must be an int >= 1"),
        ('[robot_server]\nawait_services = "controller"\n', "list of service names"),
        ("[robot_server]\nspeed = 3\n", "unknown key(s) ['speed']"),
        ("[robot_server.sim]\nseed = 1.5\n", "seed must be an int"),
        ("[robot_server.sim]\nq_init = [0, 0, 0]\n", "q_init"),
        ("[zenoh]\nconnect = ['127.0.0.1']\n", "endpoint"),
        ("[robot_server\n", "not valid TOML"),
    ],
)
def test_a_wrong_config_value_is_named(tmp_path: Path, table: str, expected: str) -> None:
    config = tmp_path / "bad.toml"
    config.write_text(table)
    result = _run("robot-server", "--config", str(config))
    assert result.returncode == 1
    assert expected in result.stderr
    assert "Traceback" not in result.stderr
    assert result.stderr.startswith("tankguard robot-server: ")


def test_an_unreachable_hub_is_named_with_what_was_tried(tmp_path: Path, endpoint: str) -> None:
    config = tmp_path / "fast.json5"
    scouting = "scouting: { multicast: { enabled: false }, gossip: { enabled: false } }"
    connect = f'connect: {{ endpoints: ["{endpoint}"], timeout_ms: 500 }}'
    config.write_text(f'{{ mode: "client", {connect}, {scouting} }}')
    result = _run("controller", "--zenoh-config", str(config))
    assert result.returncode == 1
    assert endpoint in result.stderr
    assert "Traceback" not in result.stderr


def test_recover_refuses_a_file_that_is_not_mcap(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a recording at all")
    result = _run("recover", str(junk))
    assert result.returncode == 1
    assert "NotMcapError" in result.stderr
    assert "Traceback" not in result.stderr


def test_the_loop_shares_one_cpu_and_the_recorder_gets_the_rest() -> None:
    names = ["robot-server", "recorder", "controller"]
    plan = cpu_plan(names, {0, 1, 2})
    assert plan["robot-server"] == plan["controller"] == {0}
    assert plan["recorder"] == {1, 2}
    assert cpu_plan(names, {3}) == {}


@pytest.mark.parametrize(
    ("mode", "pin", "polls"),
    [("realtime", False, True), ("realtime", True, False), ("lockstep", False, False)],
)
def test_only_an_unpinned_real_time_controller_polls_for_its_states(
    mode: str, pin: bool, polls: bool
) -> None:
    # Pinned, the controller's CPU is the robot-server's: polling would take it from the robot.
    specs = {spec.name: spec.args for spec in stack_services(StackConfig(mode=mode, pin=pin))}
    assert ("--poll-us" in specs["controller"]) is polls
    if polls:
        poll = specs["controller"][specs["controller"].index("--poll-us") + 1]
        assert int(poll) == UNPINNED_POLL_US > 1000  # longer than a period: never idle


@pytest.mark.parametrize("poll", ["-1", "10001"])
def test_a_poll_outside_its_range_is_named(poll: str) -> None:
    result = _run("controller", "--poll-us", poll)
    assert result.returncode == 1
    assert "controller.poll_us must be an int in [0, 10000]" in result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.parametrize("command", ["controller", "recorder"])
def test_the_old_naming_flag_is_refused_not_taken_for_robot_name(command: str) -> None:
    # `--robot` chooses the robot-server's backend; on the other services it must not pass
    # as an abbreviation of --robot-name and silently pick another key space.
    result = _run(command, "--robot", "fci")
    assert result.returncode == 2
    assert "unrecognized arguments: --robot fci" in result.stderr


def test_an_old_robot_key_in_a_config_table_is_named(tmp_path: Path) -> None:
    config = tmp_path / "old.toml"
    config.write_text('[controller]\nrobot = "panda"\n')
    result = _run("controller", "--config", str(config))
    assert result.returncode == 1
    assert "unknown key(s) ['robot']" in result.stderr
    assert "robot_name" in result.stderr


def test_the_parser_and_every_help_load_no_heavy_module() -> None:
    script = """
import argparse, json, sys
from tankguard.cli.parser import build_parser
parser = build_parser()
(sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
for command in sub.choices.values():
    command.format_help()
print(json.dumps(sorted({name.split(".")[0] for name in sys.modules})))
"""
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True
    )
    assert HEAVY_MODULES.isdisjoint(json.loads(result.stdout))


def test_the_robot_server_can_open_every_kind_of_robot_the_flags_offer() -> None:
    assert set(robot_server.BACKENDS) == set(BackendKind)


@pytest.mark.parametrize("command", ["compare", "sweep"])
def test_a_battery_command_on_a_directory_without_a_battery_is_named(
    tmp_path: Path, command: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([command, str(tmp_path)]) == 1
    assert capsys.readouterr().err.startswith(f"tankguard {command}: BatteryDirError: ")


def test_an_absent_battery_file_is_named(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    absent = tmp_path / "absent.toml"
    assert main(["experiment", str(absent), "-o", str(tmp_path / "out")]) == 1
    assert capsys.readouterr().err.startswith("tankguard experiment: FileNotFoundError: ")
