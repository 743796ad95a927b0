"""compose.yaml's services run commands the CLI has, in the order and with the files the task
needs (`make compose-check` runs the stack itself; it needs dockerd, so it is not a test)."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import yaml

from tankguard.cli.parser import build_parser
from tankguard.services.launcher import UNPINNED_POLL_US

ROOT = Path(__file__).resolve().parents[2]


def _substituted(command: list[str], environment: dict[str, str]) -> list[str]:
    """Each ${VARIABLE:-default} as compose substitutes it from environment."""
    variable = re.compile(r"\$\{(\w+):-([^}]*)\}")
    return [variable.sub(lambda m: environment.get(m[1], m[2]), arg) for arg in command]


def test_each_compose_service_runs_an_existing_subcommand() -> None:
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    services = compose["services"]
    assert set(services) == {"plan", "robot-server", "controller", "recorder", "view"}
    parser = build_parser()
    for name, service in services.items():
        args = parser.parse_args(_substituted(service["command"], {}))
        assert args.command == name


def test_the_image_entrypoint_is_the_console_script() -> None:
    dockerfile = (ROOT / "docker" / "Dockerfile").read_text()
    assert 'ENTRYPOINT ["tankguard"]' in dockerfile
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert pyproject["project"]["scripts"]["tankguard"] == "tankguard.cli:main"


def test_the_robot_is_chosen_by_the_environment() -> None:
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    chosen = {"TANKGUARD_BACKEND": "fci", "TANKGUARD_ROBOT_IP": "172.16.0.2"}
    command = _substituted(compose["services"]["robot-server"]["command"], chosen)
    args = build_parser().parse_args(command)
    assert (args.robot, args.robot_ip, args.robot_name) == ("fci", "172.16.0.2", "panda")


def test_the_secure_profile_gives_each_service_its_own_certificate_as_secrets() -> None:
    base = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    secure = yaml.safe_load((ROOT / "docker" / "compose.secure.yaml").read_text())
    # every service that speaks zenoh; the plan only plans into the cache volume, and the view
    # would speak as the monitor (tokens only), so it is not in the secure profile
    assert set(secure["services"]) == set(base["services"]) - {"plan", "view"}
    files = {name: Path(entry["file"]).name for name, entry in secure["secrets"].items()}
    parser = build_parser()
    for name, service in secure["services"].items():
        args = parser.parse_args(_substituted(service["command"], {}))
        assert args.command == name
        assert args.secure == Path("/run/secrets")
        assert all(e.startswith("tls/") for e in [*args.connect, *args.listen])
        mounted = {secret["target"]: files[secret["source"]] for secret in service["secrets"]}
        # The files service_files looks for, each from the file `tankguard certs` wrote so.
        # and the monitor's, which may only watch liveliness tokens, for the healthcheck
        expected = {"ca.crt", f"{name}.crt", f"{name}.key", "monitor.crt", "monitor.key"}
        assert mounted == {target: target for target in expected}
        check = parser.parse_args(service["healthcheck"]["test"][2:])
        assert (check.command, check.services) == ("alive", [name])
        assert check.secure == Path("/run/secrets")
        assert all(e.startswith("tls/") for e in check.connect)


def test_the_unpinned_containers_controller_polls_as_tankguard_up_unpinned_does() -> None:
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    command = _substituted(compose["services"]["controller"]["command"], {})
    assert build_parser().parse_args(command).poll_us == UNPINNED_POLL_US


def test_the_controller_runs_the_guarded_plan_once_the_plan_service_has_calibrated() -> None:
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    services = compose["services"]
    parser = build_parser()
    plan = parser.parse_args(_substituted(services["plan"]["command"], {}))
    controller = services["controller"]
    args = parser.parse_args(_substituted(controller["command"], {}))
    assert (args.law, args.budget) == ("guarded", plan.budget)
    assert controller["depends_on"]["plan"] == {"condition": "service_completed_successfully"}
    chosen = parser.parse_args(_substituted(controller["command"], {"TANKGUARD_LAW": "hold"}))
    assert chosen.law == "hold"
    # the budget lives in the volume the plan service and the controller share
    volume = "tankguard-cache:/cache"
    assert volume in services["plan"]["volumes"]
    assert volume in controller["volumes"]


def test_each_service_speaking_zenoh_is_checked_by_its_liveliness_token() -> None:
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    parser = build_parser()
    for name, service in compose["services"].items():
        if name == "plan":
            assert "healthcheck" not in service
            continue
        test = service["healthcheck"]["test"]
        assert test[:2] == ["CMD", "tankguard"]
        check = parser.parse_args(test[2:])
        assert (check.command, check.services) == ("alive", [name])


def test_real_time_limits_only_where_the_real_robot_is_used() -> None:
    base = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    assert all("ulimits" not in service for service in base["services"].values())
    fci = yaml.safe_load((ROOT / "docker" / "compose.fci.yaml").read_text())
    robot = fci["services"]["robot-server"]
    assert robot["ulimits"]["rtprio"] == 99
    # ${VAR:?message} refuses to start without VAR; given, it is VAR
    required = [c.replace(":?", ":-") for c in robot["command"]]
    args = build_parser().parse_args(_substituted(required, {"TANKGUARD_ROBOT_IP": "172.16.0.2"}))
    assert (args.robot, args.robot_ip) == ("fci", "172.16.0.2")


def test_the_human_override_places_the_demos_chest_before_the_robot_starts() -> None:
    base = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    human = yaml.safe_load((ROOT / "docker" / "compose.human.yaml").read_text())
    parser = build_parser()
    plan = parser.parse_args(human["services"]["plan"]["command"])
    robot = human["services"]["robot-server"]
    args = parser.parse_args(_substituted(robot["command"], {}))
    assert args.config == plan.human_config
    assert plan.budget == parser.parse_args(base["services"]["plan"]["command"]).budget
    assert robot["depends_on"]["plan"] == {"condition": "service_completed_successfully"}
    # the file is in the volume both share
    assert str(plan.human_config).startswith("/cache/")
