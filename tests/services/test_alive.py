"""`tankguard alive`, the containers' healthcheck: a real hub, a real liveliness token."""

from __future__ import annotations

import subprocess

from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.transport import free_loopback_endpoint
from tests.support.stack import hub, tankguard_command


def _alive(endpoint: str, *services: str, timeout: str) -> subprocess.CompletedProcess[str]:
    command = tankguard_command("alive", *services, "--connect", endpoint, "--timeout", timeout)
    return subprocess.run(command, check=False, capture_output=True, text=True, timeout=60)


def test_alive_answers_for_the_tokens_there_and_names_the_missing() -> None:
    endpoint = free_loopback_endpoint()
    with hub(endpoint) as session:
        token = session.liveliness().declare_token(RobotKeys("panda").alive("recorder"))
        try:
            assert _alive(endpoint, "recorder", timeout="10").returncode == 0
            missing = _alive(endpoint, "recorder", "controller", timeout="1")
        finally:
            token.undeclare()
    assert missing.returncode == 1
    assert missing.stdout.strip() == "alive: not alive within 1 s: controller"
