"""The one place that builds zenoh configurations and sessions.

By default every session stays on this machine: multicast scouting and gossip are off and the
only endpoints are on tcp/127.0.0.1. The secure profile (SecureConfig) puts every link on TLS
with mutual authentication (tls/127.0.0.1 by default) and the hub's access-control policy on
top (protocol.access_policy). The robot-server listens (it is the hub of the star);
the other services are clients that connect to it, since peers that find each other without
scouting do not forward one another's data. A user's JSON5 file, or --connect/--listen, says
otherwise for real deployments.
"""

from __future__ import annotations

import json
import socket
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Final

import zenoh

from tankguard.protocol.access_policy import DEFAULT_REPLAY_ROBOT, access_control
from tankguard.protocol.certificate_files import ServiceRole, service_files
from tankguard.protocol.codec import encode, typename_of
from tankguard.protocol.errors import ConfigError
from tankguard.protocol.keys import DEFAULT_ROBOT_NAME

__all__ = [
    "CDR",
    "DEFAULT_ENDPOINT",
    "SECURE_ENDPOINT",
    "Role",
    "SecureConfig",
    "TransportConfig",
    "TypedPublisher",
    "default_endpoint",
    "encoding_for",
    "free_loopback_endpoint",
    "open_session",
    "typename_from_encoding",
    "zenoh_config",
]

DEFAULT_ENDPOINT: Final = "tcp/127.0.0.1:7447"
SECURE_ENDPOINT: Final = "tls/127.0.0.1:7447"
CDR: Final = "application/cdr"
_CONNECT_TIMEOUT_MS: Final = 10_000


class Role(StrEnum):
    """How a session joins the network: the hub listens, the others connect to it."""

    HUB = "hub"
    CLIENT = "client"


@dataclass(frozen=True)
class SecureConfig:
    """The secure profile: mutual TLS with the certificates in directory (`tankguard certs`),
    as role; the hub also enforces the access policy of robot_name and replay_robot."""

    directory: Path
    role: ServiceRole
    robot_name: str = DEFAULT_ROBOT_NAME
    replay_robot: str = DEFAULT_REPLAY_ROBOT

    def __post_init__(self) -> None:
        if not self.directory.is_dir():
            raise ConfigError(
                f"zenoh.secure directory {self.directory} does not exist: create it with "
                f"`tankguard certs {self.directory}`"
            )
        service_files(self.directory, self.role)  # each file there, or a named error now

    def tls(self, role: Role) -> dict[str, object]:
        """transport/link/tls: the hub presents its certificate to the clients it accepts,
        a client to the hub it connects to; each side checks the other's against the CA."""
        files = service_files(self.directory, self.role)
        side = "listen" if role is Role.HUB else "connect"
        return {
            "root_ca_certificate": str(files.ca),
            f"{side}_certificate": str(files.certificate),
            f"{side}_private_key": str(files.key),
            "enable_mtls": True,
            "verify_name_on_connect": True,
        }


@dataclass(frozen=True)
class TransportConfig:
    """Where a service's zenoh session listens and connects.

    config_file: a zenoh JSON5 configuration; when given, it is used as it is, and only the
    endpoints named here (and the secure profile) are added to it.
    secure: the secure profile; then every endpoint must be a tls/ one.
    """

    role: Role = Role.CLIENT
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    config_file: Path | None = None
    secure: SecureConfig | None = None

    def __post_init__(self) -> None:
        for endpoint in (*self.connect, *self.listen):
            if "/" not in endpoint:
                raise ConfigError(
                    f"zenoh endpoint {endpoint!r} is not valid: expected e.g. {self.default!r}"
                )
            if self.secure is not None and not endpoint.startswith("tls/"):
                raise ConfigError(
                    f"zenoh endpoint {endpoint!r} is not TLS: the secure profile needs "
                    f"tls/ endpoints, e.g. {SECURE_ENDPOINT!r}"
                )
        if self.config_file is not None and not self.config_file.is_file():
            raise ConfigError(f"zenoh config file {self.config_file} does not exist")

    @property
    def default(self) -> str:
        """The endpoint when none is given: loopback, TLS under the secure profile."""
        return default_endpoint(secure=self.secure is not None)


def _json_list(items: tuple[str, ...]) -> str:
    return "[" + ", ".join(f'"{item}"' for item in items) + "]"


def _add_secure(config: zenoh.Config, transport: TransportConfig) -> None:
    """TLS on every link, mutual; on the hub, the access-control policy as well."""
    secure = transport.secure
    if secure is None:
        return
    config.insert_json5("transport/link/tls", json.dumps(secure.tls(transport.role)))
    if transport.role is Role.HUB:
        policy = access_control(secure.robot_name, secure.replay_robot)
        config.insert_json5("access_control", json.dumps(policy))


def zenoh_config(transport: TransportConfig) -> zenoh.Config:
    """The zenoh.Config of a session; loopback, no scouting, unless a user file says otherwise."""
    if transport.config_file is not None:
        try:
            config = zenoh.Config.from_file(str(transport.config_file))
        except zenoh.ZError as exc:
            raise ConfigError(f"zenoh config file {transport.config_file}: {exc}") from exc
        if transport.connect:
            config.insert_json5("connect/endpoints", _json_list(transport.connect))
        if transport.listen:
            config.insert_json5("listen/endpoints", _json_list(transport.listen))
        _add_secure(config, transport)
        return config
    config = zenoh.Config()
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    default = (transport.default,)
    if transport.role is Role.HUB:
        config.insert_json5("mode", '"peer"')
        config.insert_json5("listen/endpoints", _json_list(transport.listen or default))
        config.insert_json5("connect/endpoints", _json_list(transport.connect))
    else:
        config.insert_json5("mode", '"client"')
        config.insert_json5("connect/endpoints", _json_list(transport.connect or default))
        config.insert_json5("listen/endpoints", _json_list(transport.listen))
        # A service started before its hub waits for it instead of failing at once.
        config.insert_json5("connect/timeout_ms", str(_CONNECT_TIMEOUT_MS))
    _add_secure(config, transport)
    return config


def open_session(transport: TransportConfig) -> zenoh.Session:
    """Open a session; an unreachable hub is a ConfigError that names the endpoints tried
    (under the secure profile also a hub that refused this session's certificate)."""
    config = zenoh_config(transport)
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        tried = transport.connect or transport.listen or (transport.default,)
        raise ConfigError(f"could not open a zenoh session on {', '.join(tried)}: {exc}") from exc


def default_endpoint(*, secure: bool) -> str:
    """The endpoint when none is given: loopback, over TLS in the secure profile."""
    return SECURE_ENDPOINT if secure else DEFAULT_ENDPOINT


def free_loopback_endpoint(*, secure: bool = False) -> str:
    """A 127.0.0.1 endpoint (tcp/, or tls/ for the secure profile) on a port nobody listens on
    now (tests, benchmarks)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    return f"{'tls' if secure else 'tcp'}/127.0.0.1:{port}"


def encoding_for(cls: type) -> zenoh.Encoding:
    """The sample encoding that names a message's type, so a recorder needs no type table."""
    return zenoh.Encoding(CDR).with_schema(typename_of(cls))


def typename_from_encoding(encoding: zenoh.Encoding) -> str | None:
    """The ROS 2 type name carried by a sample's encoding, or None if it is not our CDR."""
    text = str(encoding)
    prefix = CDR + ";"
    return text[len(prefix) :] if text.startswith(prefix) else None


class TypedPublisher:
    """A publisher of one message type: encodes, tags the encoding, never drops; attachment
    (a lease) goes with every message."""

    __slots__ = ("_attachment", "_publisher")

    def __init__(
        self,
        session: zenoh.Session,
        key: str,
        cls: type,
        *,
        realtime: bool,
        attachment: bytes | None = None,
    ) -> None:
        self._attachment = attachment
        # BLOCK, not DROP: in lock-step a dropped state or command would stall the loop.
        self._publisher = session.declare_publisher(
            key,
            encoding=encoding_for(cls),
            congestion_control=zenoh.CongestionControl.BLOCK,
            priority=zenoh.Priority.REAL_TIME if realtime else zenoh.Priority.DATA,
            express=realtime,
        )

    def put(self, message: object) -> None:
        """Encode and publish one message."""
        self._publisher.put(encode(message), attachment=self._attachment)

    def put_raw(self, payload: bytes) -> None:
        """Publish bytes that are already CDR of this publisher's type (replay)."""
        self._publisher.put(payload, attachment=self._attachment)

    def undeclare(self) -> None:
        """Withdraw the publisher."""
        self._publisher.undeclare()
