"""Docker cannot run here: check that compose.yaml's services run commands the CLI has."""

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
    assert set(services) == {"robot-server", "controller", "recorder"}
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
    assert set(secure["services"]) == set(base["services"])
    files = {name: Path(entry["file"]).name for name, entry in secure["secrets"].items()}
    parser = build_parser()
    for name, service in secure["services"].items():
        args = parser.parse_args(_substituted(service["command"], {}))
        assert args.command == name
        assert args.secure == Path("/run/secrets")
        assert all(e.startswith("tls/") for e in [*args.connect, *args.listen])
        mounted = {secret["target"]: files[secret["source"]] for secret in service["secrets"]}
        # The files service_files looks for, each from the file `tankguard certs` wrote so.
        expected = {"ca.crt", f"{name}.crt", f"{name}.key"}
        assert mounted == {target: target for target in expected}


def test_the_unpinned_containers_controller_polls_as_tankguard_up_unpinned_does() -> None:
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    command = _substituted(compose["services"]["controller"]["command"], {})
    assert build_parser().parse_args(command).poll_us == UNPINNED_POLL_US
