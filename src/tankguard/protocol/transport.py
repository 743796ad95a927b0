"""The one place that builds zenoh configurations and sessions.

By default every session stays on this machine: multicast scouting and gossip are off and the
only endpoints are on tcp/127.0.0.1. The robot-server listens (it is the hub of the star);
the other services are clients that connect to it, since peers that find each other without
scouting do not forward one another's data. A user's JSON5 file, or --connect/--listen, says
otherwise for real deployments.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path
from typing import Final

import zenoh

from tankguard.protocol.codec import encode, typename_of
from tankguard.protocol.errors import ConfigError

__all__ = [
    "CDR",
    "DEFAULT_ENDPOINT",
    "Role",
    "TransportConfig",
    "TypedPublisher",
    "encoding_for",
    "free_loopback_endpoint",
    "open_session",
    "typename_from_encoding",
    "zenoh_config",
]

DEFAULT_ENDPOINT: Final = "tcp/127.0.0.1:7447"
CDR: Final = "application/cdr"
_CONNECT_TIMEOUT_MS: Final = 10_000


class Role(StrEnum):
    """How a session joins the network: the hub listens, the others connect to it."""

    HUB = "hub"
    CLIENT = "client"


@dataclass(frozen=True)
class TransportConfig:
    """Where a service's zenoh session listens and connects.

    config_file: a zenoh JSON5 configuration; when given, it is used as it is, and only the
    endpoints named here are added to it.
    """

    role: Role = Role.CLIENT
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    config_file: Path | None = None

    def __post_init__(self) -> None:
        for endpoint in (*self.connect, *self.listen):
            if "/" not in endpoint:
                raise ConfigError(
                    f"zenoh endpoint {endpoint!r} is not valid: expected e.g. {DEFAULT_ENDPOINT!r}"
                )
        if self.config_file is not None and not self.config_file.is_file():
            raise ConfigError(f"zenoh config file {self.config_file} does not exist")


def _json_list(items: tuple[str, ...]) -> str:
    return "[" + ", ".join(f'"{item}"' for item in items) + "]"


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
        return config
    config = zenoh.Config()
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("scouting/gossip/enabled", "false")
    if transport.role is Role.HUB:
        config.insert_json5("mode", '"peer"')
        config.insert_json5("listen/endpoints", _json_list(transport.listen or (DEFAULT_ENDPOINT,)))
        config.insert_json5("connect/endpoints", _json_list(transport.connect))
    else:
        config.insert_json5("mode", '"client"')
        connect = transport.connect or (DEFAULT_ENDPOINT,)
        config.insert_json5("connect/endpoints", _json_list(connect))
        config.insert_json5("listen/endpoints", _json_list(transport.listen))
        # A service started before its hub waits for it instead of failing at once.
        config.insert_json5("connect/timeout_ms", str(_CONNECT_TIMEOUT_MS))
    return config


def open_session(transport: TransportConfig) -> zenoh.Session:
    """Open a session; an unreachable hub is a ConfigError that names the endpoints tried."""
    config = zenoh_config(transport)
    try:
        return zenoh.open(config)
    except zenoh.ZError as exc:
        tried = transport.connect or transport.listen or (DEFAULT_ENDPOINT,)
        raise ConfigError(f"could not open a zenoh session on {', '.join(tried)}: {exc}") from exc


def free_loopback_endpoint() -> str:
    """A tcp/127.0.0.1 endpoint on a port nobody listens on now (tests, benchmarks)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    return f"tcp/127.0.0.1:{port}"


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
