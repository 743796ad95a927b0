"""The secure profile on loopback: mutual TLS, and the hub's access control by certificate."""

from __future__ import annotations

import json
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import zenoh

from tankguard.protocol.bundles import unbundle
from tankguard.protocol.certificate_files import CertificateError, ServiceRole
from tankguard.protocol.certificates import create_certificates
from tankguard.protocol.codec import decode, encode, typename_of
from tankguard.protocol.errors import ConfigError
from tankguard.protocol.keys import RobotKeys
from tankguard.protocol.messages import Bundle, CommandError, RobotState, TorqueCommand
from tankguard.protocol.transport import (
    Role,
    SecureConfig,
    TransportConfig,
    encoding_for,
    free_loopback_endpoint,
    open_session,
)
from tankguard.recording import read_messages
from tankguard.services import launcher
from tankguard.services.errors import LeaseError
from tankguard.services.lease_client import RobotLease
from tests.support.stack import WAIT_S, receive, service, tankguard_command

KEYS = RobotKeys("panda")
_MAX_TICKS = 5000  # lock-step ticks the record may take to reach the recorder
PUSH = np.array([0.0, 8.0, 0.0, 0.0, 0.0, 0.0, 0.0])


@pytest.fixture(scope="module")
def certs(tmp_path_factory: pytest.TempPathFactory) -> Path:
    directory = tmp_path_factory.mktemp("certs")
    create_certificates(directory)
    return directory


@pytest.fixture
def tls_endpoint() -> str:
    return free_loopback_endpoint(secure=True)


@contextmanager
def _session(endpoint: str, certs: Path, role: ServiceRole) -> Iterator[zenoh.Session]:
    secure = SecureConfig(certs, role)
    session = open_session(TransportConfig(role=Role.CLIENT, connect=(endpoint,), secure=secure))
    try:
        yield session
    finally:
        session.close()


def _bare_client(endpoint: str, tls: dict[str, object] | None) -> zenoh.Config:
    """A session that gives up after 2 s, with the given TLS settings (None: plain TCP)."""
    config = zenoh.Config()
    config.insert_json5("mode", '"client"')
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    config.insert_json5("connect/endpoints", json.dumps([endpoint]))
    config.insert_json5("connect/timeout_ms", "2000")
    if tls is not None:
        config.insert_json5("transport/link/tls", json.dumps(tls))
    return config


def test_without_a_certificate_of_our_ca_no_session_connects(
    certs: Path, tls_endpoint: str, tmp_path: Path
) -> None:
    stranger = tmp_path / "stranger"
    create_certificates(stranger)  # another authority: a valid certificate, not one of ours
    with service("robot-server", "--secure", str(certs), "--listen", tls_endpoint):
        with _session(tls_endpoint, certs, ServiceRole.RECORDER):
            pass  # the hub is up and takes a certificate of ours
        trust = {"root_ca_certificate": str(certs / "ca.crt"), "enable_mtls": True}
        foreign = stranger / "controller"
        attempts = {
            "no certificate": (tls_endpoint, trust),
            "another authority's certificate": (
                tls_endpoint,
                trust
                | {
                    "connect_certificate": str(foreign.with_suffix(".crt")),
                    "connect_private_key": str(foreign.with_suffix(".key")),
                },
            ),
            "plain TCP": (tls_endpoint.replace("tls/", "tcp/"), None),
        }
        for endpoint, tls in attempts.values():
            with pytest.raises(zenoh.ZError, match="Unable to connect"):
                zenoh.open(_bare_client(endpoint, tls)).close()


def test_the_recorders_certificate_cannot_command_even_with_the_lease(
    certs: Path, tls_endpoint: str
) -> None:
    with (
        service(
            "robot-server",
            "--secure",
            str(certs),
            "--listen",
            tls_endpoint,
            "--await",
            "controller",
        ),
        _session(tls_endpoint, certs, ServiceRole.CONTROLLER) as controller,
        _session(tls_endpoint, certs, ServiceRole.RECORDER) as recorder,
    ):
        states = controller.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(1024))
        errors = controller.declare_subscriber(KEYS.command_error, zenoh.handlers.FifoChannel(64))
        heard = recorder.declare_subscriber(KEYS.state, zenoh.handlers.FifoChannel(1024))
        overheard = recorder.declare_subscriber(KEYS.loop_state, zenoh.handlers.FifoChannel(64))
        with RobotLease(controller, KEYS, "controller") as lease:
            # Its claim never reaches the robot: only a controller may query.
            with (
                pytest.raises(LeaseError, match="no robot answered"),
                RobotLease(recorder, KEYS, "recorder", claim_timeout_s=1.0),
            ):
                pass
            commands = controller.declare_publisher(
                KEYS.loop_command, encoding=encoding_for(TorqueCommand)
            )
            forged = recorder.declare_publisher(
                KEYS.loop_command, encoding=encoding_for(TorqueCommand)
            )
            token = controller.liveliness().declare_token(KEYS.alive("controller"))
            state = receive(states, RobotState)
            for _ in range(20):
                # The recorder has stolen the lease and answers first, with a push...
                push = encode(TorqueCommand(seq=state.seq, tau_d=PUSH))
                forged.put(push, attachment=lease.attachment)
                # ...and a command without the lease, which the robot would refuse by name.
                forged.put(encode(TorqueCommand(seq=state.seq, tau_d=PUSH)))
                zero = encode(TorqueCommand(seq=state.seq, tau_d=np.zeros(7)))
                commands.put(zero, attachment=lease.attachment)
                following = receive(states, RobotState)
                # Had either reached the robot, the push would be this tick's torque (or the
                # controller's command stale); the robot never saw them.
                assert following.seq == state.seq + 1
                np.testing.assert_allclose(following.tau_j_d, np.zeros(7), atol=1e-9)
                state = following
            # The recorder hears the robot's record of its states, ten a bundle (once its
            # subscription has reached the hub), and not the loop itself, even when it asks.
            for _ in range(_MAX_TICKS):
                if (sample := heard.handler.try_recv()) is not None:
                    break
                zero = encode(TorqueCommand(seq=state.seq, tau_d=np.zeros(7)))
                commands.put(zero, attachment=lease.attachment)
                state = receive(states, RobotState)
            assert sample is not None, "the recorder never heard the record of the states"
            record = decode(sample.payload.to_bytes(), Bundle)
            assert record.type_name == typename_of(RobotState)
            seqs = [decode(data, RobotState).seq for _, data in unbundle(record)]
            assert len(seqs) == 10
            assert seqs == sorted(seqs)
            assert overheard.handler.try_recv() is None
            # A command without the lease from the controller's certificate does reach it.
            commands.put(encode(TorqueCommand(seq=state.seq, tau_d=PUSH)))
            assert receive(errors, CommandError).error == "NotOwnerError"
            token.undeclare()


def _refused_at_start(*args: str) -> str:
    """A tankguard command that must end at once with one named error: its stderr."""
    result = subprocess.run(
        tankguard_command(*args), capture_output=True, text=True, timeout=WAIT_S, check=False
    )
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    return result.stderr


def test_a_secure_profile_with_a_plain_endpoint_or_no_certificates_is_named(
    certs: Path, tmp_path: Path
) -> None:
    secure = SecureConfig(certs, ServiceRole.CONTROLLER)
    with pytest.raises(ConfigError, match="not TLS"):
        TransportConfig(connect=("tcp/127.0.0.1:7447",), secure=secure)
    (tmp_path / "ca.crt").write_text("")
    with pytest.raises(CertificateError, match="tankguard certs"):
        SecureConfig(tmp_path, ServiceRole.CONTROLLER)
    stderr = _refused_at_start("controller", "--secure", str(tmp_path / "absent"))
    assert "does not exist: create it with `tankguard certs" in stderr


def test_certs_refuses_to_overwrite_and_renews_from_the_same_authority(tmp_path: Path) -> None:
    created = create_certificates(tmp_path)
    assert {path.name for path in created} >= {"ca.crt", "ca.key", "controller.crt"}
    assert oct((tmp_path / "controller.key").stat().st_mode & 0o777) == "0o600"
    with pytest.raises(CertificateError, match="--renew"):
        create_certificates(tmp_path)
    ca, old = (tmp_path / "ca.crt").read_bytes(), (tmp_path / "controller.crt").read_bytes()
    renewed = create_certificates(tmp_path, renew=True)
    assert tmp_path / "ca.crt" not in renewed
    assert (tmp_path / "ca.crt").read_bytes() == ca
    assert (tmp_path / "controller.crt").read_bytes() != old


def test_up_runs_the_whole_stack_in_the_secure_profile(
    certs: Path, tls_endpoint: str, tmp_path: Path
) -> None:
    output = tmp_path / "run.mcap"
    config = launcher.StackConfig(ticks=300, output=output, endpoint=tls_endpoint, secure=certs)
    assert launcher.main(config) == 0
    assert sum(1 for _ in read_messages(output, [KEYS.command])) == 300


def _keys_heard(subscriber: zenoh.Subscriber[zenoh.Handler[zenoh.Sample]]) -> set[str]:
    keys = set()
    while (sample := subscriber.handler.try_recv()) is not None:
        keys.add(str(sample.key_expr))
    return keys


def test_a_replay_publishes_under_its_own_robot_name_only(certs: Path, tls_endpoint: str) -> None:
    hub_config = SecureConfig(certs, ServiceRole.ROBOT_SERVER)
    hub = open_session(TransportConfig(role=Role.HUB, listen=(tls_endpoint,), secure=hub_config))
    try:
        with (
            _session(tls_endpoint, certs, ServiceRole.REPLAY) as replay,
            _session(tls_endpoint, certs, ServiceRole.RECORDER) as recorder,
        ):
            heard = recorder.declare_subscriber("tankguard/**", zenoh.handlers.FifoChannel(4096))
            at_hub = hub.declare_subscriber("tankguard/**", zenoh.handlers.FifoChannel(4096))
            own = RobotKeys("replay").state
            recorder_heard: set[str] = set()
            deadline = time.monotonic() + WAIT_S
            # Until the recorder's subscription has reached the hub, nothing is forwarded to it.
            while own not in recorder_heard:
                assert time.monotonic() < deadline, "the replay's own messages never arrived"
                replay.put(KEYS.state, b"the live robot's key")
                replay.put(own, b"its own")
                time.sleep(0.01)
                recorder_heard |= _keys_heard(heard)
        assert recorder_heard == {own}
        assert _keys_heard(at_hub) == {own}
    finally:
        hub.close()


def test_a_replay_under_the_live_robots_name_is_refused_at_start(certs: Path) -> None:
    stderr = _refused_at_start(
        "replay", "any.mcap", "--secure", str(certs), "--robot-name", "panda"
    )
    assert "may publish only as robot 'replay'" in stderr
