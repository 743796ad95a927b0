"""Where a service's certificates live: ``<dir>/ca.crt``, ``<dir>/<role>.crt`` and
``<dir>/<role>.key``, one role per service (`tankguard certs` writes them). Light on purpose:
every service reads this; only `tankguard certs` needs the cryptography package.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

from tankguard.protocol.errors import ConfigError

__all__ = ["CertificateError", "ServiceFiles", "ServiceRole", "service_files"]


class CertificateError(ConfigError):
    """A certificate directory is missing a file, or would be overwritten without asking."""


class ServiceRole(StrEnum):
    """Who a certificate speaks for; the access-control policy grants each role its keys."""

    ROBOT_SERVER = "robot-server"
    CONTROLLER = "controller"
    RECORDER = "recorder"
    REPLAY = "replay"
    MONITOR = "monitor"


@dataclass(frozen=True)
class ServiceFiles:
    """The PEM files a service's TLS configuration names."""

    ca: Path
    certificate: Path
    key: Path


def service_files(directory: Path, role: ServiceRole) -> ServiceFiles:
    """The files of one role in a certificate directory; CertificateError naming the missing
    one (and how to make it)."""
    files = ServiceFiles(directory / "ca.crt", directory / f"{role}.crt", directory / f"{role}.key")
    for file in (files.ca, files.certificate, files.key):
        if not file.is_file():
            raise CertificateError(
                f"{file} does not exist: create the certificates with `tankguard certs {directory}`"
            )
    return files
