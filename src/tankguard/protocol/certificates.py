"""A development certificate authority and one certificate per service, for mutual TLS.

`tankguard certs DIR` writes, as PEM: ``ca.crt`` and ``ca.key`` (the authority; keep the key
off the robot's network), and for every role ``<role>.crt`` and ``<role>.key``. A certificate's
common name is its role: zenoh's access control names its subjects by it. Each certificate also
names its role, ``localhost`` and 127.0.0.1 as subject alternative names, since a client checks
the hub's name on connect (the compose network reaches the hub as ``robot-server``).

Keys are ECDSA P-256 (what rustls, zenoh's TLS, accepts everywhere). Private keys are written
mode 0600. Rotation: ``renew`` issues fresh service certificates from the same authority, so a
service restarted with its new pair joins a network whose other members still hold the old ones.
"""

from __future__ import annotations

import datetime
import ipaddress
import os
from pathlib import Path
from typing import Final

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from tankguard.protocol.certificate_files import CertificateError, ServiceRole

__all__ = ["CA_NAME", "create_certificates"]

CA_NAME: Final = "tankguard development CA"
_CA_DAYS: Final = 3650
_SERVICE_DAYS: Final = 365


def _now() -> datetime.datetime:
    return datetime.datetime.now(datetime.UTC)


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> None:
    pem = key.private_bytes(
        serialization.Encoding.PEM,
        serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption(),
    )
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "wb") as file:
        file.write(pem)


def _write_certificate(path: Path, certificate: x509.Certificate) -> None:
    path.write_bytes(certificate.public_bytes(serialization.Encoding.PEM))


def _name(common_name: str) -> x509.Name:
    return x509.Name(
        [
            x509.NameAttribute(NameOID.ORGANIZATION_NAME, "tankguard"),
            x509.NameAttribute(NameOID.COMMON_NAME, common_name),
        ]
    )


def _create_ca(directory: Path) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    key = ec.generate_private_key(ec.SECP256R1())
    name = _name(CA_NAME)
    now = _now()
    certificate = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=_CA_DAYS))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=False,
                content_commitment=False,
                key_encipherment=False,
                data_encipherment=False,
                key_agreement=False,
                key_cert_sign=True,
                crl_sign=True,
                encipher_only=False,
                decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    _write_key(directory / "ca.key", key)
    _write_certificate(directory / "ca.crt", certificate)
    return certificate, key


def _load_ca(directory: Path) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    try:
        certificate = x509.load_pem_x509_certificate((directory / "ca.crt").read_bytes())
        key = serialization.load_pem_private_key((directory / "ca.key").read_bytes(), None)
    except (OSError, ValueError) as exc:
        raise CertificateError(f"the authority in {directory} cannot be read: {exc}") from exc
    if not isinstance(key, ec.EllipticCurvePrivateKey):
        raise CertificateError(f"{directory / 'ca.key'} is not an EC private key")
    return certificate, key


def _issue(
    directory: Path, role: ServiceRole, ca: x509.Certificate, ca_key: ec.EllipticCurvePrivateKey
) -> None:
    key = ec.generate_private_key(ec.SECP256R1())
    now = _now()
    names: list[x509.GeneralName] = [
        x509.DNSName(str(role)),
        x509.DNSName("localhost"),
        x509.IPAddress(ipaddress.ip_address("127.0.0.1")),
    ]
    certificate = (
        x509.CertificateBuilder()
        .subject_name(_name(str(role)))
        .issuer_name(ca.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(minutes=5))
        .not_valid_after(now + datetime.timedelta(days=_SERVICE_DAYS))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.SubjectAlternativeName(names), critical=False)
        .add_extension(
            x509.ExtendedKeyUsage(
                [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]
            ),
            critical=False,
        )
        .add_extension(
            x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False
        )
        .sign(ca_key, hashes.SHA256())
    )
    _write_key(directory / f"{role}.key", key)
    _write_certificate(directory / f"{role}.crt", certificate)


def create_certificates(directory: Path, *, renew: bool = False) -> list[Path]:
    """Create the authority (if absent) and every role's certificate; the files written.

    Existing service certificates are kept unless renew is set (rotation, same authority);
    without renew a directory that already holds all of them is a CertificateError, so that a
    second run never silently replaces what services were given.
    """
    directory.mkdir(parents=True, exist_ok=True)
    has_ca = (directory / "ca.crt").is_file() and (directory / "ca.key").is_file()
    ca, ca_key = _load_ca(directory) if has_ca else _create_ca(directory)
    written = [] if has_ca else [directory / "ca.crt", directory / "ca.key"]
    for role in ServiceRole:
        if not renew and (directory / f"{role}.crt").is_file():
            continue
        _issue(directory, role, ca, ca_key)
        written += [directory / f"{role}.crt", directory / f"{role}.key"]
    if not written:
        raise CertificateError(
            f"{directory} already holds the authority and every service's certificate: "
            "pass --renew to issue new service certificates from the same authority"
        )
    return written
