"""Docker cannot run here: check that compose.yaml's services run commands the CLI has."""

from __future__ import annotations

import tomllib
from pathlib import Path

import yaml

from tankguard.services.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]


def test_each_compose_service_runs_an_existing_subcommand() -> None:
    compose = yaml.safe_load((ROOT / "docker" / "compose.yaml").read_text())
    services = compose["services"]
    assert set(services) == {"robot-server", "controller", "recorder"}
    parser = build_parser()
    for name, service in services.items():
        # Each ${VARIABLE:-default} as compose substitutes it when VARIABLE is unset.
        command = [
            arg.split("=", 1)[0] + "=" + arg.split(":-", 1)[1].rstrip("}") if ":-" in arg else arg
            for arg in service["command"]
        ]
        args = parser.parse_args(command)
        assert args.command == name


def test_the_image_entrypoint_is_the_console_script() -> None:
    dockerfile = (ROOT / "docker" / "Dockerfile").read_text()
    assert 'ENTRYPOINT ["tankguard"]' in dockerfile
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert pyproject["project"]["scripts"]["tankguard"] == "tankguard.services.cli:main"
